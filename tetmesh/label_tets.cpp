#include "tetmesh/label_tets.h"

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include "common/errors.h"
#include "contour/labels_dc.h"
#include "quality/predicates.h"
#include "quality/tet_improve.h"

namespace octomesh {

namespace {

using Tet = std::array<std::int32_t, 4>;

// Every point this file looks up (voxel centres, edge and diagonal midpoints, junctions at
// triangle centroids, a tet cell's centre, its tetrahedra's centroids, their edge midpoints and
// junctions) has padded index coordinates that are multiples of 1/24: times 24 they are exact
// integer keys (labels_dc computes them from integers, far within 1/48 of the lattice).
constexpr double kLattice = 24.0;
constexpr int kLatticeBits = 21;

struct L3 {
  std::int64_t x = 0, y = 0, z = 0;
  std::int64_t operator[](int a) const { return a == 0 ? x : (a == 1 ? y : z); }
};

[[noreturn]] void mismatch(const std::string& what) {
  throw MeshingError("tetrahedralize_labels: the label surface does not match the cells (" + what +
                     ")");
}

L3 lattice_of(const Vec3& p) {
  std::int64_t r[3];
  for (int a = 0; a < 3; ++a) {
    const double s = p[a] * kLattice;
    r[a] = std::llround(s);
    if (std::fabs(s - static_cast<double>(r[a])) > 1e-6) mismatch("a point off the 1/24 lattice");
  }
  return {r[0], r[1], r[2]};
}

std::uint64_t key_of(const L3& l) {
  return static_cast<std::uint64_t>(l.x) << (2 * kLatticeBits) |
         static_cast<std::uint64_t>(l.y) << kLatticeBits | static_cast<std::uint64_t>(l.z);
}

// A polygon vertex: ref >= 0 a label-surface point, kCentreRef the current tet cell's centre,
// otherwise -(flat padded sample + 1) a voxel centre. `at`: lattice coordinates.
constexpr std::int64_t kCentreRef = std::numeric_limits<std::int64_t>::min();
constexpr std::int64_t kSplicedRef = std::numeric_limits<std::int64_t>::min() + 1;
struct PV {
  std::int64_t ref = 0;
  L3 at;
};

struct Poly {
  std::vector<PV> v;  // counter-clockwise in the view of its face
  int slot = 0;       // a corner of the polygon (the caller's corner ids)
  int tri = 0;        // which triangle of a cube face (-1: both, glued across the diagonal)
};
struct FaceTri {
  PV v[3];
  int slot = 0;
  int tri = 0;
};
struct FaceSeg {
  std::int64_t u = 0, w = 0;  // label-surface point ids
  int left = 0, right = 0;    // corners on its left / right in the face's view
  int tri = 0;
};

// Integer orientation of (a, b, c) about the face normal n (> 0: counter-clockwise).
std::int64_t orient(const L3& a, const L3& b, const L3& c, const std::int64_t n[3]) {
  const std::int64_t u[3] = {b.x - a.x, b.y - a.y, b.z - a.z};
  const std::int64_t w[3] = {c.x - a.x, c.y - a.y, c.z - a.z};
  const std::int64_t x[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                             u[0] * w[1] - u[1] * w[0]};
  return x[0] * n[0] + x[1] * n[1] + x[2] * n[2];
}

// Ear clipping, trying the ear at vertex 1 first: a convex polygon becomes the fan from its first
// vertex. Deterministic, so both cells of a face get the same triangles.
void triangulate(const Poly& p, const std::int64_t n[3], std::vector<FaceTri>& out) {
  std::vector<PV> v = p.v;
  while (v.size() > 3) {
    const size_t m = v.size();
    bool clipped = false;
    for (size_t s = 1; s <= m && !clipped; ++s) {
      const size_t i = s % m, a = (i + m - 1) % m, b = (i + 1) % m;
      if (orient(v[a].at, v[i].at, v[b].at, n) <= 0) continue;
      bool empty = true;
      for (size_t k = 0; k < m && empty; ++k) {
        if (k == a || k == i || k == b) continue;
        const L3& q = v[k].at;
        if (orient(v[a].at, v[i].at, q, n) >= 0 && orient(v[i].at, v[b].at, q, n) >= 0 &&
            orient(v[b].at, v[a].at, q, n) >= 0)
          empty = false;
      }
      if (!empty) continue;
      out.push_back({{v[a], v[i], v[b]}, p.slot, p.tri});
      v.erase(v.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
    }
    if (!clipped) mismatch("a face polygon with no ear");
  }
  if (orient(v[0].at, v[1].at, v[2].at, n) <= 0) mismatch("a degenerate face triangle");
  out.push_back({{v[0], v[1], v[2]}, p.slot, p.tri});
}

// The pieces of triangle c[0..2] (counter-clockwise) cut by its marching-triangles graph, as
// labels_dc cuts it: e[k] is the crossing of edge (k, k + 1) (used where its labels differ), J the
// junction (three labels). Segments are directed with corner `left` on their left.
void triangle_pieces(const PV c[3], const std::int32_t lab[3], const int slot[3], const PV e[3],
                     const PV& junction, int tri, std::vector<Poly>& polys,
                     std::vector<FaceSeg>& segs) {
  const bool change[3] = {lab[0] != lab[1], lab[1] != lab[2], lab[2] != lab[0]};
  const int changes = change[0] + change[1] + change[2];
  if (changes == 0) {
    polys.push_back({{c[0], c[1], c[2]}, slot[0], tri});
    return;
  }
  if (changes == 2) {
    const int j = !change[0] ? 2 : (!change[1] ? 0 : 1);  // the odd corner
    const int i = (j + 2) % 3, k = (j + 1) % 3;
    polys.push_back({{c[j], e[j], e[i]}, slot[j], tri});
    polys.push_back({{c[i], e[i], e[j], c[k]}, slot[i], tri});
    segs.push_back({e[i].ref, e[j].ref, slot[i], slot[j], tri});
    return;
  }
  for (int v = 0; v < 3; ++v) {
    polys.push_back({{c[v], e[v], junction, e[(v + 2) % 3]}, slot[v], tri});
    segs.push_back({e[v].ref, junction.ref, slot[v], slot[(v + 1) % 3], tri});
  }
}

constexpr int kFaceTriangles[2][2][3] = {{{0, 1, 2}, {0, 2, 3}}, {{0, 1, 3}, {1, 2, 3}}};
constexpr int kSlotUV[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};

inline int corner_bit(int corner, int axis) { return (corner >> axis) & 1; }


bool has_ref(const Poly& p, std::int64_t ref) {
  for (const PV& v : p.v)
    if (v.ref == ref) return true;
  return false;
}

// Glues two counter-clockwise polygons along their common edge {x, y} and drops the vertex
// `drop` (the spliced diagonal midpoint).
Poly glue(const Poly& a, const Poly& b, std::int64_t x, std::int64_t y, std::int64_t drop) {
  auto rotate_to = [](std::vector<PV> v, std::int64_t first_ref, std::int64_t last_ref) {
    // rotate so that v starts at first_ref and ends at last_ref (the edge last -> first is the
    // shared one)
    const size_t m = v.size();
    for (size_t s = 0; s < m; ++s) {
      if (v[s].ref == first_ref && v[(s + m - 1) % m].ref == last_ref) {
        std::rotate(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(s), v.end());
        return v;
      }
    }
    mismatch("glued polygons without a common edge");
  };
  // In a the edge runs p -> q, in b q -> p, for {p, q} = {x, y}.
  std::int64_t p = x, q = y;
  {
    const size_t m = a.v.size();
    bool found = false;
    for (size_t s = 0; s < m && !found; ++s)
      if (a.v[s].ref == y && a.v[(s + 1) % m].ref == x) found = true;
    if (found) std::swap(p, q);
  }
  const std::vector<PV> ra = rotate_to(a.v, q, p);  // q ... p
  const std::vector<PV> rb = rotate_to(b.v, p, q);  // p ... q
  Poly out;
  out.slot = a.slot;
  out.tri = -1;
  for (const PV& v : ra)
    if (v.ref != drop) out.v.push_back(v);
  for (size_t s = 1; s + 1 < rb.size(); ++s)
    if (rb[s].ref != drop) out.v.push_back(rb[s]);
  return out;
}

// What every slab of cells reads: the lattice keys of the label-surface points on edges and
// faces, the entry of every crossed cell and the range of its triangles.
struct LabelTetShared {
  LabelTetShared(const Volume& volume, const LabelContour& contour)
      : geo(volume.geometry), lc(contour) {
    for (int a = 0; a < 3; ++a) {
      n[a] = lc.padded_dims[static_cast<size_t>(a)];
      c[a] = n[a] - 1;
      if (n[a] * kLattice >= static_cast<double>(1 << kLatticeBits))
        throw InputError("tetrahedralize_labels: the image is too large for the label tets (" +
                         std::to_string(n[a] - 2) + " samples along an axis)");
    }
    const Mat3 frame = geo.direction * geo.spacing.asDiagonal();
    flip = frame.determinant() < 0;
    surface_points = static_cast<std::int32_t>(lc.mesh.points.size());
    // Label-surface points on edges and faces, by lattice key.
    for (size_t v = 0; v < lc.vertex_kind.size(); ++v) {
      const auto kind = lc.vertex_kind[v];
      if (kind == LabelContour::kEdgeVertex || kind == LabelContour::kFaceVertex)
        global.emplace(key_of(lattice_of(lc.padded_index[v])), static_cast<std::int32_t>(v));
    }
    // The cell entry of every crossed cell, and the triangles of each entry (contiguous: labels_dc
    // emits a cell's points, then its triangles, cell after cell; the cone vertex comes first).
    entry_of.assign(static_cast<size_t>(c[0] * c[1] * c[2]), -1);
    for (size_t e = 0; e < lc.cells.size(); ++e)
      entry_of[static_cast<size_t>(lc.cells[e].cell)] = static_cast<std::int32_t>(e);
    tri_begin.assign(lc.cells.size() + 1, 0);
    std::vector<std::int32_t> first(lc.cells.size());
    for (size_t e = 0; e < lc.cells.size(); ++e) first[e] = lc.cells[e].first_vertex;
    std::ptrdiff_t previous = 0;
    for (size_t t = 0; t < lc.mesh.tris.size(); ++t) {
      const std::int32_t apex = lc.mesh.tris.cells[t][0];
      const std::ptrdiff_t e = std::upper_bound(first.begin(), first.end(), apex) - first.begin() - 1;
      if (e < previous) mismatch("triangles out of cell order");
      const auto& cell = lc.cells[static_cast<size_t>(e)];
      if (apex >= cell.first_vertex + cell.vertex_count)
        mismatch("a triangle whose first vertex is not in its cell");
      previous = e;
      ++tri_begin[static_cast<size_t>(e) + 1];
    }
    for (size_t e = 1; e <= lc.cells.size(); ++e) tri_begin[e] += tri_begin[e - 1];
  }

  const GridGeometry& geo;
  const LabelContour& lc;
  std::int64_t n[3] = {0, 0, 0}, c[3] = {0, 0, 0};
  bool flip = false;
  std::int32_t surface_points = 0;
  std::unordered_map<std::uint64_t, std::int32_t> global;
  std::vector<std::int32_t> entry_of;
  std::vector<std::int64_t> tri_begin;
};

// The tets of one layer of cells (k fixed). Points it adds (voxel centres, cell centres, added
// fan points) get ids surface_points + their index in new_points, in the order the serial scan
// of all cells would create them; merge_slab() renumbers them.
class LabelTetBuilder {
 public:
  LabelTetBuilder(const LabelTetShared& shared, std::int64_t k)
      : geo_(shared.geo), lc_(shared.lc), global_(shared.global), entry_of_(shared.entry_of),
        tri_begin_(shared.tri_begin), flip_(shared.flip), surface_points_(shared.surface_points),
        k_(k) {
    for (int a = 0; a < 3; ++a) {
      n_[a] = shared.n[a];
      c_[a] = shared.c[a];
    }
    // The voxel centres of layers k and k + 1.
    grid_offset_ = n_[0] * n_[1] * k;
    grid_id_.assign(static_cast<size_t>(2 * n_[0] * n_[1]), -1);
  }

  void run() {
    const std::int64_t k = k_;
    for (std::int64_t j = 0; j < c_[1]; ++j)
      for (std::int64_t i = 0; i < c_[0]; ++i) {
        bool any = false;
        for (int b = 0; b < 8 && !any; ++b)
          any = lab(i + corner_bit(b, 0), j + corner_bit(b, 1), k + corner_bit(b, 2)) != 0;
        if (!any) continue;
        const std::int32_t e = entry_of_[static_cast<size_t>(cell_flat(i, j, k))];
        base_[0] = i;
        base_[1] = j;
        base_[2] = k;
        if (e >= 0 && lc_.cells[static_cast<size_t>(e)].tets) {
          tet_cell(e);
          ++stats_.tet_cells;
        } else {
          cone_cell(e);
          ++(e >= 0 ? stats_.cone_cells : stats_.plain_cells);
        }
      }
  }

  /// The points this layer added, and for each the padded sample it is the centre of (-1: not a
  /// voxel centre).
  std::vector<Vec3> new_points;
  std::vector<std::int64_t> new_sample;
  std::vector<Tet> tets;
  std::vector<std::int32_t> material;
  LabelTetStats stats;

 private:
  std::int64_t flat(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i + n_[0] * (j + n_[1] * k);
  }
  std::int64_t cell_flat(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i + c_[0] * (j + c_[1] * k);
  }
  std::int32_t lab(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return lc_.padded_labels[static_cast<size_t>(flat(i, j, k))];
  }
  bool is_tet_cell(std::int64_t i, std::int64_t j, std::int64_t k) const {
    if (i < 0 || j < 0 || k < 0 || i >= c_[0] || j >= c_[1] || k >= c_[2]) return false;
    const std::int32_t e = entry_of_[static_cast<size_t>(cell_flat(i, j, k))];
    return e >= 0 && lc_.cells[static_cast<size_t>(e)].tets;
  }

  PV grid_pv(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return {-(flat(i, j, k) + 1), {i * 24, j * 24, k * 24}};
  }
  PV surface_pv(const L3& at) const {
    const auto it = global_.find(key_of(at));
    if (it == global_.end()) mismatch("no label-surface point on an edge or face that needs one");
    return {it->second, at};
  }
  PV inner_pv(const L3& at) const {
    const std::uint64_t key = key_of(at);
    for (const auto& e : inner_)
      if (e.first == key) return {e.second, at};
    mismatch("no inner point of a tet cell where one is needed");
  }
  static L3 mid(const L3& a, const L3& b) {
    return {(a.x + b.x) / 2, (a.y + b.y) / 2, (a.z + b.z) / 2};
  }
  static L3 centroid3(const L3& a, const L3& b, const L3& c) {
    return {(a.x + b.x + c.x) / 3, (a.y + b.y + c.y) / 3, (a.z + b.z + c.z) / 3};
  }

  // Face of axis a whose lowest corner is padded sample (b0, b1, b2), seen from +a: its pieces
  // triangulated, and its segments (slots 0-3).
  void face_pieces(int a, const std::int64_t b[3], bool triangle_mode, std::vector<FaceTri>& tris,
                   std::vector<FaceSeg>& segs) {
    const int p = (a + 1) % 3, q = (a + 2) % 3;
    PV corner[4];
    std::int32_t labs[4];
    for (int x = 0; x < 4; ++x) {
      std::int64_t s[3] = {b[0], b[1], b[2]};
      s[p] += kSlotUV[x][0];
      s[q] += kSlotUV[x][1];
      corner[x] = grid_pv(s[0], s[1], s[2]);
      labs[x] = lab(s[0], s[1], s[2]);
    }
    PV edge[4];
    for (int x = 0; x < 4; ++x)
      if (labs[x] != labs[(x + 1) % 4]) edge[x] = surface_pv(mid(corner[x].at, corner[(x + 1) % 4].at));
    const int d = label_face_diagonal(labs);
    const bool diagonal_crossed = labs[d] != labs[d + 2];
    PV diag;
    if (diagonal_crossed) {
      // Spliced out of the surface unless the face is in triangle mode: then only a placeholder.
      const L3 at = mid(corner[d].at, corner[d + 2].at);
      diag = triangle_mode ? surface_pv(at) : PV{kSplicedRef, at};
    }
    polys_.clear();
    segs.clear();
    for (int t = 0; t < 2; ++t) {
      const int* c = kFaceTriangles[d][t];
      PV tc[3], te[3], junction;
      std::int32_t tl[3];
      int slot[3];
      for (int v = 0; v < 3; ++v) {
        tc[v] = corner[c[v]];
        tl[v] = labs[c[v]];
        slot[v] = c[v];
      }
      for (int v = 0; v < 3; ++v) {
        const int x = c[v], y = c[(v + 1) % 3];
        if (tl[v] == tl[(v + 1) % 3]) continue;
        if ((x + 1) % 4 == y) {
          te[v] = edge[x];
        } else if ((y + 1) % 4 == x) {
          te[v] = edge[y];
        } else {
          te[v] = diag;
        }
      }
      if (tl[0] != tl[1] && tl[1] != tl[2] && tl[2] != tl[0])
        junction = surface_pv(centroid3(tc[0].at, tc[1].at, tc[2].at));
      triangle_pieces(tc, tl, slot, te, junction, t, polys_, segs);
    }
    if (!triangle_mode && diagonal_crossed) {
      // The diagonal's midpoint is spliced out: the pieces at its two ends are glued across it,
      // and its two segments become one.
      for (int end : {d, d + 2}) {
        int pa = -1, pb = -1;
        for (size_t s = 0; s < polys_.size(); ++s) {
          if (!has_ref(polys_[s], corner[end].ref)) continue;
          (polys_[s].tri == 0 ? pa : pb) = static_cast<int>(s);
        }
        if (pa < 0 || pb < 0) mismatch("a crossed diagonal without pieces on both sides");
        Poly g = glue(polys_[static_cast<size_t>(pa)], polys_[static_cast<size_t>(pb)],
                      corner[end].ref, diag.ref, diag.ref);
        g.slot = end;
        polys_[static_cast<size_t>(pa)] = std::move(g);
        polys_.erase(polys_.begin() + pb);
      }
      int sa = -1, sb = -1;
      for (size_t s = 0; s < segs.size(); ++s)
        if (segs[s].u == diag.ref || segs[s].w == diag.ref) (sa < 0 ? sa : sb) = static_cast<int>(s);
      if (sb < 0) mismatch("a crossed diagonal without two segments");
      auto reverse = [](FaceSeg& s) {
        std::swap(s.u, s.w);
        std::swap(s.left, s.right);
      };
      FaceSeg& x = segs[static_cast<size_t>(sa)];
      FaceSeg y = segs[static_cast<size_t>(sb)];
      if (x.u == diag.ref) reverse(x);
      if (y.w == diag.ref) reverse(y);
      x.w = y.w;
      x.tri = -1;
      segs.erase(segs.begin() + sb);
    }
    std::int64_t normal[3] = {0, 0, 0};
    normal[a] = 1;
    tris.clear();
    for (const Poly& poly : polys_) triangulate(poly, normal, tris);
  }

  // The cell's triangles (lo, hi, apex) sorted, for matching segments.
  void load_cell_triangles(std::int32_t e) {
    cell_tris_.clear();
    if (e < 0) return;
    for (std::int64_t t = tri_begin_[static_cast<size_t>(e)]; t < tri_begin_[static_cast<size_t>(e) + 1];
         ++t) {
      const auto& c = lc_.mesh.tris.cells[static_cast<size_t>(t)];
      cell_tris_.push_back({std::min(c[1], c[2]), std::max(c[1], c[2]), c[0]});
    }
    std::sort(cell_tris_.begin(), cell_tris_.end());
  }
  // The apex of the cell's triangle over segment (u, w) (apex < 0: the only one).
  std::int32_t find_apex(std::int64_t u, std::int64_t w, std::int32_t apex) const {
    const std::int32_t lo = static_cast<std::int32_t>(std::min(u, w)),
                       hi = static_cast<std::int32_t>(std::max(u, w));
    auto it = std::lower_bound(cell_tris_.begin(), cell_tris_.end(),
                               std::array<std::int32_t, 3>{lo, hi, std::numeric_limits<std::int32_t>::min()});
    std::int32_t found = -1;
    int count = 0;
    for (; it != cell_tris_.end() && (*it)[0] == lo && (*it)[1] == hi; ++it) {
      if (apex >= 0 && (*it)[2] != apex) continue;
      found = (*it)[2];
      ++count;
    }
    if (count != 1) mismatch("a segment without exactly one surface triangle in its cell");
    return found;
  }

  std::int32_t resolve(const PV& v) {
    if (v.ref >= 0) return static_cast<std::int32_t>(v.ref);
    if (v.ref == kCentreRef) {
      if (centre_id_ < 0) {
        centre_id_ = add_index_point(Vec3(base_[0] + 0.5, base_[1] + 0.5, base_[2] + 0.5));
      }
      return centre_id_;
    }
    const std::int64_t s = -(v.ref + 1);
    const std::int64_t local = s - grid_offset_;
    if (local < 0 || local >= static_cast<std::int64_t>(grid_id_.size()))
      mismatch("a voxel centre outside the layer of its cell");
    std::int32_t& id = grid_id_[static_cast<size_t>(local)];
    if (id < 0) {
      id = add_index_point(Vec3(static_cast<double>(v.at.x) / kLattice,
                                static_cast<double>(v.at.y) / kLattice,
                                static_cast<double>(v.at.z) / kLattice));
      new_sample.back() = s;
    }
    return id;
  }
  std::int32_t add_index_point(const Vec3& padded) {
    new_points.push_back(geo_.to_physical(padded - Vec3::Ones()));
    new_sample.push_back(-1);
    return surface_points_ + static_cast<std::int32_t>(new_points.size() - 1);
  }
  Vec3 index_point(std::int32_t id) const {
    if (id < surface_points_) return lc_.padded_index[static_cast<size_t>(id)];
    return geo_.to_index(point(id)) + Vec3::Ones();
  }

  // The tet over outward face (f0, f1, f2) from x, in physical orientation.
  Tet make_tet(std::int32_t f0, std::int32_t f1, std::int32_t f2, std::int32_t x) const {
    return flip_ ? Tet{f2, f0, f1, x} : Tet{f0, f2, f1, x};
  }
  const Vec3& point(std::int32_t id) const {
    return id < surface_points_ ? lc_.mesh.points[static_cast<size_t>(id)]
                                : new_points[static_cast<size_t>(id - surface_points_)];
  }
  bool positive(const Tet& t) const {
    return orient3d(point(t[0]), point(t[1]), point(t[2]), point(t[3])) > 0;
  }
  void emit(const Tet& t, std::int32_t label) {
    if (!positive(t)) ++stats_.non_positive_tets;
    tets.push_back(t);
    material.push_back(label);
  }

  struct Region {
    std::int32_t label = 0;
    std::vector<std::array<PV, 3>> faces;                // outward
    std::vector<std::int32_t> apexes;                    // distinct
    std::vector<std::array<std::int32_t, 3>> sheets;     // outward surface triangles
  };

  void cell_labels(std::int32_t lab8[8]) const {
    for (int b = 0; b < 8; ++b)
      lab8[b] = lab(base_[0] + corner_bit(b, 0), base_[1] + corner_bit(b, 1), base_[2] + corner_bit(b, 2));
  }

  // A cone cell (entry e) or a cell no interface crosses (e < 0).
  void cone_cell(std::int32_t e) {
    centre_id_ = -1;
    std::int32_t lab8[8];
    cell_labels(lab8);
    int region[8];
    label_corner_regions(lab8, region);
    Region regions[8];
    for (int b = 0; b < 8; ++b) regions[b].label = lab8[b];
    load_cell_triangles(e);
    size_t matched = 0;
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        std::int64_t fb[3] = {base_[0], base_[1], base_[2]};
        fb[a] += s;
        std::int64_t nb[3] = {base_[0], base_[1], base_[2]};
        nb[a] += s ? 1 : -1;
        face_pieces(a, fb, is_tet_cell(nb[0], nb[1], nb[2]), face_tris_, face_segs_);
        for (const FaceTri& f : face_tris_) {
          const int corner = label_face_slot_corner(a, s, f.slot);
          if (lab8[corner] == 0) continue;
          Region& r = regions[region[corner]];
          r.faces.push_back(s ? std::array<PV, 3>{f.v[0], f.v[1], f.v[2]}
                              : std::array<PV, 3>{f.v[0], f.v[2], f.v[1]});
        }
        for (const FaceSeg& sg : face_segs_) {
          int l = label_face_slot_corner(a, s, sg.left), r = label_face_slot_corner(a, s, sg.right);
          if (s == 0) std::swap(l, r);  // seen from outside the cell
          const std::int32_t apex = find_apex(sg.u, sg.w, -1);
          ++matched;
          const auto u = static_cast<std::int32_t>(sg.u), w = static_cast<std::int32_t>(sg.w);
          for (int side = 0; side < 2; ++side) {
            const int corner = side ? r : l;
            if (lab8[corner] == 0) continue;
            Region& rg = regions[region[corner]];
            if (std::find(rg.apexes.begin(), rg.apexes.end(), apex) == rg.apexes.end())
              rg.apexes.push_back(apex);
            // A segment with the region on its left is coned as (apex, w, u), facing out of it.
            rg.sheets.push_back(side ? std::array<std::int32_t, 3>{apex, u, w}
                                     : std::array<std::int32_t, 3>{apex, w, u});
          }
        }
      }
    if (matched != cell_tris_.size()) mismatch("surface triangles of a cell without a segment");
    for (int b = 0; b < 8; ++b) {
      if (region[b] != b || lab8[b] == 0) continue;
      Region& r = regions[b];
      if (r.apexes.size() <= 1) {
        std::int32_t apex = -1;
        if (r.apexes.empty()) {
          if (e >= 0) mismatch("a label region of a crossed cell touching no interface");
          apex = resolve({kCentreRef, {}});
        } else {
          apex = r.apexes[0];
        }
        for (const auto& f : r.faces) emit(make_tet(resolve(f[0]), resolve(f[1]), resolve(f[2]), apex), r.label);
      } else {
        fan_region(r);
      }
    }
  }

  // A region touching several components: one added point coned to all its faces.
  void fan_region(const Region& r) {
    std::vector<std::array<std::int32_t, 3>> faces;
    for (const auto& f : r.faces) faces.push_back({resolve(f[0]), resolve(f[1]), resolve(f[2])});
    faces.insert(faces.end(), r.sheets.begin(), r.sheets.end());
    Vec3 face_mean = Vec3::Zero(), apex_mean = Vec3::Zero();
    int count = 0;
    for (const auto& f : faces)
      for (std::int32_t v : f) {
        face_mean += index_point(v);
        ++count;
      }
    face_mean /= count;
    for (std::int32_t v : r.apexes) apex_mean += index_point(v);
    apex_mean /= static_cast<double>(r.apexes.size());
    const Vec3 centre(base_[0] + 0.5, base_[1] + 0.5, base_[2] + 0.5);
    std::vector<Vec3> candidates{face_mean, 0.5 * (face_mean + centre), centre,
                                 0.5 * (face_mean + apex_mean), apex_mean};
    for (double z : {0.5, 0.3, 0.7, 0.15, 0.85})
      for (double y : {0.5, 0.3, 0.7, 0.15, 0.85})
        for (double x : {0.5, 0.3, 0.7, 0.15, 0.85})
          candidates.push_back(Vec3(base_[0] + x, base_[1] + y, base_[2] + z));
    // Every fan that makes all tets positive: from one of the component vertices (its own
    // triangles drop out) or from an added point at one of the candidates; the one with the
    // largest minimum dihedral angle is kept.
    std::vector<Tet> split, best;
    double best_quality = -std::numeric_limits<double>::infinity();
    bool best_added = false;
    Vec3 best_at = Vec3::Zero();
    auto try_fan = [&](std::int32_t x) {
      split.clear();
      double worst = std::numeric_limits<double>::infinity();
      for (const auto& f : faces) {
        if (f[0] == x || f[1] == x || f[2] == x) continue;
        split.push_back(make_tet(f[0], f[1], f[2], x));
        const Tet& t = split.back();
        worst = std::min(worst, tet_min_dihedral_checked(point(t[0]), point(t[1]), point(t[2]),
                                                         point(t[3])));
        if (worst <= best_quality) return false;  // not positive, or no better
      }
      best_quality = worst;
      best.swap(split);
      return true;
    };
    for (std::int32_t v : r.apexes) try_fan(v);
    const std::int32_t id = add_index_point(candidates[0]);
    for (const Vec3& c : candidates) {
      new_points.back() = geo_.to_physical(c - Vec3::Ones());
      if (try_fan(id)) {
        best_added = true;
        best_at = new_points.back();
      }
    }
    if (best.empty()) {
      // None positive: the first candidate, counted as non-positive tets.
      new_points.back() = geo_.to_physical(candidates[0] - Vec3::Ones());
      for (const auto& f : faces) best.push_back(make_tet(f[0], f[1], f[2], id));
      best_added = true;
      best_at = new_points.back();
    }
    if (best_added) {
      new_points.back() = best_at;
      ++stats_.added_points;
    } else {
      new_points.pop_back();
      new_sample.pop_back();
      ++stats_.apex_fans;
    }
    for (const Tet& t : best) emit(t, r.label);
  }

  // The pieces of the triangle (x, y, centre) of a tet cell in its canonical view (x < y).
  void inner_face_pieces(const PV cpv[9], const std::int32_t lab9[9], int x, int y) {
    const PV c[3] = {cpv[x], cpv[y], cpv[8]};
    const std::int32_t l[3] = {lab9[x], lab9[y], lab9[8]};
    const int slot[3] = {x, y, 8};
    PV e[3], junction;
    if (l[0] != l[1]) e[0] = surface_pv(mid(c[0].at, c[1].at));  // a grid edge or a diagonal
    if (l[1] != l[2]) e[1] = inner_pv(mid(c[1].at, c[2].at));
    if (l[2] != l[0]) e[2] = inner_pv(mid(c[2].at, c[0].at));
    if (l[0] != l[1] && l[1] != l[2] && l[2] != l[0]) junction = inner_pv(centroid3(c[0].at, c[1].at, c[2].at));
    polys_.clear();
    inner_segs_.clear();
    triangle_pieces(c, l, slot, e, junction, 0, polys_, inner_segs_);
    // Normal of the canonical view: (y - x) x (centre - x).
    const L3 u{c[1].at.x - c[0].at.x, c[1].at.y - c[0].at.y, c[1].at.z - c[0].at.z};
    const L3 w{c[2].at.x - c[0].at.x, c[2].at.y - c[0].at.y, c[2].at.z - c[0].at.z};
    const std::int64_t normal[3] = {u.y * w.z - u.z * w.y, u.z * w.x - u.x * w.z, u.x * w.y - u.y * w.x};
    inner_tris_.clear();
    for (const Poly& poly : polys_) triangulate(poly, normal, inner_tris_);
  }

  void tet_cell(std::int32_t e) {
    centre_id_ = -1;
    const LabelContour::Cell& cell = lc_.cells[static_cast<size_t>(e)];
    std::int32_t lab9[9];
    cell_labels(lab9);
    lab9[8] = cell.centre_label;
    PV cpv[9];
    for (int b = 0; b < 8; ++b)
      cpv[b] = grid_pv(base_[0] + corner_bit(b, 0), base_[1] + corner_bit(b, 1), base_[2] + corner_bit(b, 2));
    cpv[8] = {kCentreRef, {base_[0] * 24 + 12, base_[1] * 24 + 12, base_[2] * 24 + 12}};
    inner_.clear();
    for (std::int32_t v = cell.first_vertex; v < cell.first_vertex + cell.vertex_count; ++v)
      inner_.emplace_back(key_of(lattice_of(lc_.padded_index[static_cast<size_t>(v)])), v);
    load_cell_triangles(e);
    size_t matched = 0;
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        std::int64_t fb[3] = {base_[0], base_[1], base_[2]};
        fb[a] += s;
        face_pieces(a, fb, true, face_tris_, face_segs_);
        int sc[4];
        std::int32_t fl[4];
        for (int x = 0; x < 4; ++x) {
          sc[x] = label_face_slot_corner(a, s, x);
          fl[x] = lab9[sc[x]];
        }
        const int d = label_face_diagonal(fl);
        for (int t = 0; t < 2; ++t) {
          const int* c = kFaceTriangles[d][t];
          const int oc[3] = {sc[c[0]], s ? sc[c[1]] : sc[c[2]], s ? sc[c[2]] : sc[c[1]]};
          // Outward faces of this tetrahedron with the corner that gives their label.
          std::vector<std::pair<std::array<PV, 3>, int>> faces;
          std::vector<std::pair<std::int64_t, std::int64_t>> segs;
          for (const FaceTri& f : face_tris_) {
            if (f.tri != t) continue;
            faces.push_back({s ? std::array<PV, 3>{f.v[0], f.v[1], f.v[2]}
                               : std::array<PV, 3>{f.v[0], f.v[2], f.v[1]},
                             sc[f.slot]});
          }
          for (const FaceSeg& sg : face_segs_)
            if (sg.tri == t) segs.push_back({sg.u, sg.w});
          for (int k = 0; k < 3; ++k) {
            const int x = oc[k], y = oc[(k + 1) % 3];  // outward inner face (y, x, centre)
            const int lo = std::min(x, y), hi = std::max(x, y);
            inner_face_pieces(cpv, lab9, lo, hi);
            const bool same = (y == lo);  // canonical (lo, hi, centre) is the outward order
            for (const FaceTri& f : inner_tris_)
              faces.push_back({same ? std::array<PV, 3>{f.v[0], f.v[1], f.v[2]}
                                    : std::array<PV, 3>{f.v[0], f.v[2], f.v[1]},
                               f.slot});
            for (const FaceSeg& sg : inner_segs_) segs.push_back({sg.u, sg.w});
          }
          const bool uniform = lab9[oc[0]] == lab9[oc[1]] && lab9[oc[1]] == lab9[oc[2]] &&
                               lab9[oc[2]] == lab9[8];
          if (uniform) {
            if (!segs.empty()) mismatch("segments on a tetrahedron of one label");
            if (lab9[8] != 0)
              emit(make_tet(resolve(cpv[oc[0]]), resolve(cpv[oc[1]]), resolve(cpv[oc[2]]),
                            resolve(cpv[8])),
                   lab9[8]);
            continue;
          }
          const L3 g{(cpv[oc[0]].at.x + cpv[oc[1]].at.x + cpv[oc[2]].at.x + cpv[8].at.x) / 4,
                     (cpv[oc[0]].at.y + cpv[oc[1]].at.y + cpv[oc[2]].at.y + cpv[8].at.y) / 4,
                     (cpv[oc[0]].at.z + cpv[oc[1]].at.z + cpv[oc[2]].at.z + cpv[8].at.z) / 4};
          const std::int32_t apex = static_cast<std::int32_t>(inner_pv(g).ref);
          for (const auto& sg : segs) {
            find_apex(sg.first, sg.second, apex);
            ++matched;
          }
          for (const auto& f : faces) {
            const std::int32_t label = lab9[f.second];
            if (label == 0) continue;
            emit(make_tet(resolve(f.first[0]), resolve(f.first[1]), resolve(f.first[2]), apex), label);
          }
        }
      }
    if (matched != cell_tris_.size()) mismatch("surface triangles of a tet cell without a segment");
  }

  const GridGeometry& geo_;
  const LabelContour& lc_;
  const std::unordered_map<std::uint64_t, std::int32_t>& global_;
  const std::vector<std::int32_t>& entry_of_;
  const std::vector<std::int64_t>& tri_begin_;
  LabelTetStats& stats_ = stats;
  std::int64_t n_[3] = {0, 0, 0}, c_[3] = {0, 0, 0};
  bool flip_ = false;
  std::int32_t surface_points_ = 0;
  std::int64_t k_ = 0;
  std::int64_t grid_offset_ = 0;
  std::vector<std::int32_t> grid_id_;  // voxel centres of layers k, k + 1: local id or -1
  std::vector<std::array<std::int32_t, 3>> cell_tris_;
  std::vector<std::pair<std::uint64_t, std::int32_t>> inner_;
  std::vector<Poly> polys_;
  std::vector<FaceTri> face_tris_, inner_tris_;
  std::vector<FaceSeg> face_segs_, inner_segs_;
  std::int64_t base_[3] = {0, 0, 0};
  std::int32_t centre_id_ = -1;
};

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

Mesh tetrahedralize_labels(const Volume& volume, const LabelTetOptions& options,
                           LabelTetStats* stats, Mesh* surface) {
  const auto start = std::chrono::steady_clock::now();
  LabelTetStats local;
  LabelContourOptions lo;
  lo.labels = options.labels;
  if (volume.is_labels()) {
    std::vector<std::int32_t> present = labels_present(volume);
    present.erase(std::remove(present.begin(), present.end(), 0), present.end());
    if (present.size() == 1) {
      throw InputError("tet --labels: the label image holds one label only (" +
                       std::to_string(present[0]) +
                       " besides the background 0), so there are no interfaces to mesh; use "
                       "tet --iso for one region");
    }
  }
  LabelContour lc = contour_labels(volume, lo);
  local.seconds_contour = seconds_since(start);
  const auto tets_start = std::chrono::steady_clock::now();
  local.surface_points = static_cast<std::int64_t>(lc.mesh.points.size());
  local.surface_triangles = static_cast<std::int64_t>(lc.mesh.tris.size());
  for (std::int32_t o : lc.mesh.tris.other_material) (o >= 0 ? local.interface_triangles : local.boundary_triangles)++;

  // Layers of cells in parallel, merged in order: the points a layer adds are numbered as the
  // serial scan of all cells would number them (a voxel centre shared with an earlier layer keeps
  // that layer's id), so the mesh does not depend on the number of threads.
  const LabelTetShared shared(volume, lc);
  Mesh mesh;
  mesh.points = lc.mesh.points;
  const std::int32_t surface_points = shared.surface_points;
  std::vector<std::int32_t> sample_id(
      static_cast<size_t>(shared.n[0] * shared.n[1] * shared.n[2]), -1);
  std::vector<std::int32_t> remap;
  const auto merge = [&](LabelTetBuilder& b) {
    remap.resize(b.new_points.size());
    for (size_t p = 0; p < b.new_points.size(); ++p) {
      const std::int64_t s = b.new_sample[p];
      if (s >= 0 && sample_id[static_cast<size_t>(s)] >= 0) {
        remap[p] = sample_id[static_cast<size_t>(s)];
        continue;
      }
      remap[p] = static_cast<std::int32_t>(mesh.points.size());
      mesh.points.push_back(b.new_points[p]);
      if (s >= 0) sample_id[static_cast<size_t>(s)] = remap[p];
    }
    for (Tet t : b.tets) {
      for (std::int32_t& v : t)
        if (v >= surface_points) v = remap[static_cast<size_t>(v - surface_points)];
      mesh.tets.cells.push_back(t);
    }
    mesh.tets.material.insert(mesh.tets.material.end(), b.material.begin(), b.material.end());
    local.cone_cells += b.stats.cone_cells;
    local.tet_cells += b.stats.tet_cells;
    local.plain_cells += b.stats.plain_cells;
    local.apex_fans += b.stats.apex_fans;
    local.added_points += b.stats.added_points;
    local.non_positive_tets += b.stats.non_positive_tets;
  };
  std::int64_t next_layer = 0;
  const std::int64_t layers = shared.c[2];
  tbb::parallel_pipeline(
      static_cast<size_t>(2 * std::max(1, tbb::this_task_arena::max_concurrency())),
      tbb::make_filter<void, std::int64_t>(tbb::filter_mode::serial_in_order,
                                           [&](tbb::flow_control& fc) -> std::int64_t {
                                             if (next_layer >= layers) {
                                               fc.stop();
                                               return 0;
                                             }
                                             return next_layer++;
                                           }) &
          tbb::make_filter<std::int64_t, std::shared_ptr<LabelTetBuilder>>(
              tbb::filter_mode::parallel,
              [&](std::int64_t k) {
                auto b = std::make_shared<LabelTetBuilder>(shared, k);
                b->run();
                return b;
              }) &
          tbb::make_filter<std::shared_ptr<LabelTetBuilder>, void>(
              tbb::filter_mode::serial_in_order,
              [&](const std::shared_ptr<LabelTetBuilder>& b) { merge(*b); }));
  mesh.point_tags.assign(mesh.points.size(), 0);
  for (size_t t = 0; t < lc.mesh.tris.size(); ++t) {
    const std::uint32_t tag = lc.mesh.tris.other_material[t] >= 0 ? kTagInterface : kTagBoundary;
    for (std::int32_t v : lc.mesh.tris.cells[t]) mesh.point_tags[static_cast<size_t>(v)] |= tag;
  }
  local.points = static_cast<std::int64_t>(mesh.points.size());
  local.tets = static_cast<std::int64_t>(mesh.tets.size());
  local.seconds_tets = seconds_since(tets_start);
  if (surface != nullptr) *surface = std::move(lc.mesh);
  if (stats != nullptr) *stats = local;
  return mesh;
}


namespace {

// The point of triangle (a, b, c) nearest to p: by the Voronoi regions of its corners and edges
// (barycentric tests), else the projection into its plane.
Vec3 nearest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double sum = va + vb + vc;
  if (!(sum > 0.0)) return a;  // degenerate triangle
  return a + (vb / sum) * ab + (vc / sum) * ac;
}

}  // namespace

TetImproveOptions label_improve_options() {
  TetImproveOptions o;
  o.target_dihedral = 15.0;
  o.target_mean_ratio = 0.2;
  o.optimise_below = 15.0;
  return o;
}

TetImproveOptions label_improve_options(const Mesh& surface) {
  TetImproveOptions o = label_improve_options();
  o.project_vertex = label_sheet_projector(surface);
  o.move_interfaces = true;
  return o;
}

std::function<bool(std::int32_t, const Vec3&, Vec3*)> label_sheet_projector(const Mesh& surface) {
  struct Data {
    std::vector<Vec3> points;
    std::vector<std::array<std::int32_t, 3>> tris;
    std::vector<std::int64_t> first;     // CSR: the triangles of point v are at first[v] ..
    std::vector<std::int32_t> star;      //   first[v + 1] - 1 of `star`
    std::vector<char> one_sheet;         // all of v's triangles separate the same two sides
  };
  auto d = std::make_shared<Data>();
  const size_t n = surface.points.size(), nt = surface.tris.size();
  d->points = surface.points;
  d->tris = surface.tris.cells;
  const bool tagged = surface.tris.material.size() == nt && surface.tris.other_material.size() == nt;
  // The two sides of a triangle, ordered; unset (no triangle yet) and mixed are marked apart.
  constexpr std::int64_t kUnset = std::numeric_limits<std::int64_t>::min();
  constexpr std::int64_t kMixed = kUnset + 1;
  std::vector<std::int64_t> sides(n, kUnset);
  std::vector<std::int64_t> count(n + 1, 0);
  for (size_t t = 0; t < nt; ++t) {
    std::int64_t a = tagged ? surface.tris.material[t] : 0;
    std::int64_t b = tagged ? surface.tris.other_material[t] : 0;
    if (a > b) std::swap(a, b);
    const std::int64_t key = (a + (std::int64_t{1} << 31)) << 32 | (b + (std::int64_t{1} << 31));
    for (std::int32_t v : surface.tris.cells[t]) {
      auto& s = sides[static_cast<size_t>(v)];
      s = s == kUnset || s == key ? key : kMixed;
      ++count[static_cast<size_t>(v) + 1];
    }
  }
  for (size_t v = 0; v < n; ++v) count[v + 1] += count[v];
  d->first = count;
  d->star.resize(static_cast<size_t>(count[n]));
  for (size_t t = 0; t < nt; ++t)
    for (std::int32_t v : surface.tris.cells[t])
      d->star[static_cast<size_t>(count[static_cast<size_t>(v)]++)] = static_cast<std::int32_t>(t);
  d->one_sheet.resize(n);
  for (size_t v = 0; v < n; ++v) d->one_sheet[v] = sides[v] != kUnset && sides[v] != kMixed;
  return [d](std::int32_t v, const Vec3& p, Vec3* out) -> bool {
    if (v < 0 || static_cast<size_t>(v) >= d->one_sheet.size() ||
        !d->one_sheet[static_cast<size_t>(v)])
      return false;
    double best = std::numeric_limits<double>::infinity();
    for (std::int64_t k = d->first[static_cast<size_t>(v)]; k < d->first[static_cast<size_t>(v) + 1];
         ++k) {
      const auto& t = d->tris[static_cast<size_t>(d->star[static_cast<size_t>(k)])];
      const Vec3 q = nearest_on_triangle(p, d->points[static_cast<size_t>(t[0])],
                                         d->points[static_cast<size_t>(t[1])],
                                         d->points[static_cast<size_t>(t[2])]);
      const double dist = (q - p).squaredNorm();
      if (dist < best) {
        best = dist;
        *out = q;
      }
    }
    return best < std::numeric_limits<double>::infinity();
  };
}

}  // namespace octomesh
