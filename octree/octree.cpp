#include "octree/octree.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "common/errors.h"
#include "common/tolerances.h"
#include "octree/hermite.h"
#include "octree/qef.h"

namespace octomesh {

namespace {

constexpr float kOffImage = -std::numeric_limits<float>::infinity();
constexpr int kBlockLog = 3;  // min/max pyramid blocks of 8^3 cells

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// ---- keys ---------------------------------------------------------------------------------------

std::uint64_t spread3(std::uint64_t a) {
  a &= 0x1fffffu;
  a = (a | a << 32) & 0x1f00000000ffffULL;
  a = (a | a << 16) & 0x1f0000ff0000ffULL;
  a = (a | a << 8) & 0x100f00f00f00f00fULL;
  a = (a | a << 4) & 0x10c30c30c30c30c3ULL;
  a = (a | a << 2) & 0x1249249249249249ULL;
  return a;
}

std::uint64_t compact3(std::uint64_t a) {
  a &= 0x1249249249249249ULL;
  a = (a ^ (a >> 2)) & 0x10c30c30c30c30c3ULL;
  a = (a ^ (a >> 4)) & 0x100f00f00f00f00fULL;
  a = (a ^ (a >> 8)) & 0x1f0000ff0000ffULL;
  a = (a ^ (a >> 16)) & 0x1f00000000ffffULL;
  a = (a ^ (a >> 32)) & 0x1fffffULL;
  return a;
}

std::uint64_t morton(const Index3& p) {
  return spread3(static_cast<std::uint64_t>(p[0])) |
         spread3(static_cast<std::uint64_t>(p[1])) << 1 |
         spread3(static_cast<std::uint64_t>(p[2])) << 2;
}

Index3 unmorton(std::uint64_t m) {
  return {static_cast<std::int64_t>(compact3(m)), static_cast<std::int64_t>(compact3(m >> 1)),
          static_cast<std::int64_t>(compact3(m >> 2))};
}

// Packed index of a node inside its level's set.
std::uint64_t pack(const Index3& p) {
  return static_cast<std::uint64_t>(p[0]) | static_cast<std::uint64_t>(p[1]) << 21 |
         static_cast<std::uint64_t>(p[2]) << 42;
}

Index3 unpack(std::uint64_t k) {
  constexpr std::uint64_t kMask = (1u << 21) - 1;
  return {static_cast<std::int64_t>(k & kMask), static_cast<std::int64_t>(k >> 21 & kMask),
          static_cast<std::int64_t>(k >> 42 & kMask)};
}

Index3 shifted(const Index3& p, int s) { return {p[0] >> s, p[1] >> s, p[2] >> s}; }
Index3 scaled(const Index3& p, std::int64_t s) { return {p[0] * s, p[1] * s, p[2] * s}; }
Index3 child_of(const Index3& p, int c) {
  return {2 * p[0] + (c & 1), 2 * p[1] + (c >> 1 & 1), 2 * p[2] + (c >> 2 & 1)};
}
Vec3 to_vec(const Index3& p) {
  return Vec3(static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2]));
}

// ---- the surface on a cell's boundary
// -------------------------------------------------------------

struct UnionFind {
  std::array<int, 96> parent;
  UnionFind() {
    for (int i = 0; i < 96; ++i) parent[static_cast<size_t>(i)] = i;
  }
  int find(int a) {
    while (parent[static_cast<size_t>(a)] != a) {
      parent[static_cast<size_t>(a)] = parent[static_cast<size_t>(parent[static_cast<size_t>(a)])];
      a = parent[static_cast<size_t>(a)];
    }
    return a;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
  }
};

// Joins the crossing edges of one square face: v are its corner values minus iso in cyclic order,
// e[k] the id of the edge from corner k to corner k + 1. With four crossings the asymptotic
// decider picks the pairing of the bilinear interpolant: the inside corners are connected
// through the face when the saddle value is inside, i.e. when the product of the inside pair is
// at least that of the outside pair. The rule only depends on the four values, so both cells that
// share the face decide alike.
void link_face(const double v[4], const int e[4], bool flip, UnionFind& uf) {
  bool in[4];
  for (int k = 0; k < 4; ++k) in[k] = v[k] >= 0.0;
  int crossing[4];
  int n = 0;
  for (int k = 0; k < 4; ++k)
    if (in[k] != in[(k + 1) % 4]) crossing[n++] = e[k];
  if (n == 2) {
    uf.unite(crossing[0], crossing[1]);
  } else if (n == 4) {
    const double p02 = v[0] * v[2], p13 = v[1] * v[3];
    const bool inside_connected = (in[0] ? p02 >= p13 : p13 >= p02) != flip;
    // Cut off the corners of the class that is not connected: join each one's two edges.
    const bool cut_inside = !inside_connected;
    for (int k = 0; k < 4; ++k)
      if (in[k] == cut_inside) uf.unite(e[(k + 3) % 4], e[k]);
  }
}

// The lattice of (n + 1)^3 points of a cell (n = 1: its corners, n = 2: its 3 x 3 x 3 lattice),
// values minus iso, point (a, b, c) at flat index a + (n + 1) (b + (n + 1) c). Edge ids: 3 * (flat
// index of the lower end) + axis. Joins the crossing edges of the boundary faces.
// Face (w, side) is decided the other way when bit 2 w + side of `flip` is set (n = 1 only).
void link_boundary(int n, const double* v, UnionFind& uf, std::uint8_t flip = 0) {
  const int m = n + 1;
  auto flat = [m](int a, int b, int c) { return a + m * (b + m * c); };
  for (int w = 0; w < 3; ++w) {
    const int u = (w + 1) % 3, x = (w + 2) % 3;
    for (int side = 0; side <= n; side += n) {
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const int cu[4] = {i, i + 1, i + 1, i}, cv[4] = {j, j, j + 1, j + 1};
          double fv[4];
          int fe[4];
          int pt[4];
          for (int k = 0; k < 4; ++k) {
            int c[3];
            c[w] = side;
            c[u] = cu[k];
            c[x] = cv[k];
            pt[k] = flat(c[0], c[1], c[2]);
            fv[k] = v[pt[k]];
          }
          // Edges: 0-1 along u from corner 0, 1-2 along x from 1, 2-3 along u from 3, 3-0 along x
          // from 0.
          fe[0] = 3 * pt[0] + u;
          fe[1] = 3 * pt[1] + x;
          fe[2] = 3 * pt[3] + u;
          fe[3] = 3 * pt[0] + x;
          link_face(fv, fe, (flip >> (2 * w + (side ? 1 : 0)) & 1) != 0, uf);
        }
      }
    }
  }
}

// Number of loops in which the surface crosses the boundary of the lattice.
int boundary_loops(int n, const double* v) {
  UnionFind uf;
  link_boundary(n, v, uf);
  const int m = n + 1;
  std::array<bool, 96> root{};
  int loops = 0;
  for (int c = 0; c < m; ++c)
    for (int b = 0; b < m; ++b)
      for (int a = 0; a < m; ++a) {
        const int p = a + m * (b + m * c);
        const int coord[3] = {a, b, c};
        for (int axis = 0; axis < 3; ++axis) {
          if (coord[axis] == n) continue;
          int q = p + (axis == 0 ? 1 : axis == 1 ? m : m * m);
          // Only boundary edges were linked; an interior edge is its own root and skipped.
          int other[3] = {coord[0], coord[1], coord[2]};
          other[axis] += 1;
          bool on_boundary = false;
          for (int t = 0; t < 3; ++t) {
            if (t == axis) continue;
            if (coord[t] == 0 || coord[t] == n) on_boundary = true;
          }
          if (!on_boundary) continue;
          if ((v[p] >= 0.0) == (v[q] >= 0.0)) continue;
          const int r = uf.find(3 * p + axis);
          if (!root[static_cast<size_t>(r)]) {
            root[static_cast<size_t>(r)] = true;
            ++loops;
          }
        }
      }
  return loops;
}

// True when some face of the cell (values of its 8 corners minus iso) has four sign changes.
bool ambiguous_face(const double* v) {
  for (int w = 0; w < 3; ++w) {
    const int u = (w + 1) % 3, x = (w + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      bool in[4];
      for (int k = 0; k < 4; ++k) {
        const int cu = (k == 1 || k == 2) ? 1 : 0, cv = k >= 2 ? 1 : 0;
        in[k] = v[(side << w) | (cu << u) | (cv << x)] >= 0.0;
      }
      if (in[0] == in[2] && in[1] == in[3] && in[0] != in[1]) return true;
    }
  }
  return false;
}

// Ju's sign test on a 3 x 3 x 3 lattice (values minus iso): the middle of every edge, face and of
// the cube shares its sign with at least one corner of that element.
bool sign_test(const double* v) {
  auto in = [v](int a, int b, int c) { return v[a + 3 * (b + 3 * c)] >= 0.0; };
  for (int c = 0; c < 3; ++c)
    for (int b = 0; b < 3; ++b)
      for (int a = 0; a < 3; ++a) {
        const int coord[3] = {a, b, c};
        int middles = 0;
        for (int t = 0; t < 3; ++t) middles += coord[t] == 1;
        if (middles == 0) continue;
        const bool s = in(a, b, c);
        bool shared = false;
        // The element's corners: every coordinate that is 1 goes to 0 or 2.
        for (int corner = 0; corner < 8 && !shared; ++corner) {
          int p[3];
          bool valid = true;
          for (int t = 0; t < 3; ++t) {
            const int bit = corner >> t & 1;
            if (coord[t] == 1) {
              p[t] = 2 * bit;
            } else {
              if (bit) valid = false;
              p[t] = coord[t];
            }
          }
          if (valid && in(p[0], p[1], p[2]) == s) shared = true;
        }
        if (!shared) return false;
      }
  return true;
}

// Feature-sensitive error of Zhang-Bajaj-Sohn: sum over the finer level's samples (the 19
// non-corner points of the lattice) of |f^{i+1} - f^i| / |grad f^i|, f^i the trilinear interpolant
// of the corners, values minus iso; in voxels (s: the cell's size in voxels). Points that are
// further than half a cell from the surface of both levels (first-order distance) are left out.
double feature_error(const double* v, double s) {
  double c[8];
  for (int k = 0; k < 8; ++k) c[k] = v[2 * (k & 1) + 3 * (2 * (k >> 1 & 1)) + 9 * (2 * (k >> 2))];
  double error = 0.0;
  for (int cz = 0; cz < 3; ++cz)
    for (int cy = 0; cy < 3; ++cy)
      for (int cx = 0; cx < 3; ++cx) {
        if (cx != 1 && cy != 1 && cz != 1) continue;
        const double x = 0.5 * cx, y = 0.5 * cy, z = 0.5 * cz;
        double f = 0.0;
        Vec3 g = Vec3::Zero();
        for (int k = 0; k < 8; ++k) {
          const double wx = (k & 1) ? x : 1.0 - x, wy = (k >> 1 & 1) ? y : 1.0 - y,
                       wz = (k >> 2 & 1) ? z : 1.0 - z;
          const double sx = (k & 1) ? 1.0 : -1.0, sy = (k >> 1 & 1) ? 1.0 : -1.0,
                       sz = (k >> 2 & 1) ? 1.0 : -1.0;
          f += c[k] * wx * wy * wz;
          g += c[k] * Vec3(sx * wy * wz, wx * sy * wz, wx * wy * sz);
        }
        const double grad = std::max(g.norm() / s, tol::kOctreeGradientFloor);
        const double fine = v[cx + 3 * (cy + 3 * cz)];
        // Only where the surface of either level passes within half a cell of the point: away
        // from it the difference measures texture, not the surface.
        if (std::min(std::fabs(fine), std::fabs(f)) / grad > 0.5 * s) continue;
        error += std::fabs(fine - f) / grad;
      }
  return error;
}

}  // namespace

// ---- construction
// ---------------------------------------------------------------------------------

int octree_voxel_level(const GridGeometry& grid) {
  std::int64_t longest = 0;
  for (int a = 0; a < 3; ++a) {
    if (grid.dims[static_cast<size_t>(a)] < 2) {
      throw InputError("octree: grid dimension " + std::to_string(a) + " = " +
                       std::to_string(grid.dims[static_cast<size_t>(a)]) +
                       " samples is not accepted; every dimension needs >= 2 samples");
    }
    longest = std::max(longest, grid.dims[static_cast<size_t>(a)]);
  }
  int level = 0;
  while ((std::int64_t{1} << level) < longest + 1) ++level;
  if (level > kOctreeMaxLevel) {
    throw InputError("octree: a grid of " + std::to_string(longest) +
                     " samples along an axis is not accepted; at most " +
                     std::to_string((std::int64_t{1} << kOctreeMaxLevel) - 1) + " are supported");
  }
  return level;
}

namespace {

void check_options(const OctreeOptions& o, int depth, const GridGeometry& grid) {
  const std::string accepted_level =
      "it must be in [0, " + std::to_string(depth) + "] (the voxel level of this grid)";
  if (o.max_level < -1 || o.max_level > depth) {
    throw InputError("octree option max_level = " + std::to_string(o.max_level) +
                     " is not accepted; it must be -1 (the voxel level) or in [0, " +
                     std::to_string(depth) + "]");
  }
  if (o.min_level < 0 || o.min_level > depth) {
    throw InputError("octree option min_level = " + std::to_string(o.min_level) +
                     " is not accepted; " + accepted_level);
  }
  const int max_level = o.max_level < 0 ? depth : o.max_level;
  if (o.min_level > max_level) {
    throw InputError(
        "octree option min_level = " + std::to_string(o.min_level) +
        " is not accepted; it must not exceed max_level = " + std::to_string(max_level));
  }
  if (!(o.error_tol >= 0.0) || !std::isfinite(o.error_tol)) {
    throw InputError("octree option error_tol = " + std::to_string(o.error_tol) +
                     " is not accepted; it must be a finite number >= 0");
  }
  if (!(o.distance_tol >= 0.0) || !std::isfinite(o.distance_tol)) {
    throw InputError("octree option distance_tol = " + std::to_string(o.distance_tol) +
                     " is not accepted; it must be a finite number >= 0 (voxels; 0 disables it)");
  }
  if (o.max_level_difference != 1 && o.max_level_difference != 2) {
    throw InputError("octree option max_level_difference = " +
                     std::to_string(o.max_level_difference) + " is not accepted; use 1 or 2");
  }
  if (o.seed_level < 0 || o.seed_level > kOctreeMaxLevel) {
    throw InputError("octree option seed_level = " + std::to_string(o.seed_level) +
                     " is not accepted; it must be in [0, " + std::to_string(kOctreeMaxLevel) +
                     "]");
  }
  for (const RegionOfInterest& r : o.regions) {
    if (r.level < 0 || r.level > depth) {
      throw InputError("octree region of interest level = " + std::to_string(r.level) +
                       " is not accepted; " + accepted_level);
    }
    if (r.shape == RegionOfInterest::Shape::kSphere && !(r.b.x() >= 0.0)) {
      throw InputError("octree region of interest radius = " + std::to_string(r.b.x()) +
                       " mm is not accepted; it must be >= 0");
    }
  }
  if (o.error_field != nullptr && o.error_field->geometry().dims != grid.dims) {
    throw InputError(
        "octree option error_field: its grid dimensions differ from the field's; the external "
        "error field must be sampled on the same grid");
  }
}

}  // namespace

Octree::Octree(const GridField& field, double iso, const OctreeOptions& options)
    : field_(&field), iso_(iso), options_(options) {
  if (!std::isfinite(iso)) {
    throw InputError("octree: iso = " + std::to_string(iso) +
                     " is not accepted; it must be a finite number");
  }
  dims_ = field.geometry().dims;
  depth_ = octree_voxel_level(field.geometry());
  check_options(options_, depth_, field.geometry());
  if (options_.max_level < 0) options_.max_level = depth_;
  nodes_.resize(static_cast<size_t>(depth_ + 1));
  build();
  const auto t0 = Clock::now();
  balance();
  collect_leaves();
  stats_.seconds_balance += seconds_since(t0);
}

float Octree::value(const Index3& v) const {
  const std::int64_t i = v[0] - kOctreeOffset, j = v[1] - kOctreeOffset, k = v[2] - kOctreeOffset;
  if (i < 0 || j < 0 || k < 0 || i >= dims_[0] || j >= dims_[1] || k >= dims_[2]) return kOffImage;
  if (const float* d = field_->dense()) {
    return d[static_cast<size_t>(i + dims_[0] * (j + dims_[1] * k))];
  }
  return field_->sample(i, j, k);
}

namespace {

// Everything the top-down refinement reads about one cell.
class CellProbe {
 public:
  CellProbe(const Octree& tree, int level, const Index3& index)
      : tree_(tree),
        level_(level),
        size_(std::int64_t{1} << (tree.voxel_level() - level)),
        origin_(scaled(index, std::int64_t{1} << (tree.voxel_level() - level))) {}

  std::int64_t size() const { return size_; }
  const Index3& origin() const { return origin_; }

  // Values minus iso of the (n + 1)^3 lattice (n divides size), a fastest.
  void lattice(int n, double* out) const {
    const std::int64_t h = size_ / n;
    int t = 0;
    for (int c = 0; c <= n; ++c)
      for (int b = 0; b <= n; ++b)
        for (int a = 0; a <= n; ++a)
          out[t++] = static_cast<double>(tree_.value(
                         {origin_[0] + a * h, origin_[1] + b * h, origin_[2] + c * h})) -
                     tree_.iso();
  }

  // True when some vertex of the cell lies off the image.
  bool touches_outside(const Index3& dims) const {
    for (int a = 0; a < 3; ++a) {
      if (origin_[static_cast<size_t>(a)] < kOctreeOffset) return true;
      if (origin_[static_cast<size_t>(a)] + size_ >
          dims[static_cast<size_t>(a)] - 1 + kOctreeOffset)
        return true;
    }
    return false;
  }

  // Physical bounding box of the cell.
  std::pair<Vec3, Vec3> physical_box(const GridGeometry& g) const {
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (int c = 0; c < 8; ++c) {
      const Vec3 p =
          Octree::to_index(to_vec({origin_[0] + (c & 1) * size_, origin_[1] + (c >> 1 & 1) * size_,
                                   origin_[2] + (c >> 2 & 1) * size_}));
      const Vec3 x = g.to_physical(p);
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    return {lo, hi};
  }

 private:
  const Octree& tree_;
  int level_;
  std::int64_t size_;
  Index3 origin_;
};

bool region_wants(const RegionOfInterest& r, const std::pair<Vec3, Vec3>& box, int level) {
  if (level >= r.level) return false;
  if (r.shape == RegionOfInterest::Shape::kBox) {
    for (int a = 0; a < 3; ++a)
      if (box.second[a] < r.a[a] || box.first[a] > r.b[a]) return false;
    return true;
  }
  const Vec3 nearest = r.a.cwiseMax(box.first).cwiseMin(box.second);
  return (nearest - r.a).norm() <= r.b.x();
}

// The Hermite sample on the edge of length `len` voxels from octree vertex `a` along `axis`
// whose ends (values va, vb) differ in sign: bisection over the voxel vertices down to one voxel
// edge, then the crossing of that edge (hermite.h). Off the image the crossing is the middle of
// the voxel edge, with the normal along the edge towards the inside end.
HermiteSample long_edge_crossing(const Octree& tree, Index3 a, int axis, std::int64_t len,
                                 double va, double vb) {
  const double iso = tree.iso();
  std::int64_t lo = 0, hi = len;
  while (hi - lo > 1) {
    const std::int64_t mid = (lo + hi) / 2;
    Index3 p = a;
    p[static_cast<size_t>(axis)] += mid;
    const double vm = tree.value(p);
    if ((vm >= iso) == (va >= iso)) {
      lo = mid;
      va = vm;
    } else {
      hi = mid;
      vb = vm;
    }
  }
  Index3 p = a;
  p[static_cast<size_t>(axis)] += lo;
  if (std::isinf(va) || std::isinf(vb)) {
    HermiteSample h;
    h.point = Octree::to_index(to_vec(p));
    h.point[axis] += 0.5;
    h.normal = Vec3::Zero();
    h.normal[axis] = va >= iso ? -1.0 : 1.0;
    return h;
  }
  const Index3 g{p[0] - kOctreeOffset, p[1] - kOctreeOffset, p[2] - kOctreeOffset};
  HermiteSample h = edge_crossing(tree.field(), g, axis, va, vb, iso);
  // A sample equal to iso puts the crossing on a grid vertex shared by up to 8 cells (integer
  // images at an integer iso do this often); moved into the edge, the vertices of those cells
  // stay apart.
  const double at = static_cast<double>(g[static_cast<size_t>(axis)]);
  h.point[axis] = std::clamp(h.point[axis], at + tol::kOctreeCrossingMargin,
                             at + 1.0 - tol::kOctreeCrossingMargin);
  return h;
}

// The merged QEF of the n^3 sub-cells of the cell (values: its (n + 1)^3 lattice minus iso).
// `normal_sum` (when not null) receives the sum of the crossings' unit normals, `samples` (when
// not null) the crossings.
Qef lattice_qef(const Octree& tree, const CellProbe& cell, int n, const double* v,
                Vec3* normal_sum = nullptr, std::vector<HermiteSample>* samples = nullptr) {
  const int m = n + 1;
  const std::int64_t h = cell.size() / n;
  std::vector<HermiteSample> crossing(static_cast<size_t>(3 * m * m * m));
  std::vector<char> has(crossing.size(), 0);
  for (int c = 0; c < m; ++c)
    for (int b = 0; b < m; ++b)
      for (int a = 0; a < m; ++a) {
        const int p = a + m * (b + m * c);
        const int coord[3] = {a, b, c};
        for (int axis = 0; axis < 3; ++axis) {
          if (coord[axis] == n) continue;
          const int q = p + (axis == 0 ? 1 : axis == 1 ? m : m * m);
          if ((v[p] >= 0.0) == (v[q] >= 0.0)) continue;
          const Index3 start{cell.origin()[0] + a * h, cell.origin()[1] + b * h,
                             cell.origin()[2] + c * h};
          crossing[static_cast<size_t>(3 * p + axis)] =
              long_edge_crossing(tree, start, axis, h, v[p] + tree.iso(), v[q] + tree.iso());
          has[static_cast<size_t>(3 * p + axis)] = 1;
          if (samples != nullptr) samples->push_back(crossing[static_cast<size_t>(3 * p + axis)]);
        }
      }
  Qef total;
  for (int c = 0; c < n; ++c)
    for (int b = 0; b < n; ++b)
      for (int a = 0; a < n; ++a) {
        Qef sub;
        const int base = a + m * (b + m * c);
        for (int axis = 0; axis < 3; ++axis) {
          const int u = (axis + 1) % 3, w = (axis + 2) % 3;
          for (int k = 0; k < 4; ++k) {
            int off[3] = {0, 0, 0};
            off[u] = k & 1;
            off[w] = k >> 1;
            const int p = base + off[0] + m * (off[1] + m * off[2]);
            const size_t id = static_cast<size_t>(3 * p + axis);
            if (!has[id]) continue;
            sub.add(crossing[id].point, crossing[id].normal);
            if (normal_sum != nullptr && crossing[id].normal.squaredNorm() > 0.0)
              *normal_sum += crossing[id].normal.normalized();
          }
        }
        total.merge(sub);
      }
  return total;
}

std::pair<Vec3, Vec3> vertex_box(const CellProbe& cell) {
  const double s = static_cast<double>(cell.size());
  const Vec3 lo =
      Octree::to_index(to_vec(cell.origin())) + Vec3::Constant(tol::kOctreeVertexMargin * s);
  return {lo, lo + Vec3::Constant((1.0 - 2.0 * tol::kOctreeVertexMargin) * s)};
}

Vec3 mass_in_cell(const Qef& qef, const CellProbe& cell) {
  const auto [lo, hi] = vertex_box(cell);
  if (qef.count() == 0) return 0.5 * (lo + hi);
  return qef.mass_point().cwiseMax(lo).cwiseMin(hi);
}

// Stored data: the crossing of the trilinear isosurface nearest to x on the line through x along
// `dir`, inside [lo, hi] (marched in steps of 1/4 voxel each way, then bisected); x itself when
// that part of the line does not cross.
Vec3 project_along(const GridField& field, double iso, const Vec3& x, const Vec3& dir,
                   const Vec3& lo, const Vec3& hi) {
  const double len = dir.norm();
  if (!(len > 0.0)) return x;
  const Vec3 u = dir / len;
  const bool in = field.value(x) >= iso;
  auto inside_box = [&](const Vec3& p) {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  };
  double best = std::numeric_limits<double>::infinity();
  Vec3 at = x;
  for (const double sgn : {1.0, -1.0}) {
    double a = 0.0;
    for (double t = 0.25; t < best; t += 0.25) {
      const Vec3 p = x + sgn * t * u;
      if (!inside_box(p)) break;
      if ((field.value(p) >= iso) != in) {
        double b = t;
        for (int k = 0; k < 20; ++k) {
          const double mid = 0.5 * (a + b);
          ((field.value(x + sgn * mid * u) >= iso) == in ? a : b) = mid;
        }
        best = 0.5 * (a + b);
        at = x + sgn * best * u;
        break;
      }
      a = t;
    }
  }
  return at;
}

// Stored data: the point moved from x onto the trilinear isosurface by Newton steps along the
// gradient, kept inside [lo, hi]; x itself when the steps do not get closer to iso.
Vec3 project_to_surface(const GridField& field, double iso, const Vec3& x, const Vec3& lo,
                        const Vec3& hi) {
  Vec3 p = x;
  double gap = field.value(p) - iso;
  for (int step = 0; step < 6 && gap != 0.0; ++step) {
    const Vec3 g = field.gradient(p);
    const double g2 = g.squaredNorm();
    if (!(g2 > 0.0)) break;
    const Vec3 q = (p - (gap / g2) * g).cwiseMax(lo).cwiseMin(hi);
    const double next = field.value(q) - iso;
    if (!(std::fabs(next) < std::fabs(gap))) break;
    p = q;
    gap = next;
  }
  return p;
}

Qef::Solution solve_in_cell(const Qef& qef, const CellProbe& cell) {
  const auto [lo, hi] = vertex_box(cell);
  Qef::Solution sol = qef.solve(lo, hi);
  sol.x = sol.x.cwiseMax(lo).cwiseMin(hi);
  return sol;
}

enum class Decision : std::uint8_t { kLeaf, kSplit };

}  // namespace

bool Octree::blocked(int level, const Index3& index) const {
  if (blocked_.empty()) return false;
  const auto& set = blocked_[static_cast<size_t>(level)];
  return std::binary_search(set.begin(), set.end(), pack(index));
}

void Octree::find_blocked_cells() {
  blocked_.assign(static_cast<size_t>(depth_ + 1), {});
  // Voxel cells crossed by the surface (octree coordinates: origins 0 .. dims per axis, the ones
  // at 0 and dims touch the outside layer), and the ones among them with several sheets.
  const std::int64_t nz = dims_[2] + 1;
  std::vector<std::vector<std::uint64_t>> cross_parts(static_cast<size_t>(nz)),
      block_parts(static_cast<size_t>(nz));
  tbb::parallel_for(std::int64_t{0}, nz, [&](std::int64_t z) {
    auto& cross = cross_parts[static_cast<size_t>(z)];
    auto& block = block_parts[static_cast<size_t>(z)];
    for (std::int64_t y = 0; y <= dims_[1]; ++y)
      for (std::int64_t x = 0; x <= dims_[0]; ++x) {
        double v[8];
        int in = 0;
        for (int c = 0; c < 8; ++c) {
          v[c] = static_cast<double>(value({x + (c & 1), y + (c >> 1 & 1), z + (c >> 2)})) - iso_;
          in += v[c] >= 0.0;
        }
        if (in == 0 || in == 8) continue;
        cross.push_back(pack({x, y, z}));
        if (boundary_loops(1, v) != 1) block.push_back(pack({x, y, z}));
      }
  });
  std::vector<std::uint64_t> cross;
  for (int part = 0; part < 2; ++part) {
    auto& parts = part == 0 ? cross_parts : block_parts;
    auto& out = part == 0 ? cross : blocked_[static_cast<size_t>(depth_)];
    for (auto& p : parts) {
      out.insert(out.end(), p.begin(), p.end());
      std::vector<std::uint64_t>().swap(p);
    }
    std::sort(out.begin(), out.end());
  }
  for (int level = depth_ - 1; level >= 0; --level) {
    // The cells crossed at this level are the parents of those crossed below (children share the
    // centre vertex, so a cell whose children are all one-signed is one-signed).
    for (std::uint64_t& k : cross) k = pack(shifted(unpack(k), 1));
    std::sort(cross.begin(), cross.end());
    cross.erase(std::unique(cross.begin(), cross.end()), cross.end());
    const auto& below = blocked_[static_cast<size_t>(level + 1)];
    std::vector<char> bad(cross.size(), 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, cross.size(), 256),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t i = r.begin(); i != r.end(); ++i) {
                          const Index3 c = unpack(cross[i]);
                          bool b = false;
                          for (int k = 0; k < 8 && !b; ++k)
                            b = std::binary_search(below.begin(), below.end(),
                                                   pack(child_of(c, k)));
                          if (!b) {
                            const CellProbe cell(*this, level, c);
                            double lat[27];
                            cell.lattice(2, lat);
                            double corner[8];
                            int in = 0;
                            for (int k = 0; k < 8; ++k) {
                              corner[k] = lat[2 * (k & 1) + 6 * (k >> 1 & 1) + 18 * (k >> 2)];
                              in += corner[k] >= 0.0;
                            }
                            b = in == 0 || in == 8 || !sign_test(lat) ||
                                boundary_loops(1, corner) != 1 || boundary_loops(2, lat) != 1 ||
                                ambiguous_face(corner);
                          }
                          bad[i] = b ? 1 : 0;
                        }
                      });
    auto& out = blocked_[static_cast<size_t>(level)];
    for (size_t i = 0; i < cross.size(); ++i)
      if (bad[i]) out.push_back(cross[i]);
  }
}

void Octree::build() {
  const GridGeometry& grid = field_->geometry();
  const float* dense = field_->dense();
  auto t0 = Clock::now();

  // Min/max pyramid. Stored data: base cells of 2^kBlockLog voxels, each over the closed vertex
  // range of its block (off-image vertices count as -infinity). Computed fields: base cells of
  // level seed_level over their 8 corners.
  if (dense != nullptr) {
    pyramid_base_ = depth_ >= kBlockLog ? depth_ - kBlockLog : -1;
  } else {
    pyramid_base_ = std::min(std::max(options_.seed_level, 0), depth_);
  }
  if (pyramid_base_ >= 0) {
    pyramid_offset_.assign(static_cast<size_t>(pyramid_base_ + 2), 0);
    for (int p = 0; p <= pyramid_base_; ++p) {
      const std::int64_t nb = std::int64_t{1} << (pyramid_base_ - p);
      pyramid_offset_[static_cast<size_t>(p + 1)] =
          pyramid_offset_[static_cast<size_t>(p)] + nb * nb * nb;
    }
    pyramid_min_.assign(static_cast<size_t>(pyramid_offset_.back()), 0.0f);
    pyramid_max_.assign(pyramid_min_.size(), 0.0f);
    const std::int64_t nb = std::int64_t{1} << pyramid_base_;
    const std::int64_t bs = std::int64_t{1} << (depth_ - pyramid_base_);
    std::vector<float> seed;  // computed fields: the corners of the base cells
    if (dense == nullptr) {
      const std::int64_t m = nb + 1;
      seed.resize(static_cast<size_t>(m * m * m));
      tbb::parallel_for(std::int64_t{0}, m, [&](std::int64_t k) {
        for (std::int64_t j = 0; j < m; ++j)
          for (std::int64_t i = 0; i < m; ++i)
            seed[static_cast<size_t>(i + m * (j + m * k))] = value({i * bs, j * bs, k * bs});
      });
    }
    tbb::parallel_for(std::int64_t{0}, nb, [&](std::int64_t bz) {
      for (std::int64_t by = 0; by < nb; ++by)
        for (std::int64_t bx = 0; bx < nb; ++bx) {
          const Index3 b{bx, by, bz};
          float mn = std::numeric_limits<float>::infinity(), mx = kOffImage;
          if (dense == nullptr) {
            const std::int64_t m = nb + 1;
            for (int c = 0; c < 8; ++c) {
              const float f = seed[static_cast<size_t>(
                  (bx + (c & 1)) + m * ((by + (c >> 1 & 1)) + m * (bz + (c >> 2 & 1))))];
              mn = std::min(mn, f);
              mx = std::max(mx, f);
            }
          } else {
            Index3 lo, hi;
            bool clipped = false;
            for (int a = 0; a < 3; ++a) {
              const size_t s = static_cast<size_t>(a);
              lo[s] = std::max<std::int64_t>(b[s] * bs - kOctreeOffset, 0);
              hi[s] = std::min<std::int64_t>(b[s] * bs + bs - kOctreeOffset, dims_[s] - 1);
              if (b[s] * bs - kOctreeOffset < 0 || b[s] * bs + bs - kOctreeOffset > dims_[s] - 1)
                clipped = true;
            }
            if (clipped) mn = kOffImage;
            for (std::int64_t k = lo[2]; k <= hi[2]; ++k)
              for (std::int64_t j = lo[1]; j <= hi[1]; ++j) {
                const float* row = dense + (lo[0] + dims_[0] * (j + dims_[1] * k));
                for (std::int64_t i = 0; i <= hi[0] - lo[0]; ++i) {
                  mn = std::min(mn, row[i]);
                  mx = std::max(mx, row[i]);
                }
              }
          }
          const size_t at = static_cast<size_t>(bx + nb * (by + nb * bz));
          pyramid_min_[at] = mn;
          pyramid_max_[at] = mx;
        }
    });
    for (int p = 1; p <= pyramid_base_; ++p) {
      const std::int64_t n = std::int64_t{1} << (pyramid_base_ - p);
      const size_t base = static_cast<size_t>(pyramid_offset_[static_cast<size_t>(p)]);
      const size_t below = static_cast<size_t>(pyramid_offset_[static_cast<size_t>(p - 1)]);
      for (std::int64_t z = 0; z < n; ++z)
        for (std::int64_t y = 0; y < n; ++y)
          for (std::int64_t x = 0; x < n; ++x) {
            float mn = std::numeric_limits<float>::infinity(), mx = kOffImage;
            for (int c = 0; c < 8; ++c) {
              const Index3 q = child_of({x, y, z}, c);
              const size_t at = below + static_cast<size_t>(q[0] + 2 * n * (q[1] + 2 * n * q[2]));
              mn = std::min(mn, pyramid_min_[at]);
              mx = std::max(mx, pyramid_max_[at]);
            }
            const size_t at = base + static_cast<size_t>(x + n * (y + n * z));
            pyramid_min_[at] = mn;
            pyramid_max_[at] = mx;
          }
    }
  }

  stats_.seconds_pyramid = seconds_since(t0);
  t0 = Clock::now();
  if (dense != nullptr) find_blocked_cells();
  stats_.seconds_blocked = seconds_since(t0);
  t0 = Clock::now();

  // Whether the min/max of a cell is known (stored data: always; computed: at seed level or
  // coarser), and that min/max.
  auto range_known = [&](int level) { return dense != nullptr || level <= pyramid_base_; };
  auto cell_range = [&](int level, const Index3& index) -> std::pair<float, float> {
    if (pyramid_base_ >= 0 && level <= pyramid_base_) {
      const int p = pyramid_base_ - level;
      const std::int64_t n = std::int64_t{1} << level;
      const size_t at = static_cast<size_t>(pyramid_offset_[static_cast<size_t>(p)] + index[0] +
                                            n * (index[1] + n * index[2]));
      return {pyramid_min_[at], pyramid_max_[at]};
    }
    const std::int64_t s = std::int64_t{1} << (depth_ - level);
    float mn = std::numeric_limits<float>::infinity(), mx = kOffImage;
    for (std::int64_t k = 0; k <= s; ++k)
      for (std::int64_t j = 0; j <= s; ++j)
        for (std::int64_t i = 0; i <= s; ++i) {
          const float f = value({index[0] * s + i, index[1] * s + j, index[2] * s + k});
          mn = std::min(mn, f);
          mx = std::max(mx, f);
        }
    return {mn, mx};
  };
  auto straddles = [&](const std::pair<float, float>& r) {
    return static_cast<double>(r.first) < iso_ && static_cast<double>(r.second) >= iso_;
  };

  auto decide = [&](int level, const Index3& index) -> Decision {
    if (level >= depth_) return Decision::kLeaf;
    const CellProbe cell(*this, level, index);
    bool forced = level < options_.min_level;
    if (!forced && !options_.regions.empty()) {
      const auto box = cell.physical_box(grid);
      for (const RegionOfInterest& r : options_.regions)
        if (region_wants(r, box, level)) forced = true;
    }
    if (forced) return Decision::kSplit;
    if (level >= options_.max_level) return Decision::kLeaf;

    double v[27];
    cell.lattice(2, v);
    bool any_in = false, any_out = false;
    for (double x : v) (x >= 0.0 ? any_in : any_out) = true;
    if (dense != nullptr) {
      if (!straddles(cell_range(level, index))) return Decision::kLeaf;
    } else if (!(any_in && any_out) &&
               !(range_known(level) && straddles(cell_range(level, index)))) {
      return Decision::kLeaf;
    }
    if (cell.touches_outside(dims_)) return Decision::kSplit;
    if (blocked(level, index)) return Decision::kSplit;
    if (!sign_test(v)) return Decision::kSplit;
    if (any_in && any_out && boundary_loops(2, v) != 1) return Decision::kSplit;
    // Stored data: find_blocked_cells() has split every cell whose children hide surface.
    if (dense == nullptr && range_known(level + 1)) {
      // A child with surface that its corners do not show would be lost in this leaf.
      for (int c = 0; c < 8; ++c) {
        const Index3 ch = child_of(index, c);
        if (!straddles(cell_range(level + 1, ch))) continue;
        bool cin = false, cout = false;
        for (int k = 0; k < 8; ++k) {
          const int a = (c & 1) + (k & 1), b = (c >> 1 & 1) + (k >> 1 & 1),
                    z = (c >> 2 & 1) + (k >> 2 & 1);
          (v[a + 3 * (b + 3 * z)] >= 0.0 ? cin : cout) = true;
        }
        if (!(cin && cout)) return Decision::kSplit;
      }
    }
    if (dense != nullptr && options_.distance_tol > 0.0 && any_in && any_out) {
      // The leaf's vertex would be the mass point of these crossings moved onto the surface;
      // every crossing must lie within distance_tol of the plane through it along their mean
      // normal, or the leaf's triangles would leave the surface.
      std::vector<HermiteSample> crossings;
      Vec3 normal_sum = Vec3::Zero();
      const Qef q = lattice_qef(*this, cell, 2, v, &normal_sum, &crossings);
      const double nn = normal_sum.norm();
      if (!(nn > 0.0)) return Decision::kSplit;
      const Vec3 nrm = normal_sum / nn;
      const auto [lo, hi] = vertex_box(cell);
      Vec3 x = project_along(*field_, iso_, mass_in_cell(q, cell), normal_sum, lo, hi);
      x = project_to_surface(*field_, iso_, x, lo, hi);
      for (const HermiteSample& h : crossings)
        if (std::fabs(nrm.dot(h.point - x)) > options_.distance_tol) return Decision::kSplit;
    }
    const double s = static_cast<double>(cell.size());
    if (options_.error == OctreeOptions::Error::kFeatureSensitive) {
      if (feature_error(v, s) > options_.error_tol) return Decision::kSplit;
    } else {
      const Qef q = lattice_qef(*this, cell, 2, v);
      if (solve_in_cell(q, cell).residual > options_.error_tol) return Decision::kSplit;
    }
    if (options_.error_field != nullptr) {
      const std::int64_t h = cell.size() / 2;
      for (int t = 0; t < 27; ++t) {
        const Index3 p{cell.origin()[0] + (t % 3) * h - kOctreeOffset,
                       cell.origin()[1] + (t / 3 % 3) * h - kOctreeOffset,
                       cell.origin()[2] + (t / 9) * h - kOctreeOffset};
        if (p[0] < 0 || p[1] < 0 || p[2] < 0 || p[0] >= dims_[0] || p[1] >= dims_[1] ||
            p[2] >= dims_[2])
          continue;
        if (options_.error_field->sample(p[0], p[1], p[2]) > options_.error_tol)
          return Decision::kSplit;
      }
    }
    return Decision::kLeaf;
  };

  std::vector<Index3> current{{0, 0, 0}};
  for (int level = 0; level <= depth_ && !current.empty(); ++level) {
    std::vector<Decision> decision(current.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, current.size(), 64),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t i = r.begin(); i != r.end(); ++i)
                          decision[i] = decide(level, current[i]);
                      });
    auto& set = nodes_[static_cast<size_t>(level)];
    set.reserve(current.size());
    std::vector<Index3> next;
    for (size_t i = 0; i < current.size(); ++i) {
      set.insert(pack(current[i]));
      if (decision[i] == Decision::kSplit)
        for (int c = 0; c < 8; ++c) next.push_back(child_of(current[i], c));
    }
    stats_.cells_visited += static_cast<std::int64_t>(current.size());
    current.swap(next);
  }
  stats_.seconds_refine = seconds_since(t0);
}

bool Octree::has_node(int level, const Index3& index) const {
  return nodes_[static_cast<size_t>(level)].count(pack(index)) != 0;
}

void Octree::ensure_node(int level, const Index3& index) {
  if (has_node(level, index)) return;
  int m = level - 1;
  while (!has_node(m, shifted(index, level - m))) --m;
  // The node found at level m is a leaf: split it and its descendants on the way to `index`.
  for (int j = m; j < level; ++j) {
    const Index3 parent = shifted(index, level - j);
    for (int c = 0; c < 8; ++c)
      nodes_[static_cast<size_t>(j + 1)].insert(pack(child_of(parent, c)));
    ++stats_.balance_splits;
  }
}

void Octree::balance() {
  const int d = options_.max_level_difference;
  for (int level = depth_; level > d; --level) {
    const auto& set = nodes_[static_cast<size_t>(level)];
    const bool finest = level == depth_;
    std::vector<std::uint64_t> parents;
    for (std::uint64_t k : set) {
      const Index3 p = unpack(k);
      if (!finest && has_node(level + 1, child_of(p, 0))) continue;
      parents.push_back(pack(shifted(p, 1)));
    }
    std::sort(parents.begin(), parents.end());
    parents.erase(std::unique(parents.begin(), parents.end()), parents.end());
    const std::int64_t n = std::int64_t{1} << (level - 1);
    for (std::uint64_t pk : parents) {
      const Index3 p = unpack(pk);
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const Index3 q{p[0] + dx, p[1] + dy, p[2] + dz};
            if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= n || q[1] >= n || q[2] >= n) continue;
            ensure_node(level - d, shifted(q, d - 1));
          }
    }
  }
}

std::uint64_t Octree::morton_key(int level, const Index3& index) const {
  return morton(scaled(index, std::int64_t{1} << (depth_ - level))) << 5 |
         static_cast<std::uint64_t>(level);
}

void Octree::collect_leaves() {
  keys_.clear();
  stats_.leaves_per_level.fill(0);
  for (int level = 0; level <= depth_; ++level) {
    for (std::uint64_t k : nodes_[static_cast<size_t>(level)]) {
      const Index3 p = unpack(k);
      if (level < depth_ && has_node(level + 1, child_of(p, 0))) continue;
      keys_.push_back(morton_key(level, p));
      ++stats_.leaves_per_level[static_cast<size_t>(level)];
    }
  }
  std::sort(keys_.begin(), keys_.end());
  stats_.leaves = static_cast<std::int64_t>(keys_.size());
  std::int64_t het = 0;
  for (size_t i = 0; i < keys_.size(); ++i) het += heterogeneous(i) ? 1 : 0;
  stats_.heterogeneous_leaves = het;
}

// ---- queries
// --------------------------------------------------------------------------------------

OctreeCell Octree::leaf(std::size_t i) const {
  OctreeCell c;
  c.level = leaf_level(i);
  c.index = shifted(unmorton(keys_[i] >> 5), depth_ - c.level);
  return c;
}

Index3 Octree::leaf_origin(std::size_t i) const { return unmorton(keys_[i] >> 5); }

std::int64_t Octree::find_leaf(const OctreeCell& cell) const {
  if (cell.level < 0 || cell.level > depth_) return -1;
  const std::int64_t n = std::int64_t{1} << cell.level;
  for (int a = 0; a < 3; ++a)
    if (cell.index[static_cast<size_t>(a)] < 0 || cell.index[static_cast<size_t>(a)] >= n)
      return -1;
  const std::uint64_t key = morton_key(cell.level, cell.index);
  const auto it = std::lower_bound(keys_.begin(), keys_.end(), key);
  if (it == keys_.end() || *it != key) return -1;
  return it - keys_.begin();
}

std::int64_t Octree::leaf_containing(const Index3& voxel) const {
  const std::int64_t n = root_size();
  for (int a = 0; a < 3; ++a)
    if (voxel[static_cast<size_t>(a)] < 0 || voxel[static_cast<size_t>(a)] >= n) return -1;
  const std::uint64_t key = morton(voxel) << 5 | 31u;
  const auto it = std::upper_bound(keys_.begin(), keys_.end(), key);
  if (it == keys_.begin()) return -1;
  return (it - keys_.begin()) - 1;
}

bool Octree::heterogeneous(std::size_t i) const {
  const Index3 o = leaf_origin(i);
  const std::int64_t s = leaf_size(i);
  bool in = false, out = false;
  for (int c = 0; c < 8; ++c)
    (inside({o[0] + (c & 1) * s, o[1] + (c >> 1 & 1) * s, o[2] + (c >> 2 & 1) * s}) ? in : out) =
        true;
  return in && out;
}

namespace {

// Leaves whose boxes touch or overlap the box [lo, lo + s] (octree coordinates), among the leaves
// inside the aligned cell with minimum corner `cell` and size `cs`.
template <typename F>
void for_leaves_in(const std::vector<std::uint64_t>& keys, const Index3& cell, std::int64_t cs,
                   F&& f) {
  const std::uint64_t first = morton(cell) << 5;
  const std::uint64_t count = static_cast<std::uint64_t>(cs) * static_cast<std::uint64_t>(cs) *
                              static_cast<std::uint64_t>(cs);
  const std::uint64_t last = (morton(cell) + count) << 5;
  for (auto it = std::lower_bound(keys.begin(), keys.end(), first); it != keys.end() && *it < last;
       ++it)
    f(static_cast<std::size_t>(it - keys.begin()));
}

}  // namespace

std::array<int, 26> Octree::neighbour_levels(std::size_t i) const {
  std::array<int, 26> out{};
  const Index3 o = leaf_origin(i);
  const std::int64_t s = leaf_size(i);
  const int level = leaf_level(i);
  int slot = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        const Index3 m{o[0] + dx * s, o[1] + dy * s, o[2] + dz * s};
        const std::int64_t j = leaf_containing(m);
        int result = -1;
        if (j >= 0) {
          result = leaf_level(static_cast<size_t>(j));
          if (result > level) {
            result = level;
            for_leaves_in(keys_, m, s, [&](std::size_t k) {
              const Index3 ko = leaf_origin(k);
              const std::int64_t ks = leaf_size(k);
              bool touch = true;
              for (int a = 0; a < 3; ++a) {
                const size_t t = static_cast<size_t>(a);
                if (ko[t] > o[t] + s || ko[t] + ks < o[t]) touch = false;
              }
              if (touch) result = std::max(result, leaf_level(k));
            });
          }
        }
        out[static_cast<size_t>(slot++)] = result;
      }
  return out;
}

std::vector<std::size_t> Octree::neighbours(std::size_t i) const {
  std::vector<std::size_t> out;
  const Index3 o = leaf_origin(i);
  const std::int64_t s = leaf_size(i);
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        const Index3 m{o[0] + dx * s, o[1] + dy * s, o[2] + dz * s};
        const std::int64_t j = leaf_containing(m);
        if (j < 0) continue;
        if (leaf_level(static_cast<size_t>(j)) <= leaf_level(i)) {
          out.push_back(static_cast<size_t>(j));
          continue;
        }
        for_leaves_in(keys_, m, s, [&](std::size_t k) {
          const Index3 ko = leaf_origin(k);
          const std::int64_t ks = leaf_size(k);
          for (int a = 0; a < 3; ++a) {
            const size_t t = static_cast<size_t>(a);
            if (ko[t] > o[t] + s || ko[t] + ks < o[t]) return;
          }
          out.push_back(k);
        });
      }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<MinimalEdge> Octree::minimal_edges(bool sign_change_only) const {
  constexpr size_t kChunk = 2048;
  const size_t chunks = (keys_.size() + kChunk - 1) / kChunk;
  std::vector<std::vector<MinimalEdge>> parts(chunks);
  const std::int64_t n = root_size();
  tbb::parallel_for(size_t{0}, chunks, [&](size_t chunk) {
    auto& out = parts[chunk];
    const size_t end = std::min(keys_.size(), (chunk + 1) * kChunk);
    for (size_t i = chunk * kChunk; i < end; ++i) {
      if (sign_change_only && !heterogeneous(i)) continue;
      const int level = leaf_level(i);
      const Index3 o = leaf_origin(i);
      const std::int64_t s = leaf_size(i);
      for (int e = 0; e < 12; ++e) {
        const int axis = e / 4, u = (axis + 1) % 3, w = (axis + 2) % 3;
        const int du = e & 1, dw = e >> 1 & 1;
        MinimalEdge edge;
        edge.start = o;
        edge.start[static_cast<size_t>(u)] += du * s;
        edge.start[static_cast<size_t>(w)] += dw * s;
        Index3 end_point = edge.start;
        end_point[static_cast<size_t>(axis)] += s;
        edge.start_inside = inside(edge.start);
        edge.end_inside = inside(end_point);
        if (sign_change_only && !edge.sign_change()) continue;
        edge.axis = axis;
        edge.level = level;
        // Ring positions (-u,-w), (+u,-w), (+u,+w), (-u,+w) around the edge; this leaf sits at
        // the position opposite its offsets.
        static constexpr int kPu[4] = {-1, 0, 0, -1}, kPw[4] = {-1, -1, 0, 0};
        const int self = du ? (dw ? 0 : 3) : (dw ? 1 : 2);
        bool keep = true;
        for (int q = 0; q < 4 && keep; ++q) {
          if (q == self) {
            edge.ring[static_cast<size_t>(q)] = static_cast<std::int32_t>(i);
            continue;
          }
          Index3 m = edge.start;
          m[static_cast<size_t>(u)] += kPu[q] * s;
          m[static_cast<size_t>(w)] += kPw[q] * s;
          if (m[static_cast<size_t>(u)] < 0 || m[static_cast<size_t>(w)] < 0 ||
              m[static_cast<size_t>(u)] >= n || m[static_cast<size_t>(w)] >= n) {
            keep = false;
            break;
          }
          const std::int64_t j = leaf_containing(m);
          const int lj = leaf_level(static_cast<size_t>(j));
          if (lj > level) keep = false;               // subdivided there: not minimal
          if (lj == level && q < self) keep = false;  // an earlier leaf of this size owns it
          edge.ring[static_cast<size_t>(q)] = static_cast<std::int32_t>(j);
        }
        if (keep) out.push_back(edge);
      }
    }
  });
  std::vector<MinimalEdge> all;
  size_t total = 0;
  for (const auto& p : parts) total += p.size();
  all.reserve(total);
  for (auto& p : parts) all.insert(all.end(), p.begin(), p.end());
  return all;
}

LeafSurface Octree::leaf_surface(std::size_t i, std::uint8_t flipped_faces) const {
  LeafSurface out;
  const OctreeCell c = leaf(i);
  const CellProbe cell(*this, c.level, c.index);
  if (c.level < depth_) {
    const int sub = std::min(c.level + options_.max_level_difference, depth_) - c.level;
    const int n = 1 << sub;
    std::vector<double> v(static_cast<size_t>((n + 1) * (n + 1) * (n + 1)));
    cell.lattice(n, v.data());
    Vec3 normal_sum = Vec3::Zero();
    const Qef q = lattice_qef(*this, cell, n, v.data(), &normal_sum);
    const Qef::Solution sol = solve_in_cell(q, cell);
    out.mass_points.push_back(mass_in_cell(q, cell));
    if (field_->dense() != nullptr) {
      // The mass point of a curved patch lies off it: moved onto the surface along the patch's
      // mean normal (robust where the gradient vanishes), then by Newton steps.
      const auto [lo, hi] = vertex_box(cell);
      Vec3& m = out.mass_points.back();
      m = project_along(*field_, iso_, m, normal_sum, lo, hi);
      m = project_to_surface(*field_, iso_, m, lo, hi);
    }
    out.vertices.push_back(field_->dense() != nullptr ? out.mass_points.back() : sol.x);
    out.residuals.push_back(sol.residual);
    return out;
  }
  // A voxel cell: one vertex per sheet.
  double v[8];
  cell.lattice(1, v);
  UnionFind uf;
  link_boundary(1, v, uf, flipped_faces);
  std::array<int, 12> root{};
  std::array<int, 12> component{};
  int components = 0;
  std::array<Qef, 12> qefs;
  std::array<std::pair<Vec3, Vec3>, 12> sheet_box;  // bounding box of each sheet's crossings
  for (int e = 0; e < 12; ++e) {
    const int axis = e / 4, u = (axis + 1) % 3, w = (axis + 2) % 3;
    int p[3] = {0, 0, 0};
    p[u] = e & 1;
    p[w] = e >> 1 & 1;
    const int lo = p[0] + 2 * (p[1] + 2 * p[2]);
    const int hi = lo + (1 << axis);
    component[static_cast<size_t>(e)] = -1;
    if ((v[lo] >= 0.0) == (v[hi] >= 0.0)) continue;
    const int r = uf.find(3 * lo + axis);
    int id = -1;
    for (int k = 0; k < components; ++k)
      if (root[static_cast<size_t>(k)] == r) id = k;
    if (id < 0) {
      id = components++;
      root[static_cast<size_t>(id)] = r;
    }
    component[static_cast<size_t>(e)] = id;
    out.crossing_edges = static_cast<std::uint16_t>(out.crossing_edges | 1u << e);
    const Index3 start{cell.origin()[0] + p[0], cell.origin()[1] + p[1], cell.origin()[2] + p[2]};
    const HermiteSample h = long_edge_crossing(*this, start, axis, 1, v[lo] + iso_, v[hi] + iso_);
    qefs[static_cast<size_t>(id)].add(h.point, h.normal);
    auto& box = sheet_box[static_cast<size_t>(id)];
    if (qefs[static_cast<size_t>(id)].count() == 1) box = {h.point, h.point};
    box.first = box.first.cwiseMin(h.point);
    box.second = box.second.cwiseMax(h.point);
  }
  if (components == 0) {
    out.vertices.push_back(to_index(to_vec(cell.origin()) + Vec3::Constant(0.5)));
    out.mass_points.push_back(out.vertices.back());
    out.residuals.push_back(0.0);
    return out;
  }
  for (int k = 0; k < components; ++k) {
    Qef::Solution sol = solve_in_cell(qefs[static_cast<size_t>(k)], cell);
    if (components > 1) {
      // Several sheets share the cell: each vertex stays within its own crossings' box, so that
      // the sheets' vertices cannot pass each other.
      const auto [lo, hi] = vertex_box(cell);
      const auto& box = sheet_box[static_cast<size_t>(k)];
      const Vec3 blo = box.first.cwiseMax(lo).cwiseMin(hi);
      const Vec3 bhi = box.second.cwiseMax(lo).cwiseMin(hi);
      sol = qefs[static_cast<size_t>(k)].solve(blo, bhi);
    }
    out.mass_points.push_back(mass_in_cell(qefs[static_cast<size_t>(k)], cell));
    if (field_->dense() != nullptr && components == 1) {
      // Moved onto the surface (not with several sheets: their vertices would cross).
      const auto [lo, hi] = vertex_box(cell);
      out.mass_points.back() = project_to_surface(*field_, iso_, out.mass_points.back(), lo, hi);
    }
    // Stored data: the normals of a voxel's trilinear interpolant are noisy and its minimiser
    // buys little at this scale, while it makes neighbouring vertices fold; the mass point does
    // not.
    out.vertices.push_back(field_->dense() != nullptr ? out.mass_points.back() : sol.x);
    out.residuals.push_back(sol.residual);
  }
  for (int e = 0; e < 12; ++e)
    out.edge_vertex[static_cast<size_t>(e)] =
        static_cast<std::int8_t>(std::max(component[static_cast<size_t>(e)], 0));
  return out;
}

std::array<int, 4> cell_face_edges(int f) {
  const int w = f / 2, side = f % 2;
  std::array<int, 4> out{};
  int n = 0;
  for (int e = 0; e < 12; ++e) {
    const int a = e / 4;
    if (a == w) continue;
    const int offset = w == (a + 1) % 3 ? (e & 1) : (e >> 1 & 1);
    if (offset == side) out[static_cast<size_t>(n++)] = e;
  }
  return out;
}

void Octree::refine(const std::vector<std::size_t>& leaves) {
  std::vector<OctreeCell> cells;
  for (std::size_t i : leaves) cells.push_back(leaf(i));
  for (const OctreeCell& c : cells) {
    if (c.level >= depth_) continue;
    for (int k = 0; k < 8; ++k)
      nodes_[static_cast<size_t>(c.level + 1)].insert(pack(child_of(c.index, k)));
  }
  const auto t0 = Clock::now();
  balance();
  collect_leaves();
  stats_.seconds_balance += seconds_since(t0);
}

}  // namespace octomesh
