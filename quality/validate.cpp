#include "quality/validate.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "common/errors.h"
#include "quality/metrics.h"
#include "quality/predicates.h"

namespace octomesh {
namespace {

using Id = std::int32_t;

// Block size of the deterministic parallel reductions (cells or faces per block).
constexpr size_t kReduceGrain = 4096;

// ---- union-find -------------------------------------------------------------------------------

class DisjointSets {
 public:
  explicit DisjointSets(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  size_t find(size_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void unite(size_t a, size_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) std::swap(a, b);
    parent_[a] = b;  // the smaller id becomes the root: deterministic
  }

 private:
  std::vector<size_t> parent_;
};

// Sorts `items` by `less`, given that `bucket_of(item)` (in [0, buckets)) is the leading part of
// the order: a counting sort into buckets, then each (small) bucket sorted on its own. Linear in
// the number of items for mesh keys bucketed by their smallest vertex id.
template <typename T, typename Bucket, typename Less>
std::vector<T> bucket_sort(const std::vector<T>& items, size_t buckets, Bucket bucket_of,
                           Less less) {
  std::vector<size_t> start(buckets + 1, 0);
  for (const T& item : items) ++start[bucket_of(item) + 1];
  for (size_t b = 0; b < buckets; ++b) start[b + 1] += start[b];
  std::vector<T> sorted(items.size());
  {
    std::vector<size_t> fill(start.begin(), start.end() - 1);
    for (const T& item : items) sorted[fill[bucket_of(item)]++] = item;
  }
  tbb::parallel_for(tbb::blocked_range<size_t>(0, buckets),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t b = r.begin(); b != r.end(); ++b) {
                        std::sort(sorted.begin() + static_cast<std::ptrdiff_t>(start[b]),
                                  sorted.begin() + static_cast<std::ptrdiff_t>(start[b + 1]), less);
                      }
                    });
  return sorted;
}

template <int N>
void check_block_ids(const CellBlock<N>& block, const char* what, size_t num_points) {
  for (size_t i = 0; i < block.size(); ++i) {
    for (int k = 0; k < N; ++k) {
      const Id v = block.cells[i][k];
      if (v < 0 || static_cast<size_t>(v) >= num_points) {
        throw InputError(std::string("mesh: ") + what + " " + std::to_string(i) +
                         " references vertex " + std::to_string(v) +
                         "; vertex ids must be in [0, " + std::to_string(num_points) + ")");
      }
    }
  }
  if (!block.material.empty() && block.material.size() != block.size()) {
    throw InputError(std::string("mesh: ") + what + " material array has " +
                     std::to_string(block.material.size()) + " entries for " +
                     std::to_string(block.size()) + " cells; expected 0 or one per cell");
  }
}

// ---- surfaces ---------------------------------------------------------------------------------

// A face side: the undirected edge key, the face, its local side and whether the face traverses
// the edge from the smaller id to the larger.
struct HalfEdge {
  std::uint64_t key;
  std::int64_t face;
  std::uint8_t side;
  std::uint8_t forward;
};

std::uint64_t edge_key(Id a, Id b) {
  const auto lo = static_cast<std::uint64_t>(std::min(a, b));
  const auto hi = static_cast<std::uint64_t>(std::max(a, b));
  return (lo << 32) | hi;
}

// Faces as polygons over a common id space: triangles first, then quads.
struct FaceList {
  const std::vector<std::array<Id, 3>>* tris;
  const std::vector<std::array<Id, 4>>* quads;
  size_t size() const { return tris->size() + quads->size(); }
  int corners(size_t f) const { return f < tris->size() ? 3 : 4; }
  Id vertex(size_t f, int k) const {
    return f < tris->size() ? (*tris)[f][k] : (*quads)[f - tris->size()][k];
  }
  // Index of corner k of face f among all corners.
  size_t corner(size_t f, int k) const {
    return f < tris->size() ? 3 * f + k : 3 * tris->size() + 4 * (f - tris->size()) + k;
  }
  size_t corner_count() const { return 3 * tris->size() + 4 * quads->size(); }
};

bool has_repeated_id(const FaceList& faces, size_t f) {
  const int n = faces.corners(f);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (faces.vertex(f, i) == faces.vertex(f, j)) return true;
    }
  }
  return false;
}

bool face_is_degenerate(const std::vector<Vec3>& points, const FaceList& faces, size_t f) {
  if (has_repeated_id(faces, f)) return true;
  const auto& p = [&](int k) -> const Vec3& { return points[faces.vertex(f, k)]; };
  if (faces.corners(f) == 3) return collinear(p(0), p(1), p(2));
  return collinear(p(0), p(1), p(2)) && collinear(p(0), p(1), p(3)) &&
         collinear(p(0), p(2), p(3)) && collinear(p(1), p(2), p(3));
}

SurfaceCheck check_faces(const std::vector<Vec3>& points, const FaceList& faces) {
  SurfaceCheck out;
  out.triangles = static_cast<std::int64_t>(faces.tris->size());
  out.quads = static_cast<std::int64_t>(faces.quads->size());
  out.faces = out.triangles + out.quads;
  const size_t nf = faces.size();

  std::vector<HalfEdge> half_edges;
  half_edges.reserve(faces.corner_count());
  for (size_t f = 0; f < nf; ++f) {
    const int n = faces.corners(f);
    for (int k = 0; k < n; ++k) {
      const Id a = faces.vertex(f, k), b = faces.vertex(f, (k + 1) % n);
      if (a == b) continue;
      half_edges.push_back({edge_key(a, b), static_cast<std::int64_t>(f),
                            static_cast<std::uint8_t>(k), static_cast<std::uint8_t>(a < b)});
    }
  }
  half_edges = bucket_sort(
      half_edges, points.size(), [](const HalfEdge& h) { return static_cast<size_t>(h.key >> 32); },
      [](const HalfEdge& x, const HalfEdge& y) {
        if (x.key != y.key) return x.key < y.key;
        if (x.face != y.face) return x.face < y.face;
        return x.side < y.side;
      });

  // Corners around a vertex are joined when their faces share an edge at that vertex; a vertex
  // whose corners fall into more than one set has more than one fan.
  DisjointSets fans(faces.corner_count());
  for (size_t f = 0; f < nf; ++f) {
    const int n = faces.corners(f);
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        if (faces.vertex(f, i) == faces.vertex(f, j))
          fans.unite(faces.corner(f, i), faces.corner(f, j));
      }
    }
  }
  auto corner_at = [&](const HalfEdge& h, bool at_smaller) {
    const size_t f = static_cast<size_t>(h.face);
    const int n = faces.corners(f);
    const int start = h.side, end = (h.side + 1) % n;
    // The side goes from corner `start` to corner `end`; forward means start holds the smaller id.
    const bool start_is_smaller = h.forward != 0;
    return faces.corner(f, (at_smaller == start_is_smaller) ? start : end);
  };
  for (size_t i = 0; i < half_edges.size();) {
    size_t j = i + 1;
    while (j < half_edges.size() && half_edges[j].key == half_edges[i].key) ++j;
    const size_t n = j - i;
    ++out.edges;
    if (n == 1) ++out.boundary_edges;
    if (n > 2) ++out.nonmanifold_edges;
    if (n == 2 && half_edges[i].forward == half_edges[i + 1].forward) ++out.misoriented_edges;
    for (size_t k = i + 1; k < j; ++k) {
      fans.unite(corner_at(half_edges[i], true), corner_at(half_edges[k], true));
      fans.unite(corner_at(half_edges[i], false), corner_at(half_edges[k], false));
    }
    i = j;
  }

  std::vector<std::int64_t> first_fan(points.size(), -1);
  std::vector<std::uint8_t> multi_fan(points.size(), 0);
  DisjointSets parts(points.size());
  for (size_t f = 0; f < nf; ++f) {
    const int n = faces.corners(f);
    for (int k = 0; k < n; ++k) {
      const auto v = static_cast<size_t>(faces.vertex(f, k));
      const auto root = static_cast<std::int64_t>(fans.find(faces.corner(f, k)));
      if (first_fan[v] < 0) {
        first_fan[v] = root;
      } else if (first_fan[v] != root) {
        multi_fan[v] = 1;
      }
      if (k > 0) parts.unite(v, static_cast<size_t>(faces.vertex(f, 0)));
    }
  }
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (size_t v = 0; v < points.size(); ++v) {
    if (first_fan[v] < 0) continue;
    ++out.vertices;
    out.nonmanifold_vertices += multi_fan[v];
    if (parts.find(v) == v) ++out.components;
    lo = lo.cwiseMin(points[v]);
    hi = hi.cwiseMax(points[v]);
  }
  out.unreferenced_vertices = static_cast<std::int64_t>(points.size()) - out.vertices;
  out.euler_characteristic = out.vertices - out.edges + out.faces;
  if (out.closed_manifold() && out.oriented() &&
      (2 * out.components - out.euler_characteristic) % 2 == 0) {
    out.genus = (2 * out.components - out.euler_characteristic) / 2;
  }

  // Degenerate faces, area and enclosed volume (relative to the bounding-box centre so that
  // meshes far from the origin keep their accuracy; for a closed surface the reference point
  // does not matter).
  const Vec3 ref = out.vertices > 0 ? Vec3(0.5 * (lo + hi)) : Vec3::Zero();
  struct Sums {
    std::int64_t degenerate = 0;
    double area = 0.0, volume = 0.0;
  };
  // Deterministic reduction over fixed blocks: the floating-point sums do not depend on the
  // number of threads or on scheduling.
  const Sums sums = tbb::parallel_deterministic_reduce(
      tbb::blocked_range<size_t>(0, nf, kReduceGrain), Sums{},
      [&](const tbb::blocked_range<size_t>& r, Sums s) {
        for (size_t f = r.begin(); f != r.end(); ++f) {
          if (face_is_degenerate(points, faces, f)) ++s.degenerate;
          const Vec3 q0 = points[faces.vertex(f, 0)] - ref;
          const Vec3 q1 = points[faces.vertex(f, 1)] - ref;
          const Vec3 q2 = points[faces.vertex(f, 2)] - ref;
          if (faces.corners(f) == 3) {
            s.area += 0.5 * (q1 - q0).cross(q2 - q0).norm();
            s.volume += q0.dot(q1.cross(q2)) / 6.0;
          } else {
            const Vec3 q3 = points[faces.vertex(f, 3)] - ref;
            s.area += 0.25 * ((q1 - q0).cross(q2 - q0).norm() + (q2 - q0).cross(q3 - q0).norm() +
                              (q1 - q0).cross(q3 - q0).norm() + (q2 - q1).cross(q3 - q1).norm());
            s.volume += (q0.dot(q1.cross(q2)) + q0.dot(q2.cross(q3)) + q0.dot(q1.cross(q3)) +
                         q1.dot(q2.cross(q3))) /
                        12.0;
          }
        }
        return s;
      },
      [](Sums a, const Sums& b) {
        a.degenerate += b.degenerate;
        a.area += b.area;
        a.volume += b.volume;
        return a;
      });
  out.degenerate_faces = sums.degenerate;
  out.area = sums.area;
  out.enclosed_volume = sums.volume;
  return out;
}

// ---- volumes ----------------------------------------------------------------------------------

std::uint64_t pack(Id a, Id b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
         static_cast<std::uint32_t>(b);
}

std::uint64_t face_tag(std::int64_t cell, int local, bool forward) {
  return ((static_cast<std::uint64_t>(cell) * 8u + static_cast<std::uint64_t>(local)) << 1) |
         (forward ? 1u : 0u);
}

CellFace tri_face(Id a, Id b, Id c, std::int64_t cell, int local) {
  // Rotate the smallest id to the front; the direction is whether the next id is the smaller.
  const Id v[3] = {a, b, c};
  int m = 0;
  if (v[1] < v[m]) m = 1;
  if (v[2] < v[m]) m = 2;
  const Id x = v[(m + 1) % 3], y = v[(m + 2) % 3];
  return {
      pack(v[m], std::min(x, y)),
      (static_cast<std::uint64_t>(static_cast<std::uint32_t>(std::max(x, y))) << 32) | 0xffffffffu,
      face_tag(cell, local, x < y)};
}

CellFace quad_face(const Id v[4], std::int64_t cell, int local) {
  int m = 0;
  for (int k = 1; k < 4; ++k) {
    if (v[k] < v[m]) m = k;
  }
  const Id n1 = v[(m + 1) % 4], n2 = v[(m + 2) % 4], n3 = v[(m + 3) % 4];
  return {pack(v[m], n2), pack(std::min(n1, n3), std::max(n1, n3)), face_tag(cell, local, n1 < n3)};
}

}  // namespace

namespace {

// Face records per pass of match_faces by default (24 bytes each: 192 MB), so that the face
// table of a mesh of any size fits in a bounded memory; cell_faces makes one pass over all.
constexpr std::uint64_t kFacesPerPass = std::uint64_t{1} << 23;

// Cells per chunk of the face passes: a pass skips the chunks whose faces' smallest ids all lie
// outside its range.
constexpr size_t kFaceChunk = 4096;

// The faces of the tets and hexes of a mesh, bucketed by their smallest vertex id (the bucket of
// a face leads its key), made in passes over ranges of buckets.
class FaceTable {
 public:
  explicit FaceTable(const Mesh& mesh)
      : mesh_(mesh), nt_(mesh.tets.size()), nh_(mesh.hexes.size()) {
    check_vertex_ids(mesh);
    // Faces per bucket, and per chunk of cells the range of their faces' buckets.
    count_.assign(mesh.points.size(), 0);
    const size_t cells = nt_ + nh_;
    const size_t chunks = (cells + kFaceChunk - 1) / kFaceChunk;
    chunk_lo_.assign(chunks, std::numeric_limits<std::uint32_t>::max());
    chunk_hi_.assign(chunks, 0);
    for (size_t c = 0; c < cells; ++c) {
      for_faces(c, [&](const CellFace& f) {
        const std::uint32_t b = bucket_of(f);
        if (count_[b] == std::numeric_limits<std::uint32_t>::max()) {
          throw InputError("mesh: vertex " + std::to_string(b) + " is in more than 2^32 faces");
        }
        ++count_[b];
        chunk_lo_[c / kFaceChunk] = std::min(chunk_lo_[c / kFaceChunk], b);
        chunk_hi_[c / kFaceChunk] = std::max(chunk_hi_[c / kFaceChunk], b);
      });
    }
  }

  size_t buckets() const { return count_.size(); }
  std::uint64_t faces_in(size_t b) const { return count_[b]; }

  /// The faces whose buckets are in [b0, b1), sorted by face key and then by tag, into `faces`
  /// (resized). Each bucket's count is used as its fill position and ends as its end offset.
  void make(size_t b0, size_t b1, std::vector<CellFace>& faces) {
    std::uint64_t total = 0;
    for (size_t b = b0; b < b1; ++b) total += count_[b];
    if (total > std::numeric_limits<std::uint32_t>::max()) {
      throw InputError("mesh: more than 2^32 faces in one pass");
    }
    faces.resize(total);
    // count_[b] becomes the start of bucket b within this pass.
    std::uint32_t offset = 0;
    for (size_t b = b0; b < b1; ++b) {
      const std::uint32_t n = count_[b];
      count_[b] = offset;
      offset += n;
    }
    for (size_t chunk = 0; chunk < chunk_lo_.size(); ++chunk) {
      if (chunk_hi_[chunk] < b0 || chunk_lo_[chunk] >= b1) continue;
      const size_t end = std::min(nt_ + nh_, (chunk + 1) * kFaceChunk);
      for (size_t c = chunk * kFaceChunk; c < end; ++c) {
        for_faces(c, [&](const CellFace& f) {
          const std::uint32_t b = bucket_of(f);
          if (b >= b0 && b < b1) faces[count_[b]++] = f;
        });
      }
    }
    // Now count_[b] is the end of bucket b: sort each bucket, then restore the counts.
    tbb::parallel_for(tbb::blocked_range<size_t>(b0, b1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t b = r.begin(); b != r.end(); ++b) {
        const std::uint32_t start = b == b0 ? 0 : count_[b - 1];
        std::sort(faces.begin() + static_cast<std::ptrdiff_t>(start),
                  faces.begin() + static_cast<std::ptrdiff_t>(count_[b]),
                  [](const CellFace& x, const CellFace& y) {
                    if (x.hi != y.hi) return x.hi < y.hi;
                    if (x.lo != y.lo) return x.lo < y.lo;
                    return x.tag < y.tag;
                  });
      }
    });
    for (size_t b = b1; b-- > b0;) count_[b] -= b == b0 ? 0 : count_[b - 1];
  }

 private:
  static std::uint32_t bucket_of(const CellFace& f) { return static_cast<std::uint32_t>(f.hi >> 32); }

  // Calls fn(face) for the faces of cell c (tets first, then hexes).
  template <typename Fn>
  void for_faces(size_t c, Fn&& fn) const {
    if (c < nt_) {
      const auto& v = mesh_.tets.cells[c];
      for (int f = 0; f < 4; ++f) {
        const auto& lf = kTetFaces[f];
        fn(tri_face(v[lf[0]], v[lf[1]], v[lf[2]], static_cast<std::int64_t>(c), f));
      }
    } else {
      const auto& v = mesh_.hexes.cells[c - nt_];
      for (int f = 0; f < 6; ++f) {
        const auto& lf = kHexFaces[f];
        const Id q[4] = {v[lf[0]], v[lf[1]], v[lf[2]], v[lf[3]]};
        fn(quad_face(q, static_cast<std::int64_t>(c), f));
      }
    }
  }

  const Mesh& mesh_;
  size_t nt_, nh_;
  std::vector<std::uint32_t> count_;
  std::vector<std::uint32_t> chunk_lo_, chunk_hi_;
};

}  // namespace

std::vector<CellFace> cell_faces(const Mesh& mesh) {
  FaceTable table(mesh);
  std::vector<CellFace> faces;
  table.make(0, table.buckets(), faces);
  return faces;
}

FaceMatching match_faces(const Mesh& mesh) { return match_faces(mesh, kFacesPerPass); }

FaceMatching match_faces(const Mesh& mesh, std::uint64_t faces_per_pass) {
  FaceTable table(mesh);
  FaceMatching out;
  std::vector<CellFace> faces;
  // Passes over ranges of buckets of at most faces_per_pass faces (or one bucket).
  for (size_t b0 = 0; b0 < table.buckets();) {
    size_t b1 = b0;
    std::uint64_t total = 0;
    while (b1 < table.buckets() && (b1 == b0 || total + table.faces_in(b1) <= faces_per_pass))
      total += table.faces_in(b1++);
    table.make(b0, b1, faces);
    for (size_t i = 0; i < faces.size();) {
      size_t j = i + 1;
      while (j < faces.size() && faces[j].same_face(faces[i])) ++j;
      const size_t n = j - i;
      if (n == 1) out.boundary.emplace_back(faces[i].cell(), faces[i].local());
      if (n == 2) {
        ++out.interior;
        if (faces[i].forward() == faces[i + 1].forward()) ++out.misoriented;
      }
      if (n > 2) ++out.overshared;
      i = j;
    }
    b0 = b1;
  }
  std::sort(out.boundary.begin(), out.boundary.end());
  return out;
}

namespace {

// The boundary faces of `matching` as a surface mesh. `compact` false: every point of `mesh`
// is copied with its id; true: only the points of boundary faces, in the order of their ids (a
// monotone renumbering: check_surface and count_hanging_nodes give the same counts, sums and
// bounds on it, except unreferenced_vertices, which counts the points the copy leaves out).
Mesh make_boundary_mesh(const Mesh& mesh, const FaceMatching& matching, bool compact = false) {
  Mesh out;
  const auto nt = static_cast<std::int64_t>(mesh.tets.size());
  std::vector<Id> id;  // compact: the new id of each point of a boundary face, -1 elsewhere
  if (compact) {
    id.assign(mesh.points.size(), -1);
    auto mark = [&](Id v) { id[static_cast<size_t>(v)] = 0; };
    for (const auto& [cell, local] : matching.boundary) {
      if (cell < nt) {
        for (const int k : kTetFaces[local]) mark(mesh.tets.cells[static_cast<size_t>(cell)][k]);
      } else {
        for (const int k : kHexFaces[local]) mark(mesh.hexes.cells[static_cast<size_t>(cell - nt)][k]);
      }
    }
    Id next = 0;
    for (size_t v = 0; v < id.size(); ++v) {
      if (id[v] < 0) continue;
      id[v] = next++;
      out.points.push_back(mesh.points[v]);
      if (!mesh.point_tags.empty()) out.point_tags.push_back(mesh.point_tags[v]);
    }
  } else {
    out.points = mesh.points;
    out.point_tags = mesh.point_tags;
  }
  const auto map = [&](Id v) { return compact ? id[static_cast<size_t>(v)] : v; };
  for (const auto& [cell, local] : matching.boundary) {
    if (cell < nt) {
      const auto& c = mesh.tets.cells[static_cast<size_t>(cell)];
      const auto& lf = kTetFaces[local];
      out.tris.add({map(c[lf[0]]), map(c[lf[1]]), map(c[lf[2]])},
                   mesh.tets.material_of(static_cast<size_t>(cell)));
    } else {
      const auto h = static_cast<size_t>(cell - nt);
      const auto& c = mesh.hexes.cells[h];
      const auto& lf = kHexFaces[local];
      out.quads.add({map(c[lf[0]]), map(c[lf[1]]), map(c[lf[2]]), map(c[lf[3]])},
                    mesh.hexes.material_of(h));
    }
  }
  return out;
}

// ---- hanging nodes ----------------------------------------------------------------------------

// Whether p lies strictly inside an edge of the polygon, or strictly inside the polygon itself
// (a quad: its planar interior when planar, else one of the four triangles of its two diagonal
// splits, or a diagonal).
bool lies_inside_face(const Vec3& p, const Vec3* q, int n) {
  for (int k = 0; k < n; ++k) {
    if (strictly_inside_segment(p, q[k], q[(k + 1) % n])) return true;
  }
  if (n == 3) return strictly_inside_triangle(p, q[0], q[1], q[2]);
  if (strictly_inside_triangle(p, q[0], q[1], q[2]) ||
      strictly_inside_triangle(p, q[0], q[2], q[3]) || strictly_inside_segment(p, q[0], q[2])) {
    return true;
  }
  if (orient3d(q[0], q[1], q[2], q[3]) == 0) return false;
  return strictly_inside_triangle(p, q[0], q[1], q[3]) ||
         strictly_inside_triangle(p, q[1], q[2], q[3]) || strictly_inside_segment(p, q[1], q[3]);
}

std::int64_t count_hanging_nodes(const Mesh& boundary) {
  const std::vector<Vec3>& pts = boundary.points;
  const FaceList faces{&boundary.tris.cells, &boundary.quads.cells};
  const size_t nf = faces.size();
  if (nf == 0) return 0;

  // Face bounding boxes, and a uniform grid over them sized to about one face per cell.
  std::vector<Vec3> box_lo(nf), box_hi(nf);
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  double size_sum = 0.0;
  for (size_t f = 0; f < nf; ++f) {
    box_lo[f] = box_hi[f] = pts[faces.vertex(f, 0)];
    for (int k = 1; k < faces.corners(f); ++k) {
      box_lo[f] = box_lo[f].cwiseMin(pts[faces.vertex(f, k)]);
      box_hi[f] = box_hi[f].cwiseMax(pts[faces.vertex(f, k)]);
    }
    lo = lo.cwiseMin(box_lo[f]);
    hi = hi.cwiseMax(box_hi[f]);
    size_sum += (box_hi[f] - box_lo[f]).maxCoeff();
  }
  const Vec3 extent = hi - lo;
  double h = size_sum / static_cast<double>(nf);
  if (!(h > 0)) h = std::max(extent.maxCoeff(), 1.0);
  std::array<std::int64_t, 3> dims;
  const double max_cells = 4.0 * static_cast<double>(nf) + 64.0;
  for (;;) {
    double total = 1.0;
    for (int a = 0; a < 3; ++a) {
      dims[a] = std::max<std::int64_t>(1, static_cast<std::int64_t>(extent[a] / h) + 1);
      total *= static_cast<double>(dims[a]);
    }
    if (total <= max_cells) break;
    h *= 1.5;
  }
  auto cell_of = [&](double x, int a) {
    const double t = std::floor((x - lo[a]) / h);
    return static_cast<std::int64_t>(std::clamp(t, 0.0, static_cast<double>(dims[a] - 1)));
  };
  const size_t ncells = static_cast<size_t>(dims[0] * dims[1] * dims[2]);
  std::vector<std::int64_t> start(ncells + 1, 0);
  auto for_cells = [&](size_t f, auto&& fn) {
    const std::int64_t i0 = cell_of(box_lo[f].x(), 0), i1 = cell_of(box_hi[f].x(), 0);
    const std::int64_t j0 = cell_of(box_lo[f].y(), 1), j1 = cell_of(box_hi[f].y(), 1);
    const std::int64_t k0 = cell_of(box_lo[f].z(), 2), k1 = cell_of(box_hi[f].z(), 2);
    for (std::int64_t k = k0; k <= k1; ++k) {
      for (std::int64_t j = j0; j <= j1; ++j) {
        for (std::int64_t i = i0; i <= i1; ++i)
          fn(static_cast<size_t>((k * dims[1] + j) * dims[0] + i));
      }
    }
  };
  for (size_t f = 0; f < nf; ++f) for_cells(f, [&](size_t c) { ++start[c + 1]; });
  for (size_t c = 0; c < ncells; ++c) start[c + 1] += start[c];
  std::vector<std::int64_t> fill(start.begin(), start.end() - 1);
  std::vector<std::int64_t> bucket(static_cast<size_t>(start[ncells]));
  for (size_t f = 0; f < nf; ++f) {
    for_cells(f, [&](size_t c) {
      bucket[static_cast<size_t>(fill[c]++)] = static_cast<std::int64_t>(f);
    });
  }

  // The vertices of boundary faces, each tested once against the faces of its grid cell.
  std::vector<std::uint8_t> used(pts.size(), 0);
  for (size_t f = 0; f < nf; ++f) {
    for (int k = 0; k < faces.corners(f); ++k) used[static_cast<size_t>(faces.vertex(f, k))] = 1;
  }
  return tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, pts.size()), std::int64_t{0},
      [&](const tbb::blocked_range<size_t>& r, std::int64_t count) {
        for (size_t v = r.begin(); v != r.end(); ++v) {
          if (!used[v]) continue;
          const Vec3& p = pts[v];
          const size_t c = static_cast<size_t>(
              (cell_of(p.z(), 2) * dims[1] + cell_of(p.y(), 1)) * dims[0] + cell_of(p.x(), 0));
          for (std::int64_t b = start[c]; b < start[c + 1]; ++b) {
            const auto f = static_cast<size_t>(bucket[static_cast<size_t>(b)]);
            if ((p.array() < box_lo[f].array()).any() || (p.array() > box_hi[f].array()).any()) {
              continue;
            }
            const int n = faces.corners(f);
            Vec3 q[4];
            bool corner = false;
            for (int k = 0; k < n; ++k) {
              corner = corner || static_cast<size_t>(faces.vertex(f, k)) == v;
              q[k] = pts[faces.vertex(f, k)];
            }
            if (!corner && lies_inside_face(p, q, n)) {
              ++count;
              break;
            }
          }
        }
        return count;
      },
      [](std::int64_t a, std::int64_t b) { return a + b; });
}

}  // namespace

void check_vertex_ids(const Mesh& mesh) {
  const size_t n = mesh.points.size();
  check_block_ids(mesh.tris, "triangle", n);
  check_block_ids(mesh.quads, "quad", n);
  check_block_ids(mesh.tets, "tetrahedron", n);
  check_block_ids(mesh.hexes, "hexahedron", n);
}

SurfaceCheck check_surface(const Mesh& mesh) {
  check_vertex_ids(mesh);
  return check_faces(mesh.points, FaceList{&mesh.tris.cells, &mesh.quads.cells});
}

Mesh boundary_surface(const Mesh& volume_mesh) {
  check_vertex_ids(volume_mesh);
  return make_boundary_mesh(volume_mesh, match_faces(volume_mesh));
}

VolumeCheck check_volume(const Mesh& mesh) {
  check_vertex_ids(mesh);
  VolumeCheck out;
  out.tets = static_cast<std::int64_t>(mesh.tets.size());
  out.hexes = static_cast<std::int64_t>(mesh.hexes.size());
  out.cells = out.tets + out.hexes;

  std::vector<std::uint8_t> used(mesh.points.size(), 0);
  for (const auto& c : mesh.tets.cells) {
    for (const Id v : c) used[static_cast<size_t>(v)] = 1;
  }
  for (const auto& c : mesh.hexes.cells) {
    for (const Id v : c) used[static_cast<size_t>(v)] = 1;
  }
  out.vertices = std::count(used.begin(), used.end(), std::uint8_t{1});

  struct Sums {
    std::int64_t inverted = 0, degenerate = 0;
    double volume = 0.0;
  };
  auto join = [](Sums a, const Sums& b) {
    a.inverted += b.inverted;
    a.degenerate += b.degenerate;
    a.volume += b.volume;
    return a;
  };
  const auto& pts = mesh.points;
  const Sums tet_sums = tbb::parallel_deterministic_reduce(
      tbb::blocked_range<size_t>(0, mesh.tets.size(), kReduceGrain), Sums{},
      [&](const tbb::blocked_range<size_t>& r, Sums s) {
        for (size_t t = r.begin(); t != r.end(); ++t) {
          const auto& c = mesh.tets.cells[t];
          const Vec3 &a = pts[c[0]], &b = pts[c[1]], &cc = pts[c[2]], &d = pts[c[3]];
          const int o = orient3d(a, b, cc, d);
          if (o <= 0) ++s.inverted;
          if (o == 0) ++s.degenerate;
          s.volume += tet_volume(a, b, cc, d);
        }
        return s;
      },
      join);
  const Sums hex_sums = tbb::parallel_deterministic_reduce(
      tbb::blocked_range<size_t>(0, mesh.hexes.size(), kReduceGrain), Sums{},
      [&](const tbb::blocked_range<size_t>& r, Sums s) {
        for (size_t h = r.begin(); h != r.end(); ++h) {
          std::array<Vec3, 8> p;
          for (int k = 0; k < 8; ++k) p[k] = pts[mesh.hexes.cells[h][k]];
          const int o = hex_orientation(p);
          if (o <= 0) ++s.inverted;
          if (o == 0) ++s.degenerate;
          s.volume += hex_volume(p);
        }
        return s;
      },
      join);
  out.inverted = tet_sums.inverted + hex_sums.inverted;
  out.degenerate_cells = tet_sums.degenerate + hex_sums.degenerate;
  out.total_volume = tet_sums.volume + hex_sums.volume;

  const FaceMatching matching = match_faces(mesh);
  out.boundary_faces = static_cast<std::int64_t>(matching.boundary.size());
  out.interior_faces = matching.interior;
  out.overshared_faces = matching.overshared;
  out.misoriented_faces = matching.misoriented;
  // Boundary faces per cell: the list is sorted by cell, so each cell's faces are adjacent.
  out.tets_by_boundary_faces[0] = out.tets;
  out.hexes_by_boundary_faces[0] = out.hexes;
  for (size_t i = 0; i < matching.boundary.size();) {
    size_t j = i + 1;
    while (j < matching.boundary.size() &&
           matching.boundary[j].first == matching.boundary[i].first) {
      ++j;
    }
    const size_t k = j - i;
    if (matching.boundary[i].first < out.tets) {
      --out.tets_by_boundary_faces[0];
      ++out.tets_by_boundary_faces[k];
    } else {
      --out.hexes_by_boundary_faces[0];
      ++out.hexes_by_boundary_faces[k];
    }
    i = j;
  }
  // The boundary with its own points only (not a copy of every point of the mesh).
  const Mesh boundary = make_boundary_mesh(mesh, matching, true);
  out.boundary = check_surface(boundary);
  out.boundary.unreferenced_vertices =
      static_cast<std::int64_t>(mesh.points.size()) - out.boundary.vertices;
  out.hanging_nodes = count_hanging_nodes(boundary);
  return out;
}

}  // namespace octomesh
