#include "tetmesh/tetrahedralize.h"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/errors.h"
#include "contour/adaptive_dc.h"
#include "contour/surface.h"
#include "octree/octree.h"
#include "quality/predicates.h"
#include "quality/validate.h"
#include "tetmesh/kernel_repair.h"

namespace octomesh {

bool any_sample_inside(const GridField& field, double iso);

namespace {

using Tet = std::array<std::int32_t, 4>;
using Tri = std::array<std::int32_t, 3>;

// Local index (in the leaf) of the minimal edge for the leaf at ring position q (octree.h): the
// leaf at (-u, -v) holds the edge at its (+u, +v) side, and so on.
constexpr int kRingLocalEdge[4] = {3, 2, 0, 1};

// Interior-point candidates of a fan, as fractions of the way from the apex (or the edge's middle)
// to the centroid of the ring.
constexpr double kSteinerFractions[] = {0.5, 0.3, 0.7, 0.15, 0.85, 0.05, 0.95};

// Moving an interior vertex whose tets are not all positive: rounds, and the positions tried (as
// fractions of the way to the centroid of its neighbours).
constexpr int kRelocationRounds = 12;
constexpr double kRelocationFractions[] = {0.25, 0.5, 0.75, 1.0, 0.1, 0.4, 0.6, 0.9};

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Collects points and tets; every tet is checked with the exact orientation predicate. Tets are
// given in index-space orientation and flipped when the grid's index -> physical map reverses
// orientation.
class TetBuilder {
 public:
  TetBuilder(std::vector<Vec3> points, bool flip, TetStats* stats)
      : points_(std::move(points)), flip_(flip), stats_(stats) {}

  std::int32_t add_point(const Vec3& p) {
    points_.push_back(p);
    return static_cast<std::int32_t>(points_.size() - 1);
  }
  const Vec3& point(std::int32_t i) const { return points_[static_cast<size_t>(i)]; }

  // The triangles of a ring of n = 3 or 4 ids (counter-clockwise), a quad split along diagonal 0
  // (r0-r2) or 1 (r1-r3).
  static std::vector<Tri> ring_triangles(const std::int32_t* ring, int n, int diagonal) {
    if (n == 3) return {{ring[0], ring[1], ring[2]}};
    if (diagonal == 0) return {{ring[0], ring[1], ring[2]}, {ring[0], ring[2], ring[3]}};
    return {{ring[1], ring[2], ring[3]}, {ring[1], ring[3], ring[0]}};
  }

  // The pyramid of a sign-change edge: `ring` (n = 3 or 4 distinct ids, counter-clockwise seen
  // from the +axis end), `diagonal` 0 (r0-r2) or 1 (r1-r3) for n = 4, apex at the start (lower)
  // or the end of the edge.
  void pyramid(std::int32_t apex, bool apex_is_start, const std::int32_t* ring, int n,
               int diagonal) {
    std::vector<Tri> faces;  // outward, index-space orientation
    std::vector<Tri> base = ring_triangles(ring, n, diagonal);
    for (Tri& t : base) {
      if (!apex_is_start) std::swap(t[1], t[2]);
      faces.push_back(t);
    }
    std::vector<Tet> plain;
    for (const Tri& t : base) plain.push_back({t[0], t[2], t[1], apex});
    if (commit_if_positive(plain)) return;
    for (int i = 0; i < n; ++i) {
      const std::int32_t a = ring[i], b = ring[(i + 1) % n];
      faces.push_back(apex_is_start ? Tri{apex, b, a} : Tri{apex, a, b});
    }
    Vec3 centroid = Vec3::Zero();
    for (int i = 0; i < n; ++i) centroid += point(ring[i]);
    centroid /= n;
    if (fan(faces, point(apex), centroid)) return;
    commit(plain);
    ++stats_->unresolved;
    ++stats_->unresolved_pyramids;
  }

  // The tets of pyramid_with_band's fan from the apex (index-space orientation), and the faces
  // of its cap (the base and the band, outward) in `faces`.
  std::vector<Tet> band_fan(std::int32_t apex, bool apex_is_start, const std::int32_t* ring,
                            const std::array<std::int32_t, 2>* at, int diagonal, int count,
                            std::vector<Tri>* faces) const {
    std::vector<Tri> cap = ring_triangles(ring, count, diagonal);
    for (int q = 0; q < count; ++q) {
      const int n = (q + 1) % count;
      const std::int32_t vq = ring[q], vn = ring[n], rq = at[q][0], rn = at[q][1];
      if (rq == vq && rn == vn) continue;
      if (rn == vn) {
        cap.push_back({vn, vq, rq});
      } else if (rq == vq) {
        cap.push_back({vn, vq, rn});
      } else if (std::min(vq, rn) < std::min(vn, rq)) {
        cap.push_back({vn, vq, rn});
        cap.push_back({vq, rq, rn});
      } else {
        cap.push_back({vn, vq, rq});
        cap.push_back({vn, rq, rn});
      }
    }
    std::vector<Tet> fanned;
    for (Tri t : cap) {
      if (!apex_is_start) std::swap(t[1], t[2]);
      if (faces != nullptr) faces->push_back(t);
      fanned.push_back({t[0], t[2], t[1], apex});
    }
    return fanned;
  }

  // A tet in index-space orientation (as pyramid / diamond build them): positive, and a size-free
  // shape measure (signed volume over the cube of the mean edge length; > 0 when positive).
  bool positive_as_built(const Tet& t) const { return positive(oriented(t)); }
  double shape_as_built(const Tet& t) const {
    const Tet o = oriented(t);
    const Vec3 &a = point(o[0]), &b = point(o[1]), &c = point(o[2]), &d = point(o[3]);
    const double volume = (b - a).dot((c - a).cross(d - a)) / 6.0;
    const double mean = ((b - a).norm() + (c - a).norm() + (d - a).norm() + (c - b).norm() +
                         (d - b).norm() + (d - c).norm()) / 6.0;
    return mean > 0.0 ? volume / (mean * mean * mean) : 0.0;
  }

  // The pyramid of a sign-change edge whose side faces use other points than the surface
  // vertices `ring` (the base): the side face of ring edge q -> q + 1 is (apex, at[q][0],
  // at[q][1]), at[q][0] in ring cell q and at[q][1] in ring cell q + 1 (the points its slot uses,
  // see tetrahedralize_uniform). Where they differ from (ring[q], ring[q + 1]) the band between
  // the side polygon and the base is closed by the triangles of the quad (v_{q+1}, v_q, a_q,
  // a_{q+1}) (a triangle where one end agrees; a quad is split along its diagonal with the
  // smaller end id), which the pyramid across the same surface edge shares; the element is
  // fanned from the apex.
  // `ring` has n = 3 or 4 distinct ids (the adaptive octree's 3-leaf rings give triangles).
  void pyramid_with_band(std::int32_t apex, bool apex_is_start, const std::int32_t* ring,
                         const std::array<std::int32_t, 2>* at, int diagonal, int count = 4) {
    std::vector<Tri> faces;  // outward, index-space orientation
    const std::vector<Tet> fanned = band_fan(apex, apex_is_start, ring, at, diagonal, count, &faces);
    if (commit_if_positive(fanned)) {
      stats_->band_tets += static_cast<std::int64_t>(fanned.size()) - (count - 2);
      return;
    }
    // The side polygon: per ring edge its two points, and between consecutive ring edges the
    // edge within their common cell where the two slots use different points of it.
    std::vector<std::int32_t> polygon;
    for (int q = 0; q < count; ++q) {
      for (std::int32_t v : at[q])
        if (polygon.empty() || polygon.back() != v) polygon.push_back(v);
    }
    while (polygon.size() > 1 && polygon.back() == polygon.front()) polygon.pop_back();
    Vec3 centroid = Vec3::Zero();
    for (size_t i = 0; i < polygon.size(); ++i) {
      const std::int32_t a = polygon[i], b = polygon[(i + 1) % polygon.size()];
      faces.push_back(apex_is_start ? Tri{apex, b, a} : Tri{apex, a, b});
      centroid += point(a);
    }
    centroid /= static_cast<double>(polygon.size());
    if (fan(faces, point(apex), centroid)) return;
    commit(fanned);
    ++stats_->unresolved;
    ++stats_->unresolved_pyramids;
  }

  // The diamond of an interior edge from `s` to `e` with `ring` (n = 3 or 4 distinct ids,
  // counter-clockwise seen from e).
  void diamond(std::int32_t s, std::int32_t e, const std::int32_t* ring, int n) {
    std::vector<Tet> around;
    for (int i = 0; i < n; ++i) around.push_back({s, e, ring[i], ring[(i + 1) % n]});
    if (commit_if_positive(around)) return;
    const std::int32_t* r = ring;
    std::vector<std::vector<Tet>> across;
    if (n == 3) {
      across.push_back({{r[0], r[1], r[2], e}, {r[0], r[2], r[1], s}});
    } else {
      across.push_back({{r[0], r[1], r[2], e},
                        {r[0], r[2], r[3], e},
                        {r[0], r[2], r[1], s},
                        {r[0], r[3], r[2], s}});
      across.push_back({{r[1], r[2], r[3], e},
                        {r[1], r[3], r[0], e},
                        {r[1], r[3], r[2], s},
                        {r[1], r[0], r[3], s}});
    }
    for (const auto& split : across)
      if (commit_if_positive(split)) {
        ++stats_->split_across;
        return;
      }
    std::vector<Tri> faces;
    for (int i = 0; i < n; ++i) {
      faces.push_back({e, ring[i], ring[(i + 1) % n]});
      faces.push_back({s, ring[(i + 1) % n], ring[i]});
    }
    Vec3 centroid = Vec3::Zero();
    for (int i = 0; i < n; ++i) centroid += point(ring[i]);
    centroid /= n;
    if (fan(faces, 0.5 * (point(s) + point(e)), centroid)) return;
    commit(around);
    ++stats_->unresolved;
  }

  std::vector<Vec3>& points() { return points_; }
  std::vector<Tet>& tets() { return tets_; }
  // Tets already in physical orientation: appended when every one is positive.
  bool add_if_positive(const std::vector<Tet>& split) {
    for (const Tet& t : split)
      if (!positive(t)) return false;
    tets_.insert(tets_.end(), split.begin(), split.end());
    return true;
  }
  bool positive(const Tet& t) const {
    return orient3d(point(t[0]), point(t[1]), point(t[2]), point(t[3])) > 0;
  }

 private:
  Tet oriented(const Tet& t) const { return flip_ ? Tet{t[1], t[0], t[2], t[3]} : t; }
  bool commit_if_positive(const std::vector<Tet>& split) {
    for (const Tet& t : split)
      if (!positive(oriented(t))) return false;
    commit(split);
    return true;
  }
  void commit(const std::vector<Tet>& split) {
    for (const Tet& t : split) tets_.push_back(oriented(t));
  }
  // Fans the closed polyhedron bounded by `faces` (outward) from an added interior point on the
  // segment from `from` to `to`; false (nothing added) when no candidate sees every face.
  bool fan(const std::vector<Tri>& faces, const Vec3 from, const Vec3 to) {
    const std::int32_t x = add_point(Vec3::Zero());
    for (double t : kSteinerFractions) {
      points_.back() = from + t * (to - from);
      std::vector<Tet> split;
      for (const Tri& f : faces) split.push_back({f[0], f[2], f[1], x});
      if (commit_if_positive(split)) {
        ++stats_->steiner_points;
        return true;
      }
    }
    points_.pop_back();
    return false;
  }

  std::vector<Vec3> points_;
  std::vector<Tet> tets_;
  bool flip_;
  TetStats* stats_;
};

// Per cell crossed by the surface: the surface vertex that each inside corner's pyramids and
// diamonds use (corner c = bx + 2 by + 4 bz), -1 for outside corners.
using CornerVertices = std::array<std::int32_t, 8>;

bool grid_flips_orientation(const GridGeometry& g) {
  const Mat3 m = g.direction * g.spacing.asDiagonal();
  return m.determinant() < 0.0;
}

}  // namespace

SurfaceOptions tet_surface_options(const TetOptions& options) {
  SurfaceOptions s;
  s.iso = options.iso;
  s.quads = false;
  s.adaptive = options.adaptive;
  s.octree = options.octree;
  s.split_far_leaves = false;  // see SurfaceOptions::split_far_leaves
  s.split_intersecting_leaves = true;
  return s;
}

namespace {

// Sorted vertex triple of a triangle, as a key.
struct TriKey {
  std::int32_t a, b, c;
  bool operator<(const TriKey& o) const {
    return a != o.a ? a < o.a : b != o.b ? b < o.b : c < o.c;
  }
  bool operator==(const TriKey& o) const { return a == o.a && b == o.b && c == o.c; }
};
TriKey tri_key(std::int32_t a, std::int32_t b, std::int32_t c) {
  if (a > b) std::swap(a, b);
  if (b > c) std::swap(b, c);
  if (a > b) std::swap(a, b);
  return {a, b, c};
}

// ---- uniform: the voxel grid ---------------------------------------------------------------

class UniformGrid {
 public:
  UniformGrid(const GridField& field, double iso) : g_(field.geometry()) {
    n_ = g_.dims;
    inside_.resize(static_cast<size_t>(g_.sample_count()));
    const float* dense = field.dense();
    std::vector<float> slice;
    if (dense == nullptr) slice.resize(static_cast<size_t>(n_[0] * n_[1]));
    for (std::int64_t k = 0; k < n_[2]; ++k) {
      const float* s = dense != nullptr ? dense + k * n_[0] * n_[1] : slice.data();
      if (dense == nullptr) field.sample_block({0, 0, k}, {n_[0], n_[1], 1}, slice.data());
      for (std::int64_t t = 0; t < n_[0] * n_[1]; ++t)
        inside_[static_cast<size_t>(k * n_[0] * n_[1] + t)] = s[t] >= iso ? 1 : 0;
    }
    cell_slot_.assign(static_cast<size_t>((n_[0] + 1) * (n_[1] + 1) * (n_[2] + 1)), -1);
  }

  bool inside(const Index3& p) const {
    for (int a = 0; a < 3; ++a)
      if (p[a] < 0 || p[a] >= n_[a]) return false;
    return inside_[static_cast<size_t>(g_.flat_index(p[0], p[1], p[2]))] != 0;
  }
  // Cells have minimum corners in [-1, n - 1] per axis (the outer layer included).
  std::int64_t cell_id(const Index3& c) const {
    return (c[0] + 1) + (n_[0] + 1) * ((c[1] + 1) + (n_[1] + 1) * (c[2] + 1));
  }
  bool valid_cell(const Index3& c) const {
    for (int a = 0; a < 3; ++a)
      if (c[a] < -1 || c[a] > n_[a] - 1) return false;
    return true;
  }
  std::int64_t edge_key(int axis, const Index3& v) const {
    const std::int64_t packed = (v[0] + 1) + (n_[0] + 2) * ((v[1] + 1) + (n_[1] + 2) * (v[2] + 1));
    return packed * 3 + axis;
  }
  const Index3& dims() const { return n_; }
  const GridGeometry& geometry() const { return g_; }
  std::vector<std::int32_t>& cell_slot() { return cell_slot_; }

 private:
  const GridGeometry& g_;
  Index3 n_;
  std::vector<std::uint8_t> inside_;
  std::vector<std::int32_t> cell_slot_;  // per cell: index into the crossed cells, or -1
};

Index3 floor_index(const Vec3& p) {
  return {static_cast<std::int64_t>(std::floor(p[0])), static_cast<std::int64_t>(std::floor(p[1])),
          static_cast<std::int64_t>(std::floor(p[2]))};
}

int corner_of(const Index3& p, const Index3& cell) {
  return static_cast<int>((p[0] - cell[0]) + 2 * (p[1] - cell[1]) + 4 * (p[2] - cell[2]));
}

[[noreturn]] void surface_mismatch(const std::string& what) {
  throw MeshingError("tetrahedralize: the dual-contouring surface does not match the grid (" +
                     what + ")");
}

void tetrahedralize_uniform(const GridField& field, const TetOptions& options, const Mesh& surface,
                            TetBuilder& out, TetStats& stats, std::vector<std::int32_t>& marked) {
  UniformGrid grid(field, options.iso);
  {
    // Reserve what the tets and points will need (a doubling vector would briefly hold twice
    // that): one tet per surface triangle and four per inside edge, one point per inside sample
    // and about one cell centre per inside sample, plus a little for fans and added points.
    const Index3 d = grid.dims();
    std::int64_t inside_samples = 0, inside_edges = 0;
    for (std::int64_t k = 0; k < d[2]; ++k)
      for (std::int64_t j = 0; j < d[1]; ++j)
        for (std::int64_t i = 0; i < d[0]; ++i) {
          if (!grid.inside({i, j, k})) continue;
          ++inside_samples;
          inside_edges += (grid.inside({i + 1, j, k}) ? 1 : 0) + (grid.inside({i, j + 1, k}) ? 1 : 0) +
                          (grid.inside({i, j, k + 1}) ? 1 : 0);
        }
    const auto tets = static_cast<size_t>(surface.tris.size()) +
                      4 * static_cast<size_t>(inside_edges);
    out.tets().reserve(tets + tets / 200 + 1024);
    const size_t points = surface.points.size() + 2 * static_cast<size_t>(inside_samples);
    out.points().reserve(points + points / 100 + 1024);
  }
  const GridGeometry& g = grid.geometry();
  const Index3 n = grid.dims();
  const size_t ns = surface.points.size();

  std::vector<Index3> vertex_cell(ns);
  for (size_t v = 0; v < ns; ++v) vertex_cell[v] = floor_index(g.to_index(surface.points[v]));

  // Each surface triangle lies in three of the four cells around its sign-change edge.
  std::vector<std::pair<std::int64_t, std::int32_t>> by_edge(surface.tris.size());
  std::vector<int> tri_axis(surface.tris.size());
  std::vector<Index3> tri_edge(surface.tris.size());
  tbb::parallel_for(size_t{0}, surface.tris.size(), [&](size_t t) {
    const auto& tri = surface.tris.cells[t];
    const Index3& c0 = vertex_cell[static_cast<size_t>(tri[0])];
    const Index3& c1 = vertex_cell[static_cast<size_t>(tri[1])];
    const Index3& c2 = vertex_cell[static_cast<size_t>(tri[2])];
    int axis = -1;
    for (int a = 0; a < 3; ++a)
      if (c0[a] == c1[a] && c1[a] == c2[a]) axis = a;
    Index3 start{0, 0, 0};
    if (axis >= 0) {
      start[axis] = c0[axis];
      for (int d = 1; d <= 2; ++d) {
        const int u = (axis + d) % 3;
        start[u] = std::max({c0[u], c1[u], c2[u]});
      }
    }
    tri_axis[t] = axis;
    tri_edge[t] = start;
    by_edge[t] = {axis < 0 ? -1 : grid.edge_key(axis, start), static_cast<std::int32_t>(t)};
  });
  std::sort(by_edge.begin(), by_edge.end());

  std::vector<std::int32_t>& slot = grid.cell_slot();
  // Per crossed cell (slot): the surface vertices at each inside corner (up to one per cell edge).
  std::vector<std::array<std::array<std::int32_t, 3>, 8>> sheets;
  std::vector<CornerVertices> corners;
  std::vector<Index3> slot_cell;
  struct PendingPyramid {
    std::int32_t apex;
    bool start_in;
    int diagonal;
    std::int32_t ring[4];
    std::int32_t slot[4];
    std::int8_t corner[4];
  };
  std::vector<PendingPyramid> pyramids;
  std::vector<std::int32_t> vertex_id(static_cast<size_t>(g.sample_count()), -1);
  auto grid_vertex = [&](const Index3& p) {
    std::int32_t& id = vertex_id[static_cast<size_t>(g.flat_index(p[0], p[1], p[2]))];
    if (id < 0) {
      id = out.add_point(g.to_physical(
          Vec3(static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2]))));
    }
    return id;
  };

  for (size_t b = 0; b < by_edge.size();) {
    size_t e = b;
    while (e < by_edge.size() && by_edge[e].first == by_edge[b].first) ++e;
    if (by_edge[b].first < 0 || e - b != 2) surface_mismatch("a sign-change edge without a quad");
    const size_t t0 = static_cast<size_t>(by_edge[b].second);
    const size_t t1 = static_cast<size_t>(by_edge[b + 1].second);
    const int axis = tri_axis[t0];
    const Index3 start = tri_edge[t0];
    Index3 end = start;
    ++end[axis];
    const int u = (axis + 1) % 3, w = (axis + 2) % 3;
    std::int32_t ring[4] = {-1, -1, -1, -1};
    Index3 ring_cell[4];
    for (size_t t : {t0, t1})
      for (std::int32_t v : surface.tris.cells[t]) {
        const Index3& c = vertex_cell[static_cast<size_t>(v)];
        const int qu = c[u] < start[u] ? 0 : 1, qw = c[w] < start[w] ? 0 : 1;
        const int q = qw == 0 ? qu : 3 - qu;
        if (ring[q] >= 0 && ring[q] != v) surface_mismatch("two vertices in one ring cell");
        ring[q] = v;
        ring_cell[q] = c;
      }
    for (int q = 0; q < 4; ++q)
      if (ring[q] < 0) surface_mismatch("a quad with fewer than four cells");
    const auto& a = surface.tris.cells[t0];
    const auto& c = surface.tris.cells[t1];
    const bool has0 =
        std::count(a.begin(), a.end(), ring[0]) && std::count(c.begin(), c.end(), ring[0]);
    const bool has2 =
        std::count(a.begin(), a.end(), ring[2]) && std::count(c.begin(), c.end(), ring[2]);
    const int diagonal = has0 && has2 ? 0 : 1;
    const bool start_in = grid.inside(start), end_in = grid.inside(end);
    if (start_in == end_in) surface_mismatch("a quad around an edge without a sign change");
    const Index3& apex = start_in ? start : end;
    PendingPyramid pp;
    pp.apex = grid_vertex(apex);
    pp.start_in = start_in;
    pp.diagonal = diagonal;
    for (int q = 0; q < 4; ++q) {
      const Index3& cell = ring_cell[q];
      std::int32_t& s = slot[static_cast<size_t>(grid.cell_id(cell))];
      if (s < 0) {
        s = static_cast<std::int32_t>(sheets.size());
        sheets.emplace_back();
        for (auto& list : sheets.back()) list = {-1, -1, -1};
        slot_cell.push_back(cell);
      }
      const int corner = corner_of(apex, cell);
      auto& list = sheets[static_cast<size_t>(s)][corner];
      for (std::int32_t& v : list) {
        if (v == ring[q]) break;
        if (v < 0) {
          v = ring[q];
          break;
        }
      }
      pp.ring[q] = ring[q];
      pp.slot[q] = s;
      pp.corner[q] = static_cast<std::int8_t>(corner);
    }
    pyramids.push_back(pp);
    b = e;
  }

  // Per crossed cell and inside corner, the point that the side faces of every pyramid and
  // diamond at that corner use in that cell: the surface vertex when the corner's inside
  // component (corners joined by inside edges or by a sheet they share) touches one sheet, else
  // one added point per component (see pyramid_with_band).
  corners.resize(sheets.size());
  for (size_t s = 0; s < sheets.size(); ++s) {
    std::array<bool, 8> in{};
    const Index3& o = slot_cell[s];
    for (int c = 0; c < 8; ++c)
      in[c] = grid.inside({o[0] + (c & 1), o[1] + (c >> 1 & 1), o[2] + (c >> 2 & 1)});
    int parent[8];
    for (int c = 0; c < 8; ++c) parent[c] = c;
    auto find = [&](int c) {
      while (parent[c] != c) c = parent[c] = parent[parent[c]];
      return c;
    };
    const auto& sh = sheets[s];
    for (int c = 0; c < 8; ++c) {
      if (!in[c]) continue;
      for (int bit = 1; bit < 8; bit <<= 1) {
        const int d = c | bit;
        if (d != c && in[d]) parent[find(c)] = find(d);
      }
      for (int d = c + 1; d < 8; ++d)
        for (std::int32_t v : sh[c])
          if (v >= 0 && std::count(sh[d].begin(), sh[d].end(), v) > 0) parent[find(c)] = find(d);
    }
    CornerVertices& cv = corners[s];
    cv.fill(-1);
    for (int root = 0; root < 8; ++root) {
      if (!in[root] || find(root) != root) continue;
      std::vector<std::int32_t> distinct;
      Vec3 corner_sum = Vec3::Zero();
      int members = 0;
      for (int c = 0; c < 8; ++c) {
        if (!in[c] || find(c) != root) continue;
        ++members;
        corner_sum += Vec3(static_cast<double>(o[0] + (c & 1)), static_cast<double>(o[1] + (c >> 1 & 1)),
                           static_cast<double>(o[2] + (c >> 2 & 1)));
        for (std::int32_t v : sh[c])
          if (v >= 0 && std::find(distinct.begin(), distinct.end(), v) == distinct.end())
            distinct.push_back(v);
      }
      if (distinct.empty()) surface_mismatch("an inside corner of a crossed cell without a sheet");
      std::int32_t point = distinct[0];
      if (distinct.size() > 1) {
        ++stats.sheet_conflicts;
        Vec3 sheet_sum = Vec3::Zero();
        for (std::int32_t v : distinct) sheet_sum += out.point(v);
        const Vec3 at = 0.5 * sheet_sum / static_cast<double>(distinct.size()) +
                        0.5 * g.to_physical(corner_sum / static_cast<double>(members));
        point = out.add_point(at);
      }
      for (int c = 0; c < 8; ++c)
        if (in[c] && find(c) == root) cv[c] = point;
    }
  }
  // A side face of a pyramid lies in a slot (a grid face and an inside corner of it), which the
  // element of the other edge of that face at that corner shares: both use the component points
  // of the two cells, except where both are pyramids whose quads share the surface edge dual to
  // that face (the same sheet in both cells): there the slot uses that surface edge (and no
  // band fills the wedge twice). Surface edges next to component points, with their apexes:
  auto edge_key = [](std::int32_t a, std::int32_t b) {
    return static_cast<std::uint64_t>(std::min(a, b)) << 32 |
           static_cast<std::uint64_t>(std::max(a, b));
  };
  std::unordered_map<std::uint64_t, std::vector<std::int32_t>> edge_apexes;
  std::vector<char> banded(pyramids.size(), 0);
  for (size_t i = 0; i < pyramids.size(); ++i) {
    const PendingPyramid& pp = pyramids[i];
    for (int q = 0; q < 4; ++q)
      if (corners[static_cast<size_t>(pp.slot[q])][pp.corner[q]] != pp.ring[q]) banded[i] = 1;
    if (!banded[i]) continue;
    for (int q = 0; q < 4; ++q) edge_apexes[edge_key(pp.ring[q], pp.ring[(q + 1) % 4])];
  }
  if (!edge_apexes.empty()) {
    for (const PendingPyramid& pp : pyramids)
      for (int q = 0; q < 4; ++q) {
        const auto it = edge_apexes.find(edge_key(pp.ring[q], pp.ring[(q + 1) % 4]));
        if (it != edge_apexes.end()) it->second.push_back(pp.apex);
      }
  }
  for (size_t i = 0; i < pyramids.size(); ++i) {
    const PendingPyramid& pp = pyramids[i];
    ++stats.pyramids;
    if (!banded[i]) {
      out.pyramid(pp.apex, pp.start_in, pp.ring, 4, pp.diagonal);
      continue;
    }
    std::array<std::int32_t, 2> at[4];
    for (int q = 0; q < 4; ++q) {
      const int next = (q + 1) % 4;
      const auto& apexes = edge_apexes[edge_key(pp.ring[q], pp.ring[next])];
      if (apexes.size() != 2) surface_mismatch("a surface edge not in two quads");
      if (apexes[0] == apexes[1]) {
        at[q] = {pp.ring[q], pp.ring[next]};
      } else {
        at[q] = {corners[static_cast<size_t>(pp.slot[q])][pp.corner[q]],
                 corners[static_cast<size_t>(pp.slot[next])][pp.corner[next]]};
      }
    }
    out.pyramid_with_band(pp.apex, pp.start_in, pp.ring, at, pp.diagonal);
  }

  std::vector<std::int32_t> centre_id(slot.size(), -1);
  auto ring_point = [&](const Index3& cell, const Index3& at) {
    const size_t id = static_cast<size_t>(grid.cell_id(cell));
    const std::int32_t s = slot[id];
    if (s >= 0) {
      const std::int32_t v = corners[static_cast<size_t>(s)][corner_of(at, cell)];
      if (v < 0) surface_mismatch("an inside corner of a crossed cell without a sheet");
      return v;
    }
    if (centre_id[id] < 0) {
      centre_id[id] = out.add_point(
          g.to_physical(Vec3(static_cast<double>(cell[0]) + 0.5, static_cast<double>(cell[1]) + 0.5,
                             static_cast<double>(cell[2]) + 0.5)));
    }
    return centre_id[id];
  };

  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const Index3 p{i, j, k};
        if (!grid.inside(p)) continue;
        for (int axis = 0; axis < 3; ++axis) {
          Index3 q = p;
          ++q[axis];
          if (!grid.inside(q)) continue;
          const int u = (axis + 1) % 3, w = (axis + 2) % 3;
          std::int32_t ring[4];
          for (int pos = 0; pos < 4; ++pos) {
            Index3 cell = p;
            const int qu = pos == 1 || pos == 2 ? 1 : 0, qw = pos >= 2 ? 1 : 0;
            cell[u] -= 1 - qu;
            cell[w] -= 1 - qw;
            ring[pos] = ring_point(cell, p);
          }
          out.diamond(grid_vertex(p), grid_vertex(q), ring, 4);
          ++stats.diamonds;
          stats.diamond_ring_points += 4;
        }
      }
}

// ---- adaptive: the octree of adaptive_dual_contour ------------------------------------------

// The adaptive surface's octree and leaf -> vertex map come from contour/ (AdaptiveSurfaceMap):
// the vertex ids are taken from there, never recovered by comparing coordinates.
void tetrahedralize_adaptive(const GridField& field, const AdaptiveSurfaceMap& map,
                             const Mesh& surface, TetBuilder& out, TetStats& stats,
                             std::vector<std::int32_t>& marked) {
  const GridGeometry& g = field.geometry();
  const Octree& tree = *map.tree;
  stats.leaves = static_cast<std::int64_t>(tree.leaf_count());
  for (size_t l = 0; l < tree.leaf_count(); ++l) {
    const Index3 o = tree.leaf_origin(l);
    const std::int64_t h = tree.leaf_size(l);
    bool all_in = true;
    for (int k = 0; k < 8 && all_in; ++k)
      all_in = tree.inside({o[0] + h * (k & 1), o[1] + h * (k >> 1 & 1), o[2] + h * (k >> 2 & 1)});
    if (all_in)
      stats.largest_inside_leaf =
          std::max(stats.largest_inside_leaf, static_cast<double>(h) * g.spacing.maxCoeff());
  }

  const std::vector<MinimalEdge> edges = tree.minimal_edges(false);
  std::vector<char> hetero(tree.leaf_count(), 0);
  for (const MinimalEdge& e : edges) {
    if (!e.start_inside && !e.end_inside) continue;
    for (std::int32_t l : e.ring)
      if (tree.heterogeneous(static_cast<size_t>(l))) hetero[static_cast<size_t>(l)] = 1;
  }
  std::vector<size_t> crossed;
  std::vector<std::int32_t> slot(tree.leaf_count(), -1);
  for (size_t l = 0; l < hetero.size(); ++l)
    if (hetero[l]) {
      slot[l] = static_cast<std::int32_t>(crossed.size());
      crossed.push_back(l);
    }
  // Per crossed leaf: the surface id of each vertex, the vertex of each edge, and (voxel-level
  // leaves with several sheets) the vertex of each inside corner.
  struct Crossed {
    std::vector<std::int32_t> ids;
    std::array<std::int8_t, 12> edge_vertex{};
    CornerVertices side{};       // leaves with several vertices: the point of each inside corner
    std::uint8_t added_mask[8]{};  // inside components that touch several sheets (corner bits)
    int added = 0;                 // how many of them
    Vec3 vertex = Vec3::Zero();    // index coordinates of the first vertex
    bool unknown = false;
  };
  std::vector<Crossed> info(crossed.size());
  tbb::parallel_for(size_t{0}, crossed.size(), [&](size_t s) {
    const size_t l = crossed[s];
    Crossed& c = info[s];
    const std::int32_t m = map.leaf_slot[l];
    if (m < 0) {
      c.unknown = true;
      return;
    }
    const LeafSurface& ls = map.surfaces[static_cast<size_t>(m)];
    for (size_t k = 0; k < ls.vertices.size(); ++k)
      c.ids.push_back(map.first_vertex[static_cast<size_t>(m)] + static_cast<std::int32_t>(k));
    c.edge_vertex = ls.edge_vertex;
    if (!ls.vertices.empty()) c.vertex = ls.vertices[0];
    if (ls.vertices.size() <= 1) return;
    const Index3 o = tree.leaf_origin(l);
    const std::int64_t h = tree.leaf_size(l);
    std::array<bool, 8> in{};
    for (int k = 0; k < 8; ++k)
      in[k] = tree.inside({o[0] + h * (k & 1), o[1] + h * (k >> 1 & 1), o[2] + h * (k >> 2 & 1)});
    // As on the uniform grid: inside corners joined by inside edges or by a sheet they both
    // touch form a component; a component touching one sheet uses that sheet's vertex, one
    // touching several gets one added point (placed below).
    std::array<std::array<std::int32_t, 3>, 8> sheets;
    for (auto& list : sheets) list = {-1, -1, -1};
    for (int e = 0; e < 12; ++e) {
      const int axis = e / 4, u = (axis + 1) % 3, w = (axis + 2) % 3;
      int p[3] = {0, 0, 0};
      p[u] = e & 1;
      p[w] = e >> 1 & 1;
      const int lo = p[0] + 2 * p[1] + 4 * p[2], hi = lo + (1 << axis);
      if (in[lo] == in[hi]) continue;
      const std::int32_t v = c.ids[static_cast<size_t>(ls.edge_vertex[e])];
      for (std::int32_t& x : sheets[static_cast<size_t>(in[lo] ? lo : hi)]) {
        if (x == v) break;
        if (x < 0) {
          x = v;
          break;
        }
      }
    }
    int parent[8];
    for (int k = 0; k < 8; ++k) parent[k] = k;
    auto find = [&](int k) {
      while (parent[k] != k) k = parent[k] = parent[parent[k]];
      return k;
    };
    for (int k = 0; k < 8; ++k) {
      if (!in[k]) continue;
      for (int bit = 1; bit < 8; bit <<= 1) {
        const int d = k | bit;
        if (d != k && in[d]) parent[find(k)] = find(d);
      }
      for (int d = k + 1; d < 8; ++d)
        for (std::int32_t v : sheets[static_cast<size_t>(k)])
          if (v >= 0 && std::count(sheets[static_cast<size_t>(d)].begin(),
                                   sheets[static_cast<size_t>(d)].end(), v) > 0)
            parent[find(k)] = find(d);
    }
    c.side.fill(-1);
    for (int root = 0; root < 8; ++root) {
      if (!in[root] || find(root) != root) continue;
      std::int32_t first = -1;
      bool several = false;
      std::uint8_t mask = 0;
      for (int k = 0; k < 8; ++k) {
        if (!in[k] || find(k) != root) continue;
        mask = static_cast<std::uint8_t>(mask | 1u << k);
        for (std::int32_t v : sheets[static_cast<size_t>(k)]) {
          if (v < 0) continue;
          if (first < 0) first = v;
          if (v != first) several = true;
        }
      }
      if (first < 0) {
        c.unknown = true;  // an inside corner of a crossed leaf without a sheet
        return;
      }
      for (int k = 0; k < 8; ++k)
        if (mask >> k & 1u) c.side[k] = first;
      if (several) c.added_mask[c.added++] = mask;
    }
  });
  // The added points of components touching several sheets: halfway between the mean of their
  // sheets' vertices and the mean of their corners (then moved by the search below).
  std::vector<std::pair<std::int32_t, size_t>> free_points;  // (point, crossed leaf)
  for (size_t s = 0; s < crossed.size(); ++s) {
    Crossed& c = info[s];
    if (c.unknown) surface_mismatch("a crossed leaf that is not a surface leaf");
    if (c.added == 0) continue;
    const Index3 o = tree.leaf_origin(crossed[s]);
    const std::int64_t h = tree.leaf_size(crossed[s]);
    for (int i = 0; i < c.added; ++i) {
      Vec3 corner_sum = Vec3::Zero(), sheet_sum = Vec3::Zero();
      int corners = 0;
      std::vector<std::int32_t> distinct;
      for (int k = 0; k < 8; ++k) {
        if (!(c.added_mask[i] >> k & 1u)) continue;
        ++corners;
        corner_sum += Octree::to_index(Vec3(static_cast<double>(o[0] + h * (k & 1)),
                                            static_cast<double>(o[1] + h * (k >> 1 & 1)),
                                            static_cast<double>(o[2] + h * (k >> 2 & 1))));
        if (std::find(distinct.begin(), distinct.end(), c.side[k]) == distinct.end())
          distinct.push_back(c.side[k]);
      }
      for (std::int32_t v : c.ids) sheet_sum += out.point(v);
      const Vec3 at = 0.5 * sheet_sum / static_cast<double>(c.ids.size()) +
                      0.5 * g.to_physical(corner_sum / static_cast<double>(corners));
      const std::int32_t id = out.add_point(at);
      for (int k = 0; k < 8; ++k)
        if (c.added_mask[i] >> k & 1u) c.side[k] = id;
      free_points.push_back({id, s});
      ++stats.sheet_conflicts;
    }
  }

  std::vector<TriKey> surface_tris;
  surface_tris.reserve(surface.tris.size());
  for (const auto& t : surface.tris.cells) surface_tris.push_back(tri_key(t[0], t[1], t[2]));
  std::sort(surface_tris.begin(), surface_tris.end());
  auto has_tri = [&](std::int32_t a, std::int32_t b, std::int32_t c) {
    return std::binary_search(surface_tris.begin(), surface_tris.end(), tri_key(a, b, c));
  };

  std::unordered_map<std::uint64_t, std::int32_t> lattice_id;
  auto lattice_vertex = [&](const Index3& p) {
    const std::uint64_t key = static_cast<std::uint64_t>(p[0]) |
                              static_cast<std::uint64_t>(p[1]) << 21 |
                              static_cast<std::uint64_t>(p[2]) << 42;
    const auto it = lattice_id.find(key);
    if (it != lattice_id.end()) return it->second;
    const Vec3 x(static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2]));
    const std::int32_t id = out.add_point(g.to_physical(Octree::to_index(x)));
    lattice_id.emplace(key, id);
    return id;
  };
  std::vector<std::int32_t> centre_id(tree.leaf_count(), -1);
  auto leaf_centre = [&](size_t l) {
    if (centre_id[l] < 0) {
      const Index3 o = tree.leaf_origin(l);
      const double h = 0.5 * static_cast<double>(tree.leaf_size(l));
      const Vec3 c(static_cast<double>(o[0]) + h, static_cast<double>(o[1]) + h,
                   static_cast<double>(o[2]) + h);
      centre_id[l] = out.add_point(g.to_physical(Octree::to_index(c)));
    }
    return centre_id[l];
  };

  // A crossed leaf that is the doubled leaf of a diamond's ring (an inside minimal edge along the
  // middle line of one of its faces, finer leaves on the other side) would put its surface vertex
  // on the wrong side of that edge when the vertex lies far from the middle of the face. Such a
  // leaf gets one added point, its surface vertex moved onto the middle planes of the leaf that
  // those edges need (bit a of mid_axes: the plane normal to axis a through the centre): there
  // every diamond around such an edge winds around it. Diamonds and the side faces of pyramids
  // use the added point; the pyramids keep the surface vertex in their base and close the band
  // between the two (pyramid_with_band), like the uniform grid's added points.
  std::vector<std::uint8_t> mid_axes(crossed.size(), 0);
  for (const MinimalEdge& e : edges) {
    if (!e.start_inside || !e.end_inside) continue;
    for (int q = 0; q < 4; ++q) {
      if (e.ring[q] != e.ring[(q + 1) % 4]) continue;
      const std::int32_t s = slot[static_cast<size_t>(e.ring[q])];
      if (s < 0 || info[static_cast<size_t>(s)].ids.size() != 1) continue;
      // Positions q, q + 1 share the side -v (q = 0), +u (1), +v (2) or -u (3): the leaf's
      // middle plane through the edge is normal to u for q even, to v for q odd.
      mid_axes[static_cast<size_t>(s)] |= static_cast<std::uint8_t>(1u << ((e.axis + 1 + q % 2) % 3));
    }
  }
  std::vector<std::int32_t> band_id(crossed.size(), -1);
  for (size_t s = 0; s < crossed.size(); ++s) {
    if (mid_axes[s] == 0) continue;
    const size_t l = crossed[s];
    const Index3 o = tree.leaf_origin(l);
    const double h = 0.5 * static_cast<double>(tree.leaf_size(l));
    Vec3 at = info[s].vertex;
    for (int a = 0; a < 3; ++a)
      if (mid_axes[s] >> a & 1u) at[a] = Octree::to_index(Vec3::Constant(static_cast<double>(o[a]) + h))[a];
    band_id[s] = out.add_point(g.to_physical(at));
    free_points.push_back({band_id[s], s});
    ++stats.band_points;
  }

  // The ring of minimal edge e: per position the point in the surface (`base`) and the point
  // that the side faces use (`side`).
  auto ring_points = [&](const MinimalEdge& e, std::int32_t* base, std::int32_t* side) {
    for (int q = 0; q < 4; ++q) {
      const size_t l = static_cast<size_t>(e.ring[q]);
      const std::int32_t s = slot[l];
      if (s < 0) {
        base[q] = side[q] = leaf_centre(l);
        continue;
      }
      const Crossed& c = info[static_cast<size_t>(s)];
      if (c.ids.size() == 1) {
        base[q] = c.ids[0];
        side[q] = band_id[static_cast<size_t>(s)] >= 0 ? band_id[static_cast<size_t>(s)] : base[q];
        continue;
      }
      Index3 end = e.start;
      end[e.axis] += std::int64_t{1} << (tree.voxel_level() - e.level);
      side[q] = c.side[corner_of(e.start_inside ? e.start : end, tree.leaf_origin(l))];
      if (side[q] < 0) surface_mismatch("an inside corner of a crossed leaf without a sheet");
      base[q] = e.sign_change()
                    ? c.ids[static_cast<size_t>(c.edge_vertex[4 * e.axis + kRingLocalEdge[q]])]
                    : side[q];
    }
  };
  struct PendingPyramid {
    std::int32_t apex;
    bool start_in;
    int diagonal;
    int count;
    std::int32_t base[4];
    std::int32_t side[4];
  };
  std::vector<PendingPyramid> pyramids;
  struct PendingDiamond {
    std::int32_t s, e;
    int count;
    std::int32_t ring[4];
  };
  std::vector<PendingDiamond> diamonds;
  for (const MinimalEdge& e : edges) {
    if (!e.start_inside && !e.end_inside) continue;
    std::int32_t ring[4], side_ring[4];
    ring_points(e, ring, side_ring);
    std::int32_t poly[4], side[4];
    int m = 0;
    for (int q = 0; q < 4; ++q)
      if (ring[q] != ring[(q + 3) % 4]) {
        side[m] = side_ring[q];
        poly[m++] = ring[q];
      }
    if (m < 3) surface_mismatch("a minimal edge with fewer than three ring points");
    Index3 end = e.start;
    end[e.axis] += std::int64_t{1} << (tree.voxel_level() - e.level);
    if (e.sign_change()) {
      int diagonal = 0;
      if (m == 4) {
        if (has_tri(poly[0], poly[1], poly[2]) && has_tri(poly[0], poly[2], poly[3])) {
          diagonal = 0;
        } else if (has_tri(poly[1], poly[2], poly[3]) && has_tri(poly[1], poly[3], poly[0])) {
          diagonal = 1;
        } else {
          surface_mismatch("a sign-change edge whose quad is not in the surface");
        }
      } else if (!has_tri(poly[0], poly[1], poly[2])) {
        surface_mismatch("a sign-change edge whose triangle is not in the surface");
      }
      PendingPyramid pp;
      pp.apex = lattice_vertex(e.start_inside ? e.start : end);
      pp.start_in = e.start_inside;
      pp.diagonal = diagonal;
      pp.count = m;
      std::copy(poly, poly + 4, pp.base);
      std::copy(side, side + 4, pp.side);
      pyramids.push_back(pp);
    } else {
      std::int32_t dpoly[4];
      int dm = 0;
      for (int q = 0; q < 4; ++q)
        if (side_ring[q] != side_ring[(q + 3) % 4]) dpoly[dm++] = side_ring[q];
      if (dm < 3) surface_mismatch("a minimal edge with fewer than three ring points");
      PendingDiamond pd;
      pd.s = lattice_vertex(e.start);
      pd.e = lattice_vertex(end);
      pd.count = dm;
      std::copy(dpoly, dpoly + 4, pd.ring);
      diamonds.push_back(pd);
    }
  }
  // A side face of a pyramid is shared with the element of the other minimal edge from its apex
  // between the same two leaves. When that element is a pyramid too (both bases hold the surface
  // edge and the apexes agree), the face uses the surface edge; otherwise the side points.
  auto edge_key = [](std::int32_t a, std::int32_t b) {
    return static_cast<std::uint64_t>(std::min(a, b)) << 32 |
           static_cast<std::uint64_t>(std::max(a, b));
  };
  std::unordered_map<std::uint64_t, std::vector<std::int32_t>> edge_apexes;
  std::vector<char> banded(pyramids.size(), 0);
  for (size_t i = 0; i < pyramids.size(); ++i) {
    const PendingPyramid& pp = pyramids[i];
    for (int q = 0; q < pp.count; ++q)
      if (pp.side[q] != pp.base[q]) banded[i] = 1;
    if (!banded[i]) continue;
    for (int q = 0; q < pp.count; ++q) edge_apexes[edge_key(pp.base[q], pp.base[(q + 1) % pp.count])];
  }
  if (!edge_apexes.empty()) {
    for (const PendingPyramid& pp : pyramids)
      for (int q = 0; q < pp.count; ++q) {
        const auto it = edge_apexes.find(edge_key(pp.base[q], pp.base[(q + 1) % pp.count]));
        if (it != edge_apexes.end()) it->second.push_back(pp.apex);
      }
  }
  std::vector<std::array<std::array<std::int32_t, 2>, 4>> pyramid_at(pyramids.size());
  for (size_t i = 0; i < pyramids.size(); ++i) {
    if (!banded[i]) continue;
    const PendingPyramid& pp = pyramids[i];
    for (int q = 0; q < pp.count; ++q) {
      const int next = (q + 1) % pp.count;
      const auto& apexes = edge_apexes[edge_key(pp.base[q], pp.base[next])];
      if (apexes.size() != 2) surface_mismatch("a surface edge not in two polygons");
      if (apexes[0] == apexes[1]) {
        pyramid_at[i][static_cast<size_t>(q)] = {pp.base[q], pp.base[next]};
      } else {
        pyramid_at[i][static_cast<size_t>(q)] = {pp.side[q], pp.side[next]};
      }
    }
  }
  // Each added point is then moved to the candidate position in its leaf (its start and a 5^3
  // lattice of the leaf) where the most of the tets it will be in are positive (exact predicate),
  // the best shape of the worst one breaking ties. Two sweeps: neighbouring added points share
  // tets.
  if (!free_points.empty()) {
    std::unordered_map<std::int32_t, size_t> band_slot;
    for (size_t i = 0; i < free_points.size(); ++i) band_slot.emplace(free_points[i].first, i);
    std::vector<std::vector<Tet>> tets_of(free_points.size());
    auto note = [&](const Tet& t) {
      for (std::int32_t v : t) {
        const auto it = band_slot.find(v);
        if (it != band_slot.end()) tets_of[it->second].push_back(t);
      }
    };
    for (const PendingDiamond& pd : diamonds)
      for (int i = 0; i < pd.count; ++i) note({pd.s, pd.e, pd.ring[i], pd.ring[(i + 1) % pd.count]});
    for (size_t i = 0; i < pyramids.size(); ++i) {
      if (!banded[i]) continue;
      const PendingPyramid& pp = pyramids[i];
      for (const Tet& t : out.band_fan(pp.apex, pp.start_in, pp.base, pyramid_at[i].data(),
                                       pp.diagonal, pp.count, nullptr))
        note(t);
    }
    constexpr double kLattice[] = {0.1, 0.3, 0.5, 0.7, 0.9};
    for (int sweep = 0; sweep < 2; ++sweep)
      for (size_t f = 0; f < free_points.size(); ++f) {
        if (tets_of[f].empty()) continue;
        const size_t s = free_points[f].second;
        Vec3& x = out.points()[static_cast<size_t>(free_points[f].first)];
        auto score = [&] {
          int positive = 0;
          double worst = std::numeric_limits<double>::infinity();
          for (const Tet& t : tets_of[f]) {
            positive += out.positive_as_built(t) ? 1 : 0;
            worst = std::min(worst, out.shape_as_built(t));
          }
          return std::make_pair(positive, worst);
        };
        Vec3 best_at = x;
        auto best = score();
        const size_t l = crossed[s];
        const Index3 o = tree.leaf_origin(l);
        const double size = static_cast<double>(tree.leaf_size(l));
        for (double fz : kLattice)
          for (double fy : kLattice)
            for (double fx : kLattice) {
              x = g.to_physical(Octree::to_index(Vec3(static_cast<double>(o[0]) + fx * size,
                                                      static_cast<double>(o[1]) + fy * size,
                                                      static_cast<double>(o[2]) + fz * size)));
              const auto sc = score();
              if (sc > best) {
                best = sc;
                best_at = x;
              }
            }
        x = best_at;
      }
  }
  for (size_t i = 0; i < pyramids.size(); ++i) {
    const PendingPyramid& pp = pyramids[i];
    ++stats.pyramids;
    if (!banded[i]) {
      out.pyramid(pp.apex, pp.start_in, pp.base, pp.count, pp.diagonal);
    } else {
      out.pyramid_with_band(pp.apex, pp.start_in, pp.base, pyramid_at[i].data(), pp.diagonal,
                            pp.count);
    }
  }
  for (const PendingDiamond& pd : diamonds) {
    out.diamond(pd.s, pd.e, pd.ring, pd.count);
    ++stats.diamonds;
    stats.diamond_ring_points += pd.count;
  }
}

// ---- repairs that keep the boundary -----------------------------------------------------------

// Fills a gap that no fan from one of its vertices fills: the gap together with the tets around
// its interior (non-surface) vertices is one region, fanned from one point (an interior vertex of
// the gap where it stands, or moved towards the centroid of the region's boundary, or the
// centroid), when every tet of the fan is positive; the region's tets are then replaced. The
// rest is fanned from an added interior point, when one sees every face of the gap.
void refill_around_cavities(TetBuilder& out, std::vector<std::vector<Tri>>& cavities,
                            std::int32_t first_interior, TetStats& stats) {
  if (cavities.empty()) return;
  std::vector<Tet>& tets = out.tets();
  const size_t np = out.points().size();
  // Tets around the interior vertices of the gaps.
  std::vector<char> wanted(np, 0);
  for (const auto& cavity : cavities)
    for (const Tri& f : cavity)
      for (std::int32_t v : f)
        if (v >= first_interior) wanted[static_cast<size_t>(v)] = 1;
  std::unordered_map<std::int32_t, std::vector<std::int32_t>> star;
  for (size_t t = 0; t < tets.size(); ++t)
    for (std::int32_t v : tets[t])
      if (wanted[static_cast<size_t>(v)]) star[v].push_back(static_cast<std::int32_t>(t));
  std::vector<char> removed(tets.size(), 0);
  std::vector<Tet> added;
  for (auto& cavity : cavities) {
    std::vector<std::int32_t> inner;
    for (const Tri& f : cavity)
      for (std::int32_t v : f)
        if (v >= first_interior) inner.push_back(v);
    std::sort(inner.begin(), inner.end());
    inner.erase(std::unique(inner.begin(), inner.end()), inner.end());
    std::vector<std::int32_t> region;
    for (std::int32_t v : inner) {
      const auto it = star.find(v);
      if (it != star.end()) region.insert(region.end(), it->second.begin(), it->second.end());
    }
    std::sort(region.begin(), region.end());
    region.erase(std::unique(region.begin(), region.end()), region.end());
    bool taken = false;
    for (std::int32_t t : region) taken = taken || removed[static_cast<size_t>(t)];
    bool done = false;
    if (!inner.empty() && !taken) {
      // The region's boundary: the gap's faces (as they are: the gap is on their positive side)
      // and the region tets' faces reversed, without the faces that occur twice.
      std::vector<std::pair<TriKey, Tri>> all;
      for (const Tri& f : cavity) all.push_back({tri_key(f[0], f[1], f[2]), f});
      for (std::int32_t t : region) {
        const Tet& tt = tets[static_cast<size_t>(t)];
        for (const auto& f : kTetFaces) {
          const Tri tri{tt[f[0]], tt[f[2]], tt[f[1]]};
          all.push_back({tri_key(tri[0], tri[1], tri[2]), tri});
        }
      }
      std::sort(all.begin(), all.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      std::vector<Tri> boundary;
      bool closed = true;
      for (size_t i = 0; i < all.size();) {
        size_t j = i;
        while (j < all.size() && all[i].first == all[j].first) ++j;
        if (j - i == 1) boundary.push_back(all[i].second);
        if (j - i > 2) closed = false;
        i = j;
      }
      Vec3 centre = Vec3::Zero();
      size_t nb = 0;
      for (const Tri& f : boundary)
        for (std::int32_t v : f) {
          centre += out.point(v);
          ++nb;
        }
      if (nb > 0) centre /= static_cast<double>(nb);
      const bool inner_on_boundary = [&] {
        for (const Tri& f : boundary)
          for (std::int32_t v : f)
            if (std::binary_search(inner.begin(), inner.end(), v)) return true;
        return false;
      }();
      if (closed && !inner_on_boundary) {
        for (std::int32_t x : inner) {
          const Vec3 old = out.point(x);
          for (double f : {0.0, 0.25, 0.5, 0.75, 1.0}) {
            out.points()[static_cast<size_t>(x)] = old + f * (centre - old);
            std::vector<Tet> split;
            for (const Tri& b : boundary) split.push_back({b[0], b[1], b[2], x});
            bool ok = true;
            for (const Tet& t : split) ok = ok && out.positive(t);
            if (ok) {
              for (std::int32_t t : region) removed[static_cast<size_t>(t)] = 1;
              added.insert(added.end(), split.begin(), split.end());
              done = true;
              break;
            }
          }
          if (done) break;
          out.points()[static_cast<size_t>(x)] = old;
        }
      }
    }
    if (!done) {
      std::vector<std::int32_t> corners;
      for (const Tri& f : cavity) corners.insert(corners.end(), f.begin(), f.end());
      std::sort(corners.begin(), corners.end());
      corners.erase(std::unique(corners.begin(), corners.end()), corners.end());
      Vec3 c = Vec3::Zero();
      for (std::int32_t v : corners) c += out.point(v);
      c /= static_cast<double>(corners.size());
      std::vector<Vec3> candidates{c};
      for (std::int32_t v : corners) candidates.push_back(0.5 * (c + out.point(v)));
      const std::int32_t x = out.add_point(c);
      std::vector<Tet> split;
      for (const Tri& f : cavity) split.push_back({f[0], f[1], f[2], x});
      for (const Vec3& at : candidates) {
        out.points().back() = at;
        bool ok = true;
        for (const Tet& t : split) ok = ok && out.positive(t);
        if (ok) {
          added.insert(added.end(), split.begin(), split.end());
          done = true;
          break;
        }
      }
      if (done) {
        ++stats.steiner_points;
      } else {
        out.points().pop_back();
        ++stats.unresolved_cavities;
      }
    }
  }
  size_t kept = 0;
  for (size_t t = 0; t < tets.size(); ++t)
    if (!removed[t]) tets[kept++] = tets[t];
  tets.resize(kept);
  tets.insert(tets.end(), added.begin(), added.end());
}

// Where one inside corner of a cell touches two surface sheets (the inside is connected across an
// ambiguous face), the pyramids on either sheet leave a closed gap between them. Its faces are
// the faces in one tet that are not surface triangles; each gap is filled by a fan from one of its
// vertices when that makes every tet positive, else by refill_around_cavities.
void close_cavities(TetBuilder& out, const Mesh& surface, std::vector<std::int32_t> marked,
                    std::int32_t first_interior, TetStats& stats) {
  if (marked.empty()) return;
  std::vector<char> is_marked(out.points().size(), 0);
  for (std::int32_t v : marked) is_marked[static_cast<size_t>(v)] = 1;
  const std::vector<Tet>& tets = out.tets();
  std::vector<std::pair<TriKey, Tri>> faces;
  for (const Tet& t : tets) {
    if (!is_marked[t[0]] && !is_marked[t[1]] && !is_marked[t[2]] && !is_marked[t[3]]) continue;
    for (const auto& f : kTetFaces) {
      const Tri tri{t[f[0]], t[f[1]], t[f[2]]};
      if (!is_marked[tri[0]] && !is_marked[tri[1]] && !is_marked[tri[2]]) continue;
      faces.push_back({tri_key(tri[0], tri[1], tri[2]), tri});
    }
  }
  std::sort(faces.begin(), faces.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<TriKey> surface_keys;
  for (const auto& t : surface.tris.cells) surface_keys.push_back(tri_key(t[0], t[1], t[2]));
  std::sort(surface_keys.begin(), surface_keys.end());
  std::vector<Tri> gap;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i;
    while (j < faces.size() && faces[j].first == faces[i].first) ++j;
    if (j - i == 1 && !std::binary_search(surface_keys.begin(), surface_keys.end(), faces[i].first))
      gap.push_back(faces[i].second);
    i = j;
  }
  if (gap.empty()) return;
  // Components of the gap faces through shared edges.
  std::vector<size_t> parent(gap.size());
  for (size_t f = 0; f < gap.size(); ++f) parent[f] = f;
  auto find = [&](size_t f) {
    while (parent[f] != f) f = parent[f] = parent[parent[f]];
    return f;
  };
  std::vector<std::pair<std::uint64_t, size_t>> edges;
  for (size_t f = 0; f < gap.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint64_t>(std::min(gap[f][k], gap[f][(k + 1) % 3]));
      const auto b = static_cast<std::uint64_t>(std::max(gap[f][k], gap[f][(k + 1) % 3]));
      edges.push_back({a << 32 | b, f});
    }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 1; i < edges.size(); ++i)
    if (edges[i].first == edges[i - 1].first)
      parent[find(edges[i].second)] = find(edges[i - 1].second);
  std::vector<std::pair<size_t, size_t>> by_component;
  for (size_t f = 0; f < gap.size(); ++f) by_component.push_back({find(f), f});
  std::sort(by_component.begin(), by_component.end());
  std::vector<std::vector<Tri>> pending;
  for (size_t i = 0; i < by_component.size();) {
    size_t j = i;
    while (j < by_component.size() && by_component[j].first == by_component[i].first) ++j;
    std::vector<Tri> cavity;
    std::vector<std::int32_t> corners;
    for (size_t k = i; k < j; ++k) {
      cavity.push_back(gap[by_component[k].second]);
      for (std::int32_t v : cavity.back()) corners.push_back(v);
    }
    std::sort(corners.begin(), corners.end());
    corners.erase(std::unique(corners.begin(), corners.end()), corners.end());
    ++stats.cavities;
    bool done = false;
    for (std::int32_t v : corners) {
      std::vector<Tet> split;
      for (const Tri& f : cavity)
        if (f[0] != v && f[1] != v && f[2] != v) split.push_back({f[0], f[1], f[2], v});
      if (out.add_if_positive(split)) {
        done = true;
        break;
      }
    }
    if (!done) pending.push_back(std::move(cavity));
    i = j;
  }
  refill_around_cavities(out, pending, first_interior, stats);
}

// An interior vertex (a grid / octree vertex, a cell centre or an added point: its position is
// free) whose tets are not all positive is moved towards the centroid of its neighbours, to the
// first of a few positions where all its tets are positive. Surface vertices never move.
void relocate_interior_vertices(TetBuilder& out, std::int32_t first_interior, TetStats& stats) {
  std::vector<Tet>& tets = out.tets();
  for (int round = 0; round < kRelocationRounds; ++round) {
    std::vector<char> bad(tets.size(), 0);
    tbb::parallel_for(size_t{0}, tets.size(), [&](size_t t) { bad[t] = !out.positive(tets[t]); });
    std::vector<char> moving(out.points().size(), 0);
    bool any = false;
    for (size_t t = 0; t < tets.size(); ++t)
      if (bad[t])
        for (std::int32_t v : tets[t])
          if (v >= first_interior) moving[static_cast<size_t>(v)] = any = true;
    if (!any) return;
    std::vector<std::pair<std::int32_t, std::int32_t>> incident;
    for (size_t t = 0; t < tets.size(); ++t)
      for (std::int32_t v : tets[t])
        if (moving[static_cast<size_t>(v)]) incident.push_back({v, static_cast<std::int32_t>(t)});
    std::sort(incident.begin(), incident.end());
    std::int64_t moved = 0;
    for (size_t i = 0; i < incident.size();) {
      size_t j = i;
      while (j < incident.size() && incident[j].first == incident[i].first) ++j;
      const std::int32_t v = incident[i].first;
      // Targets: the centroid of all neighbours, and of the interior ones only (away from the
      // surface).
      Vec3 c = Vec3::Zero(), ci = Vec3::Zero();
      int n = 0, ni = 0;
      for (size_t k = i; k < j; ++k)
        for (std::int32_t w : tets[static_cast<size_t>(incident[k].second)])
          if (w != v) {
            c += out.point(w);
            ++n;
            if (w >= first_interior) {
              ci += out.point(w);
              ++ni;
            }
          }
      c /= n;
      if (ni > 0) ci /= ni;
      const Vec3 old = out.point(v);
      // Then steps along the axes, of a fraction of the distance to the centroid.
      std::vector<Vec3> targets{c};
      if (ni > 0) targets.push_back(ci);
      const double reach = std::max((c - old).norm(), 1e-12);
      for (double f : {0.25, 0.5})
        for (int a = 0; a < 3; ++a)
          for (double sign : {1.0, -1.0}) {
            Vec3 d = Vec3::Zero();
            d[a] = sign * f * reach;
            targets.push_back(old + d);
          }
      // Then the 26 lattice directions, at a few lengths (a vertex next to the surface may have
      // to move away from it, which no centroid points to).
      for (double f : {0.15, 0.3, 0.5, 0.75})
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              if (dx == 0 && dy == 0 && dz == 0) continue;
              const Vec3 d(dx, dy, dz);
              targets.push_back(old + (f * reach / d.norm()) * d);
            }
      // Then a 7^3 lattice of the box of half-width 0.6 x the nearest neighbour's distance.
      {
        double nearest = std::numeric_limits<double>::infinity();
        for (size_t k = i; k < j; ++k)
          for (std::int32_t w : tets[static_cast<size_t>(incident[k].second)])
            if (w != v) nearest = std::min(nearest, (out.point(w) - old).norm());
        const double r = 0.6 * nearest;
        for (int dz = -3; dz <= 3; ++dz)
          for (int dy = -3; dy <= 3; ++dy)
            for (int dx = -3; dx <= 3; ++dx)
              if (dx != 0 || dy != 0 || dz != 0) targets.push_back(old + (r / 3.0) * Vec3(dx, dy, dz));
      }
      // The first position where every tet of the vertex is positive; failing that, the one
      // with the most positive tets when that beats where it stands (neighbouring vertices that
      // each wait for the other to move get unstuck; no tet elsewhere changes).
      auto positives = [&] {
        size_t count = 0;
        for (size_t k = i; k < j; ++k)
          count += out.positive(tets[static_cast<size_t>(incident[k].second)]) ? 1 : 0;
        return count;
      };
      size_t best = positives();
      Vec3 best_at = old;
      bool ok = false;
      for (size_t ti = 0; ti < targets.size() && !ok; ++ti) {
        const Vec3& target = targets[ti];
        const bool towards_centroid = ti < (ni > 0 ? 2u : 1u);
        for (double f : kRelocationFractions) {
          if (!towards_centroid && f != 1.0) continue;
          out.points()[static_cast<size_t>(v)] = old + f * (target - old);
          const size_t count = positives();
          ok = count == j - i;
          if (ok) break;
          if (count > best) {
            best = count;
            best_at = out.point(v);
          }
        }
      }
      if (ok) {
        ++moved;
      } else {
        out.points()[static_cast<size_t>(v)] = best_at;
        if (best_at != old) ++moved;
      }
      i = j;
    }
    stats.relocated_vertices += moved;
    if (moved == 0) break;
  }
  std::int64_t left = 0;
  for (const Tet& t : tets) left += out.positive(t) ? 0 : 1;
  stats.non_positive_tets = left;
}


// options.max_size as the octree's min_level (adaptive) or a check of the voxel size.
TetOptions with_max_size(const TetOptions& options, const GridGeometry& grid) {
  TetOptions out = options;
  if (options.max_size == 0.0) return out;
  auto number = [](double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  };
  if (!std::isfinite(options.max_size) || options.max_size < 0.0) {
    throw InputError("--max-size: need a positive size in mm, got " + number(options.max_size));
  }
  const double voxel = grid.spacing.maxCoeff();
  if (options.max_size < voxel) {
    throw InputError("--max-size: " + number(options.max_size) +
                     " mm is smaller than a voxel (" + number(voxel) + " mm)");
  }
  if (!options.adaptive) return out;
  const int depth = octree_voxel_level(grid);
  int level = depth;
  while (level > 0 && static_cast<double>(std::int64_t{1} << (depth - level + 1)) * voxel <=
                          options.max_size)
    --level;
  const int max_level = options.octree.max_level < 0 ? depth : options.octree.max_level;
  if (level > max_level) {
    throw InputError("--max-size: " + number(options.max_size) + " mm needs level " +
                     std::to_string(level) + ", beyond --max-level " + std::to_string(max_level));
  }
  out.octree.min_level = std::max(out.octree.min_level, level);
  return out;
}

Mesh tetrahedralize_inside(const GridField& field, const TetOptions& options_in, TetStats* stats,
                          const std::string& region_name) {
  const TetOptions options = with_max_size(options_in, field.geometry());
  if (!std::isfinite(options.iso)) {
    std::ostringstream msg;
    msg << "--iso: " << options.iso << " is not a finite number";
    throw InputError(msg.str());
  }
  const auto start = std::chrono::steady_clock::now();
  TetStats local;
  Mesh surface;
  AdaptiveSurfaceMap map;
  try {
    if (options.adaptive) {
      AdaptiveStats adaptive;
      surface = adaptive_dual_contour(field, tet_surface_options(options), &adaptive, &map);
      local.surface_match_rounds = adaptive.repair_rounds;
    } else {
      surface = extract_surface(field, tet_surface_options(options));
    }
  } catch (const MeshingError&) {
    if (!any_sample_inside(field, options.iso)) throw EmptyRegionError(region_name + " is empty");
    throw;
  }
  local.seconds_surface = seconds_since(start);
  const auto tets_start = std::chrono::steady_clock::now();
  if (surface.tris.empty()) throw EmptyRegionError(region_name + " is empty");
  local.boundary_points = static_cast<std::int64_t>(surface.points.size());
  local.boundary_triangles = static_cast<std::int64_t>(surface.tris.size());
  TetBuilder builder(surface.points, grid_flips_orientation(field.geometry()), &local);
  std::vector<std::int32_t> marked;
  if (options.adaptive) {
    tetrahedralize_adaptive(field, map, surface, builder, local, marked);
  } else {
    tetrahedralize_uniform(field, options, surface, builder, local, marked);
    local.largest_inside_leaf = field.geometry().spacing.maxCoeff();
  }
  const auto first_interior = static_cast<std::int32_t>(surface.points.size());
  relocate_interior_vertices(builder, first_interior, local);
  close_cavities(builder, surface, marked, first_interior, local);
  relocate_interior_vertices(builder, first_interior, local);
  if (local.non_positive_tets > 0) {
    const KernelRepairStats k = repair_by_kernels(builder.points(), builder.tets(), first_interior);
    local.kernel_moves = k.moved;
    local.kernel_fans = k.refanned;
    local.non_positive_tets = k.left;
  }
  Mesh mesh;
  mesh.points = std::move(builder.points());
  mesh.tets.cells = std::move(builder.tets());
  mesh.point_tags.assign(mesh.points.size(), 0);
  for (size_t v = 0; v < surface.points.size(); ++v) mesh.point_tags[v] = kTagBoundary;
  local.points = static_cast<std::int64_t>(mesh.points.size());
  local.tets = static_cast<std::int64_t>(mesh.tets.size());
  local.seconds_tets = seconds_since(tets_start);
  if (stats != nullptr) *stats = local;
  return mesh;
}

// ---- the region: the inside of the field or of a derived field ---------------------------------

// value -> sign * value + offset, or min(value - lo, hi - value).
struct Derivation {
  bool interval = false;
  double sign = 1.0, offset = 0.0;  // !interval
  double lo = 0.0, hi = 0.0;        // interval
  double operator()(double v) const { return interval ? std::min(v - lo, hi - v) : sign * v + offset; }
  double slope(double v) const { return interval ? (v - lo <= hi - v ? 1.0 : -1.0) : sign; }
};

// A computed field seen through a Derivation: exact values, and the gradient of the active branch.
class DerivedField final : public GridField {
 public:
  DerivedField(const GridField& base, const Derivation& d) : base_(base), d_(d) {}
  const GridGeometry& geometry() const override { return base_.geometry(); }
  float sample(std::int64_t i, std::int64_t j, std::int64_t k) const override {
    return static_cast<float>(d_(static_cast<double>(base_.sample(i, j, k))));
  }
  void sample_block(const Index3& lo, const Index3& n, float* out) const override {
    base_.sample_block(lo, n, out);
    const std::int64_t count = n[0] * n[1] * n[2];
    for (std::int64_t t = 0; t < count; ++t)
      out[t] = static_cast<float>(d_(static_cast<double>(out[t])));
  }
  double value(const Vec3& p) const override { return d_(base_.value(p)); }
  Vec3 gradient(const Vec3& p) const override {
    return d_.slope(base_.value(p)) * base_.gradient(p);
  }

 private:
  const GridField& base_;
  Derivation d_;
};

}  // namespace

bool any_sample_inside(const GridField& field, double iso) {
  const Index3 n = field.geometry().dims;
  std::vector<float> slice(static_cast<size_t>(n[0] * n[1]));
  for (std::int64_t k = 0; k < n[2]; ++k) {
    field.sample_block({0, 0, k}, {n[0], n[1], 1}, slice.data());
    for (float v : slice)
      if (v >= iso) return true;
  }
  return false;
}

Mesh tetrahedralize(const GridField& field, const TetOptions& options, TetStats* stats) {
  auto number = [](double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  };
  if (options.region == TetRegion::kInside) {
    return tetrahedralize_inside(field, options, stats,
                                 "the region value >= " + number(options.iso));
  }
  Derivation d;
  TetOptions derived = options;
  derived.region = TetRegion::kInside;
  std::string name;
  if (options.region == TetRegion::kExterior) {
    if (!std::isfinite(options.iso)) {
      throw InputError("--iso: " + number(options.iso) + " is not a finite number");
    }
    d.sign = -1.0;
    derived.iso = -options.iso;
    name = "the region value <= " + number(options.iso);
  } else {
    if (!std::isfinite(options.interval_lo) || !std::isfinite(options.interval_hi) ||
        !(options.interval_lo < options.interval_hi)) {
      throw InputError("--interval: need finite LO < HI, got " + number(options.interval_lo) +
                       " " + number(options.interval_hi));
    }
    d.interval = true;
    d.lo = options.interval_lo;
    d.hi = options.interval_hi;
    derived.iso = 0.0;
    name = "the interval " + number(d.lo) + " <= value <= " + number(d.hi);
  }
  if (const float* dense = field.dense()) {
    // An image: a derived image, so that dual contouring treats it as one (mass points).
    Volume image;
    image.geometry = field.geometry();
    const size_t count = static_cast<size_t>(image.geometry.sample_count());
    image.values.resize(count);
    tbb::parallel_for(size_t{0}, count, [&](size_t t) {
      image.values[t] = static_cast<float>(d(static_cast<double>(dense[t])));
    });
    const VolumeField derived_field(image);
    return tetrahedralize_inside(derived_field, derived, stats, name);
  }
  const DerivedField derived_field(field, d);
  return tetrahedralize_inside(derived_field, derived, stats, name);
}

}  // namespace octomesh
