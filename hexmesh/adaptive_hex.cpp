// Adaptive all-hex meshes: a balanced 27-tree of cubes over the finest grid's dual hexes; where a
// cube meets finer cubes, a pillow layer inside the coarse side whose hexes are 3 x 3 -> 1 blocks
// (hexmesh/hex_templates.h transition_block()).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <chrono>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/errors.h"
#include "hexmesh/hex_lattice.h"
#include "hexmesh/hex_templates.h"
#include "hexmesh/hexahedralize.h"
#include "octree/octree.h"
#include "quality/hex_improve.h"

namespace octomesh {

namespace {

using hexdetail::Lattice;
using hexdetail::Sampler;

enum CubeState { kOutside, kLeaf, kRefined, kCoarser };

// Cubes of one 3-refinement level: level k has dims[k] cubes per axis, each 3^(K - k) fine
// vertices wide (cube c covers the fine vertices [c * w, (c + 1) * w) per axis).
struct Tree {
  int levels = 0;  // K
  std::vector<Index3> dims;
  std::vector<std::int64_t> width;
  std::vector<std::vector<std::uint8_t>> any, all;  // region vertices: some / all
  std::vector<std::vector<std::uint8_t>> refined;   // levels 0 .. K - 1

  size_t id(int k, std::int64_t i, std::int64_t j, std::int64_t l) const {
    return static_cast<size_t>(i + dims[k][0] * (j + dims[k][1] * l));
  }
  bool inside(int k, std::int64_t i, std::int64_t j, std::int64_t l) const {
    return i >= 0 && j >= 0 && l >= 0 && i < dims[k][0] && j < dims[k][1] && l < dims[k][2];
  }
  bool leaf(int k, std::int64_t i, std::int64_t j, std::int64_t l) const {
    if (k < levels && refined[k][id(k, i, j, l)]) return false;
    return k == 0 || refined[k - 1][id(k - 1, i / 3, j / 3, l / 3)];
  }
  // The 8 cubes of level k around lattice vertex (vi, vj, vl) (cube c at offset (c & 1,
  // c >> 1 & 1, c >> 2 & 1) - 1): kOutside (off the grid or no region vertex), kLeaf (a region
  // leaf of level k), kRefined, kCoarser (inside a coarser leaf).
  std::array<int, 8> states(int k, std::int64_t vi, std::int64_t vj, std::int64_t vl) const {
    std::array<int, 8> out;
    for (int c = 0; c < 8; ++c) {
      const std::int64_t a = vi - 1 + (c & 1), b = vj - 1 + (c >> 1 & 1), e = vl - 1 + (c >> 2 & 1);
      if (!inside(k, a, b, e) || !any[static_cast<size_t>(k)][id(k, a, b, e)]) {
        out[c] = kOutside;
      } else if (k < levels && refined[static_cast<size_t>(k)][id(k, a, b, e)]) {
        out[c] = kRefined;
      } else {
        out[c] = leaf(k, a, b, e) ? kLeaf : kCoarser;
      }
    }
    return out;
  }
  // The layer's shift of lattice vertex v of level k: -1 / +1 per axis away from the refined
  // cubes across the faces at v of the level's leaves (0: not on such a face). `twisted`: the
  // faces ask for both directions along one axis.
  std::array<int, 3> shift(int k, std::int64_t vi, std::int64_t vj, std::int64_t vl,
                           bool* twisted) const {
    const std::array<int, 8> st8 = states(k, vi, vj, vl);
    std::array<int, 3> sh{0, 0, 0};
    for (int c = 0; c < 8; ++c) {
      if (st8[c] != kLeaf) continue;
      for (int a = 0; a < 3; ++a) {
        if (st8[c ^ (1 << a)] != kRefined) continue;
        const int dir = (c >> a & 1) ? 1 : -1;  // toward the leaf, away from the face
        if (sh[a] == -dir) *twisted = true;
        sh[a] = dir;
      }
    }
    return sh;
  }
};

template <class F>
void for_each_cube(const Index3& d, F&& f) {
  for (std::int64_t l = 0; l < d[2]; ++l)
    for (std::int64_t j = 0; j < d[1]; ++j)
      for (std::int64_t i = 0; i < d[0]; ++i) f(i, j, l);
}

// Refines the parent of every refined cube and the parents of its 26 neighbours that hold region
// vertices, finest level first, so that no region leaf shares a vertex with a leaf two levels
// finer.
void balance(Tree& t) {
  for (int j = t.levels - 1; j >= 1; --j) {
    for_each_cube(t.dims[j], [&](std::int64_t a, std::int64_t b, std::int64_t c) {
      if (!t.refined[j][t.id(j, a, b, c)]) return;
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const std::int64_t x = a + dx, y = b + dy, z = c + dz;
            if (!t.inside(j, x, y, z)) continue;
            const size_t p = t.id(j - 1, x / 3, y / 3, z / 3);
            if ((dx == 0 && dy == 0 && dz == 0) || t.any[j - 1][p]) t.refined[j - 1][p] = 1;
          }
    });
  }
}

// The block's inner points (template height 1/4 of the layer) are placed at this height: the four
// hexes under the block's whole face then have their worst corner at 0.27 instead of 0.17 in a
// layer a quarter of the cube deep (the nine hexes over the 3 x 3 face keep 0.88 or better).
constexpr double kBlockInnerHeight = 0.1;

// The layer's point at template coordinates p (x, y along the face, z from the face (0) to the
// copies (1)): bilinear over the face, linear across; z of the block's inner points remapped.
Vec3 block_position(const std::array<Vec3, 4>& outer, const std::array<Vec3, 4>& inner,
                    std::array<double, 3> p) {
  if (p[2] == 0.25) p[2] = kBlockInnerHeight;
  Vec3 x = Vec3::Zero();
  for (int q = 0; q < 4; ++q) {
    const double wu = (q & 1) ? p[0] : 1 - p[0], wv = (q >> 1) ? p[1] : 1 - p[1];
    x += wu * wv * ((1 - p[2]) * outer[static_cast<size_t>(q)] + p[2] * inner[static_cast<size_t>(q)]);
  }
  return x;
}

// Whether the leaf (i, j, l) of level k and the transition blocks on its faces keep a 9-point
// scaled Jacobian above kLayerMinScaledJacobian with the layer's copies in place (in the cube's
// own units, before any point moves to the surface).
constexpr double kLayerMinScaledJacobian = 0.05;

bool layer_shapes_ok(const Tree& t, int k, std::int64_t i, std::int64_t j, std::int64_t l) {
  static constexpr int kVtkBits[8] = {0, 1, 3, 2, 4, 5, 7, 6};
  std::array<Vec3, 8> corner, moved;
  bool any_shift = false;
  for (int b = 0; b < 8; ++b) {
    bool twisted = false;
    const std::array<int, 3> sh = t.shift(k, i + (b & 1), j + (b >> 1 & 1), l + (b >> 2 & 1), &twisted);
    if (twisted) return false;
    corner[b] = Vec3(b & 1, b >> 1 & 1, b >> 2 & 1);
    moved[b] = corner[b] + 0.25 * Vec3(sh[0], sh[1], sh[2]);
    any_shift = any_shift || sh[0] || sh[1] || sh[2];
  }
  if (!any_shift) return true;
  auto sj = [](std::array<Vec3, 8> p) {
    const double s = hex_scaled_jacobian9(p);
    // Either orientation counts: the transition blocks are oriented when they are emitted.
    std::swap(p[1], p[3]);
    std::swap(p[5], p[7]);
    return std::max(s, hex_scaled_jacobian9(p));
  };
  std::array<Vec3, 8> hex;
  for (int c = 0; c < 8; ++c) hex[c] = moved[kVtkBits[c]];
  if (sj(hex) <= kLayerMinScaledJacobian) return false;
  for (int f = 0; f < 6; ++f) {
    const int a = f / 2, side = f % 2, b = (a + 1) % 3, c = (a + 2) % 3;
    std::array<std::int64_t, 3> nb{i, j, l};
    nb[a] += side ? 1 : -1;
    if (!t.inside(k, nb[0], nb[1], nb[2]) ||
        !t.refined[static_cast<size_t>(k)][t.id(k, nb[0], nb[1], nb[2])])
      continue;
    std::array<Vec3, 4> outer, inner;
    for (int q = 0; q < 4; ++q) {
      int bits = side << a;
      bits |= (q & 1) << b;
      bits |= (q >> 1) << c;
      outer[q] = corner[bits];
      inner[q] = moved[bits];
    }
    for (const auto& bh : transition_block()) {
      std::array<Vec3, 8> p;
      for (int v = 0; v < 8; ++v) p[v] = block_position(outer, inner, bh[v]);
      if (sj(p) <= kLayerMinScaledJacobian) return false;
    }
  }
  return true;
}

// A point of a transition block inside its layer hex: template coordinates p over the face
// points `outer` and the copies `inner`.
struct BlockPoint {
  std::int32_t id;
  std::array<std::int32_t, 4> outer, inner;
  std::array<double, 3> p;
};

// The block points placed again from the actual face points and copies (the face's points of
// boundary cells moved to their QEF points in place_points); a point whose move leaves a hex
// invalid (9-point scaled Jacobian <= tol::kHexValidScaledJacobian) goes back, with the other
// moved points of that hex, until every hex is valid (as it was). Returns how many moved.
std::int64_t follow_face_points(Mesh& mesh, const std::vector<BlockPoint>& block_points) {
  std::vector<Vec3> old(block_points.size());
  std::vector<char> moved(mesh.points.size(), 0);
  std::vector<size_t> slot(mesh.points.size(), 0);
  for (size_t b = 0; b < block_points.size(); ++b) {
    const BlockPoint& bp = block_points[b];
    std::array<Vec3, 4> ox, ix;
    for (size_t q = 0; q < 4; ++q) {
      ox[q] = mesh.points[static_cast<size_t>(bp.outer[q])];
      ix[q] = mesh.points[static_cast<size_t>(bp.inner[q])];
    }
    const size_t id = static_cast<size_t>(bp.id);
    old[b] = mesh.points[id];
    const Vec3 x = block_position(ox, ix, bp.p);
    if ((x - old[b]).squaredNorm() == 0.0) continue;
    mesh.points[id] = x;
    moved[id] = 1;
    slot[id] = b;
  }
  for (;;) {
    std::int64_t reverted = 0;
    for (const auto& hex : mesh.hexes.cells) {
      bool any = false;
      for (std::int32_t v : hex) any = any || moved[static_cast<size_t>(v)];
      if (!any) continue;
      std::array<Vec3, 8> p;
      for (int c = 0; c < 8; ++c) p[c] = mesh.points[static_cast<size_t>(hex[c])];
      if (hex_scaled_jacobian9(p) > tol::kHexValidScaledJacobian) continue;
      for (std::int32_t v : hex) {
        const size_t pv = static_cast<size_t>(v);
        if (!moved[pv]) continue;
        mesh.points[pv] = old[slot[pv]];
        moved[pv] = 0;
        ++reverted;
      }
    }
    if (reverted == 0) break;
  }
  return std::count(moved.begin(), moved.end(), 1);
}

std::uint64_t point_key(const std::array<std::int64_t, 3>& d) {
  return static_cast<std::uint64_t>(d[0] + 2) | static_cast<std::uint64_t>(d[1] + 2) << 21 |
         static_cast<std::uint64_t>(d[2] + 2) << 42;
}

}  // namespace

Mesh hexahedralize_adaptive(const GridField& field, const HexOptions& options, HexStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  const int depth = hexdetail::check_hex_options(field, options);
  if (options.refinement_levels < 0 || options.refinement_levels > 5) {
    throw InputError("--refinements " + std::to_string(options.refinement_levels) +
                     ": accepted 0 to 5");
  }
  const GridGeometry& geom = field.geometry();
  HexStats local;
  HexStats& st = stats ? *stats : local;
  st = HexStats{};
  st.voxel_level = depth;
  const Sampler s(field, options.iso, options.exterior);
  HexOptions level_options = options;
  if (options.level < 0 && options.octree.max_level >= 0) {
    if (options.octree.max_level > depth) {
      throw InputError("--max-level " + std::to_string(options.octree.max_level) +
                       ": accepted -1 or 0 to " + std::to_string(depth) +
                       " (the voxel level of this grid)");
    }
    level_options.level = options.octree.max_level;
  }
  const int level = hexdetail::choose_level(s, depth, level_options, st);
  const std::int64_t h = st.cell_voxels;
  Lattice lat = hexdetail::make_lattice(s, h);
  st.manifold_fixes = hexdetail::remove_pinches(lat);
  for (const auto r : lat.region) st.region_vertices += r;
  if (st.region_vertices == 0) {
    throw MeshingError(std::string("hexahedralize: no grid vertex of level ") +
                       std::to_string(level) + " is " +
                       (options.exterior ? "below" : "at or above") + " iso " +
                       std::to_string(options.iso) + ": no hex");
  }

  // The octree's leaf size over every fine vertex (fine units, rounded down).
  const auto t_octree = std::chrono::steady_clock::now();
  std::vector<std::int64_t> allowed_fine(lat.region.size(), 0);
  {
    OctreeOptions oo = options.octree;
    if (oo.max_level < 0 || oo.max_level > level) oo.max_level = level;
    const Octree tree(field, options.iso, oo);
    st.octree_leaves = static_cast<std::int64_t>(tree.leaf_count());
    const std::int64_t root = tree.root_size();
    for (std::int64_t k = 0; k < lat.n[2]; ++k)
      for (std::int64_t j = 0; j < lat.n[1]; ++j)
        for (std::int64_t i = 0; i < lat.n[0]; ++i) {
          const Index3 v{std::min(i * h, root - 1), std::min(j * h, root - 1),
                         std::min(k * h, root - 1)};
          const std::int64_t leaf = tree.leaf_containing(v);
          allowed_fine[lat.id(i, j, k)] =
              leaf < 0 ? 0 : tree.leaf_size(static_cast<size_t>(leaf)) / h;
        }
  }
  st.seconds_octree =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_octree).count();

  // The 27-tree: pyramids of region flags, then refinement.
  Tree t;
  const int K = options.refinement_levels;
  t.levels = K;
  t.dims.resize(static_cast<size_t>(K + 1));
  t.width.resize(static_cast<size_t>(K + 1));
  std::int64_t top = 1;
  for (int k = 0; k < K; ++k) top *= 3;
  for (int k = 0; k <= K; ++k) {
    t.width[static_cast<size_t>(k)] = top;
    for (int a = 0; a < 3; ++a) {
      const std::int64_t roots = (lat.n[a] + t.width[0] - 1) / t.width[0];
      t.dims[static_cast<size_t>(k)][a] = roots * (t.width[0] / top);
    }
    top /= 3;
  }
  t.any.resize(static_cast<size_t>(K + 1));
  t.all.resize(static_cast<size_t>(K + 1));
  t.refined.resize(static_cast<size_t>(K));
  for (int k = K; k >= 0; --k) {
    const Index3& d = t.dims[static_cast<size_t>(k)];
    const size_t n = static_cast<size_t>(d[0] * d[1] * d[2]);
    auto& any = t.any[static_cast<size_t>(k)];
    auto& all = t.all[static_cast<size_t>(k)];
    any.assign(n, 0);
    all.assign(n, 1);
    if (k == K) {
      for_each_cube(d, [&](std::int64_t i, std::int64_t j, std::int64_t l) {
        const size_t c = t.id(k, i, j, l);
        const bool in = i < lat.n[0] && j < lat.n[1] && l < lat.n[2];
        const size_t v = in ? lat.id(i, j, l) : 0;
        any[c] = in && lat.region[v];
        all[c] = any[c];
      });
      continue;
    }
    const size_t kc = static_cast<size_t>(k + 1);
    for_each_cube(t.dims[kc], [&](std::int64_t i, std::int64_t j, std::int64_t l) {
      const size_t c = t.id(k, i / 3, j / 3, l / 3), f = t.id(k + 1, i, j, l);
      any[c] = any[c] | t.any[kc][f];
      all[c] = all[c] & t.all[kc][f];
    });
    auto& refined = t.refined[static_cast<size_t>(k)];
    refined.assign(n, 0);
    const std::int64_t w = t.width[static_cast<size_t>(k)];
    // Refined when it holds both region and other vertices, or when it is wider than the
    // octree leaf over its centre vertex.
    for_each_cube(d, [&](std::int64_t i, std::int64_t j, std::int64_t l) {
      const size_t c = t.id(k, i, j, l);
      if (!any[c]) return;
      const std::int64_t ci = i * w + (w - 1) / 2, cj = j * w + (w - 1) / 2, cl = l * w + (w - 1) / 2;
      const bool in = ci < lat.n[0] && cj < lat.n[1] && cl < lat.n[2];
      refined[c] = !all[c] || (in && w > allowed_fine[lat.id(ci, cj, cl)]);
    });
  }
  // Balance; then, around every vertex of a level where region leaves of that level (K) meet
  // refined cubes (F), the K leaves are refined too when a non-region cube is there as well (the
  // layer would end on the boundary) or when the K cubes are pinched or twisted (the layer would
  // not be a manifold), until no such vertex is left.
  static const std::array<bool, 256> pinched = hexdetail::pinched_configurations();
  for (;;) {
    balance(t);
    std::int64_t refined_now = 0;
    for (int k = 0; k < K; ++k) {
      const Index3& d = t.dims[static_cast<size_t>(k)];
      for_each_cube({d[0] + 1, d[1] + 1, d[2] + 1}, [&](std::int64_t vi, std::int64_t vj,
                                                         std::int64_t vl) {
        const std::array<int, 8> st8 = t.states(k, vi, vj, vl);
        int cfg = 0;
        bool f = false, n = false;
        for (int c = 0; c < 8; ++c) {
          if (st8[c] == kLeaf) cfg |= 1 << c;
          f = f || st8[c] == kRefined;
          n = n || st8[c] == kOutside;
        }
        if (!f || cfg == 0 || (!n && !pinched[static_cast<size_t>(cfg)])) return;
        for (int c = 0; c < 8; ++c) {
          if (st8[c] != kLeaf) continue;
          const std::int64_t a = vi - 1 + (c & 1), b = vj - 1 + (c >> 1 & 1),
                             e = vl - 1 + (c >> 2 & 1);
          t.refined[static_cast<size_t>(k)][t.id(k, a, b, e)] = 1;
          ++refined_now;
        }
      });
    }
    if (refined_now == 0) {
      // Leaves whose hex or transition blocks the layer would make (nearly) flat: refined too.
      for (int k = 0; k < K; ++k) {
        for_each_cube(t.dims[static_cast<size_t>(k)], [&](std::int64_t i, std::int64_t j,
                                                           std::int64_t l) {
          const size_t c = t.id(k, i, j, l);
          if (!t.any[static_cast<size_t>(k)][c] || !t.leaf(k, i, j, l)) return;
          if (layer_shapes_ok(t, k, i, j, l)) return;
          t.refined[static_cast<size_t>(k)][c] = 1;
          ++refined_now;
        });
      }
    }
    st.closure_refinements += refined_now;
    if (refined_now == 0) break;
  }

  // The hexes. Points of the cube lattices are keyed by their doubled fine coordinates
  // (integers: cube corners sit at fine cell centres, lattice points of level k + 1 at thirds
  // of level-k cubes); the copies of the layer by level and vertex; the side points of the layer
  // by their edge.
  Mesh mesh;
  std::unordered_map<std::uint64_t, std::int32_t> point_of, copy_of, side_of[2];
  std::vector<Vec3> centre, qef;
  std::vector<char> boundary;
  std::vector<BlockPoint> dependents;
  const Index3& dims = s.dims();
  auto new_point = [&](const Vec3& x) {
    centre.push_back(x);
    qef.push_back(x);
    boundary.push_back(0);
    return static_cast<std::int32_t>(centre.size() - 1);
  };
  auto add_point = [&](const std::array<std::int64_t, 3>& d) {
    const auto [it, fresh] =
        point_of.emplace(point_key(d), static_cast<std::int32_t>(centre.size()));
    if (!fresh) return it->second;
    const bool cell = (d[0] & 1) && (d[1] & 1) && (d[2] & 1);
    Vec3 x;
    for (int a = 0; a < 3; ++a) {
      const double idx = 0.5 * static_cast<double>(d[a] * h) - static_cast<double>(kOctreeOffset);
      x[a] = std::clamp(idx, 0.0, static_cast<double>(dims[a] - 1));
    }
    bool on_boundary = false;
    Vec3 q = x;
    if (cell) {
      const std::int64_t ci = (d[0] - 1) / 2, cj = (d[1] - 1) / 2, ck = (d[2] - 1) / 2;
      const hexdetail::CellBox box = hexdetail::cell_box(lat, dims, ci, cj, ck);
      x = 0.5 * (box.lo + box.hi);
      int in = 0;
      for (int c = 0; c < 8; ++c)
        in += lat.region[lat.id(ci + (c & 1), cj + (c >> 1 & 1), ck + (c >> 2 & 1))];
      on_boundary = in > 0 && in < 8;
      q = on_boundary && !options.centres_only ? hexdetail::boundary_point(s, lat, ci, cj, ck, box)
                                               : x;
    }
    centre.push_back(x);
    qef.push_back(q);
    boundary.push_back(on_boundary);
    return it->second;
  };
  auto shift_of = [&](int k, std::int64_t vi, std::int64_t vj, std::int64_t vl) {
    bool twisted = false;
    const std::array<int, 3> sh = t.shift(k, vi, vj, vl, &twisted);
    if (twisted) {
      throw MeshingError("hexahedralize: the transition layer of level " + std::to_string(k) +
                         " is twisted at a vertex");
    }
    return sh;
  };
  auto corner_d = [&](int k, std::int64_t vi, std::int64_t vj, std::int64_t vl) {
    const std::int64_t w = t.width[static_cast<size_t>(k)];
    return std::array<std::int64_t, 3>{2 * vi * w - 1, 2 * vj * w - 1, 2 * vl * w - 1};
  };
  // The point of vertex v for the leaves of level k: its copy when the layer moves it.
  auto vertex_point = [&](int k, std::int64_t vi, std::int64_t vj, std::int64_t vl) {
    const std::array<std::int64_t, 3> d = corner_d(k, vi, vj, vl);
    const std::int32_t original = add_point(d);
    const std::array<int, 3> sh = shift_of(k, vi, vj, vl);
    if (sh[0] == 0 && sh[1] == 0 && sh[2] == 0) return original;
    const std::uint64_t key = point_key(d) ^ (static_cast<std::uint64_t>(k + 1) << 60);
    const auto it = copy_of.find(key);
    if (it != copy_of.end()) return it->second;
    // A quarter of the cube: a corner moved along all three axes stays off the plane of its
    // three neighbours (a third would put it on it).
    const double layer = 0.25 * static_cast<double>(t.width[static_cast<size_t>(k)] * h);
    Vec3 x = centre[static_cast<size_t>(original)];
    for (int a = 0; a < 3; ++a) x[a] += layer * sh[a];
    const std::int32_t id = new_point(x);
    copy_of.emplace(key, id);
    return id;
  };
  auto add_hex = [&](std::array<std::int32_t, 8> cell) {
    std::array<Vec3, 8> p;
    for (int c = 0; c < 8; ++c) p[c] = centre[static_cast<size_t>(cell[c])];
    Vec3 dv[3] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
    static constexpr int kBits[8] = {0, 1, 3, 2, 4, 5, 7, 6};
    for (int c = 0; c < 8; ++c)
      for (int a = 0; a < 3; ++a) dv[a] += ((kBits[c] >> a & 1) ? 0.25 : -0.25) * p[c];
    if (dv[0].dot(dv[1].cross(dv[2])) < 0)
      cell = {cell[0], cell[3], cell[2], cell[1], cell[4], cell[7], cell[6], cell[5]};
    mesh.hexes.add(cell);
  };
  static constexpr int kVtk[8] = {0, 1, 3, 2, 4, 5, 7, 6};  // VTK corner -> corner bits
  const auto& block = transition_block();
  for (int k = 0; k <= K; ++k) {
    for_each_cube(t.dims[static_cast<size_t>(k)], [&](std::int64_t i, std::int64_t j,
                                                       std::int64_t l) {
      if (!t.any[static_cast<size_t>(k)][t.id(k, i, j, l)] || !t.leaf(k, i, j, l)) return;
      ++st.leaves_per_level[static_cast<size_t>(k)];
      std::array<std::int32_t, 8> cube;
      for (int c = 0; c < 8; ++c) {
        const int b = kVtk[c];
        const std::int64_t vi = i + (b & 1), vj = j + (b >> 1 & 1), vl = l + (b >> 2 & 1);
        cube[c] = k < K ? vertex_point(k, vi, vj, vl) : add_point(corner_d(k, vi, vj, vl));
      }
      add_hex(cube);
      if (k == K) return;
      // A transition block on every face shared with a refined cube.
      for (int f = 0; f < 6; ++f) {
        const int a = f / 2, side = f % 2, b = (a + 1) % 3, c = (a + 2) % 3;
        std::array<std::int64_t, 3> nb{i, j, l};
        nb[a] += side ? 1 : -1;
        if (!t.inside(k, nb[0], nb[1], nb[2]) ||
            !t.refined[static_cast<size_t>(k)][t.id(k, nb[0], nb[1], nb[2])])
          continue;
        ++st.transition_blocks;
        // Face corner (u, v) in {0, 1}^2: vertex = cube origin + side along a, u along b, v
        // along c.
        std::array<std::int32_t, 4> outer, inner;
        std::array<std::array<std::int64_t, 3>, 4> od;
        for (int q = 0; q < 4; ++q) {
          const int u = q & 1, v = q >> 1;
          std::array<std::int64_t, 3> vv{i, j, l};
          vv[a] += side;
          vv[b] += u;
          vv[c] += v;
          od[q] = corner_d(k, vv[0], vv[1], vv[2]);
          outer[q] = add_point(od[q]);
          inner[q] = vertex_point(k, vv[0], vv[1], vv[2]);
          if (inner[q] == outer[q]) {
            throw MeshingError("hexahedralize: a transition face of level " +
                               std::to_string(k) + " has a vertex the layer does not move");
          }
        }
        auto position = [&](const std::array<double, 3>& p) {
          std::array<Vec3, 4> ox, ix;
          for (int q = 0; q < 4; ++q) {
            ox[static_cast<size_t>(q)] = centre[static_cast<size_t>(outer[static_cast<size_t>(q)])];
            ix[static_cast<size_t>(q)] = centre[static_cast<size_t>(inner[static_cast<size_t>(q)])];
          }
          return block_position(ox, ix, p);
        };
        // A new point of the block, remembered with its frame so that it follows the face's
        // points when they move to the surface.
        auto block_new_point = [&](const std::array<double, 3>& p) {
          const std::int32_t id = new_point(position(p));
          dependents.push_back({id, outer, inner, p});
          return id;
        };
        std::unordered_map<std::uint64_t, std::int32_t> inner_points;
        auto block_point = [&](const std::array<double, 3>& p) -> std::int32_t {
          const int ux = static_cast<int>(std::lround(p[0] * 3)),
                    uy = static_cast<int>(std::lround(p[1] * 3));
          if (p[2] == 0.0) {
            std::array<std::int64_t, 3> d = od[0];
            for (int e = 0; e < 3; ++e)
              d[e] += (od[1][e] - od[0][e]) / 3 * ux + (od[2][e] - od[0][e]) / 3 * uy;
            return add_point(d);
          }
          if (p[2] == 1.0) return inner[static_cast<size_t>((ux / 3) | (uy / 3) << 1)];
          if (p[2] == 0.5) {
            // On a side: the edge from face corner qa to qb, at `third` thirds from qa.
            int qa, qb, third;
            if (uy == 0 || uy == 3) {
              qa = uy == 0 ? 0 : 2;
              qb = qa + 1;
              third = ux;
            } else {
              qa = ux == 0 ? 0 : 1;
              qb = qa + 2;
              third = uy;
            }
            std::int32_t ea = outer[static_cast<size_t>(qa)], eb = outer[static_cast<size_t>(qb)];
            if (ea > eb) {
              std::swap(ea, eb);
              third = 3 - third;
            }
            auto& m = side_of[third - 1];
            const std::uint64_t key =
                static_cast<std::uint64_t>(ea) << 32 | static_cast<std::uint32_t>(eb);
            const auto it = m.find(key);
            if (it != m.end()) return it->second;
            const std::int32_t id = block_new_point(p);
            m.emplace(key, id);
            return id;
          }
          const std::uint64_t key = static_cast<std::uint64_t>(ux * 4 + uy);
          const auto it = inner_points.find(key);
          if (it != inner_points.end()) return it->second;
          const std::int32_t id = block_new_point(p);
          inner_points.emplace(key, id);
          return id;
        };
        for (const auto& bh : block) {
          std::array<std::int32_t, 8> cell;
          for (int q = 0; q < 8; ++q) cell[q] = block_point(bh[q]);
          add_hex(cell);
        }
      }
    });
  }
  st.boundary_cells = std::count(boundary.begin(), boundary.end(), 1);
  hexdetail::place_points(mesh, geom, centre, qef, boundary, options, st);
  follow_face_points(mesh, dependents);
  st.hexes = static_cast<std::int64_t>(mesh.hexes.size());
  st.points = static_cast<std::int64_t>(mesh.points.size());
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return mesh;
}

}  // namespace octomesh
