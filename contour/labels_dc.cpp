#include "contour/labels_dc.h"

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <unordered_map>

#include "common/errors.h"
#include "common/progress.h"

namespace octomesh {

int label_face_diagonal(const std::int32_t lab[4]) {
  const bool d0 = lab[0] == lab[2], d1 = lab[1] == lab[3];
  if (d0 && d1) return lab[0] < lab[1] ? 0 : 1;
  if (d1) return 1;
  return 0;
}

int label_face_slot_corner(int a, int s, int x) {
  static const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const int p = (a + 1) % 3, q = (a + 2) % 3;
  return (s << a) | (uv[x][0] << p) | (uv[x][1] << q);
}

void label_corner_regions(const std::int32_t lab8[8], int region[8]) {
  for (int b = 0; b < 8; ++b) region[b] = b;
  auto find = [&](int x) {
    while (region[x] != x) x = region[x];
    return x;
  };
  auto unite = [&](int x, int y) {
    x = find(x);
    y = find(y);
    if (x != y) region[std::max(x, y)] = std::min(x, y);
  };
  for (int b = 0; b < 8; ++b)
    for (int a = 0; a < 3; ++a)
      if (!((b >> a) & 1) && lab8[b] == lab8[b | (1 << a)]) unite(b, b | (1 << a));
  for (int a = 0; a < 3; ++a)
    for (int s = 0; s < 2; ++s) {
      std::int32_t lab[4];
      int corner[4];
      for (int x = 0; x < 4; ++x) {
        corner[x] = label_face_slot_corner(a, s, x);
        lab[x] = lab8[corner[x]];
      }
      const int d = label_face_diagonal(lab);
      if (lab[d] == lab[d + 2]) unite(corner[d], corner[d + 2]);
    }
  for (int b = 0; b < 8; ++b) region[b] = find(b);
}

namespace {

// ---- vertex keys ------------------------------------------------------------------------------
// Vertices shared between cells are found by integer keys, never by coordinates:
//   edge  : kEdgeKey | (3 * flat sample + axis)              the midpoint of a grid edge
//   face  : kFaceKey | (4 * (3 * flat sample + axis) + sub)  sub 0: diagonal midpoint,
//                                                            1 + t: junction of triangle t
//   local : kLocalKey | n                                     private to one tet cell
constexpr std::uint64_t kEdgeKey = 1ull << 62;
constexpr std::uint64_t kFaceKey = 2ull << 62;
constexpr std::uint64_t kLocalKey = 3ull << 62;
constexpr std::uint64_t kKeyType = 3ull << 62;

inline bool is_diagonal_key(std::uint64_t key) {
  return (key & kKeyType) == kFaceKey && (key & 3u) == 0;
}

// A segment of the interface graph on a cell's boundary, directed so that corner `left` is on
// its left seen from outside the cell (corner ids are the caller's).
struct Seg {
  std::uint64_t u = 0, w = 0;
  Vec3 pu, pw;  // padded index coordinates
  std::int8_t left = 0, right = 0;
  std::int8_t tri = 0;  // which triangle of its face (faces only)
};

// Marching-triangles graph of one triangle, corners counter-clockwise seen from outside.
// edge_key[e] is the crossing key of edge (e, e + 1).
void triangle_segments(const std::int32_t lab[3], const std::int8_t id[3], const Vec3 pos[3],
                       const std::uint64_t edge_key[3], std::uint64_t junction, std::int8_t tri,
                       std::vector<Seg>& out) {
  const bool change[3] = {lab[0] != lab[1], lab[1] != lab[2], lab[2] != lab[0]};
  const int changes = change[0] + change[1] + change[2];
  if (changes == 0) return;
  auto mid = [&](int e) -> Vec3 { return 0.5 * (pos[e] + pos[(e + 1) % 3]); };
  if (changes == 2) {
    // Cut off the odd corner j: the segment from edge (i, j) to edge (j, k) has j on its right.
    const int j = !change[0] ? 2 : (!change[1] ? 0 : 1);
    const int i = (j + 2) % 3;
    Seg s;
    s.u = edge_key[i];
    s.w = edge_key[j];
    s.pu = mid(i);
    s.pw = mid(j);
    s.left = id[i];
    s.right = id[j];
    s.tri = tri;
    out.push_back(s);
    return;
  }
  const Vec3 centre = (pos[0] + pos[1] + pos[2]) / 3.0;
  for (int e = 0; e < 3; ++e) {
    Seg s;
    s.u = edge_key[e];
    s.w = junction;
    s.pu = mid(e);
    s.pw = centre;
    s.left = id[e];
    s.right = id[(e + 1) % 3];
    s.tri = tri;
    out.push_back(s);
  }
}

constexpr int kFaceTriangles[2][2][3] = {{{0, 1, 2}, {0, 2, 3}}, {{0, 1, 3}, {1, 2, 3}}};

struct FaceInput {
  std::int32_t lab[4];
  Vec3 pos[4];
  std::uint64_t edge_key[4];  // edge x joins corners x and x + 1
  std::uint64_t base = 0;     // kFaceKey | 4 * (3 * flat + axis)
};

// The graph of one face seen from its +axis side (corner ids 0-3). Without triangle_mode the
// diagonal's midpoint (always of degree 2) is spliced out.
void face_segments(const FaceInput& f, bool triangle_mode, std::vector<Seg>& out) {
  const int d = label_face_diagonal(f.lab);
  const std::size_t first = out.size();
  const std::uint64_t diag_key = f.base;
  for (int t = 0; t < 2; ++t) {
    const int* c = kFaceTriangles[d][t];
    std::int32_t lab[3];
    std::int8_t id[3];
    Vec3 pos[3];
    std::uint64_t ek[3];
    for (int v = 0; v < 3; ++v) {
      lab[v] = f.lab[c[v]];
      id[v] = static_cast<std::int8_t>(c[v]);
      pos[v] = f.pos[c[v]];
      const int x = c[v], y = c[(v + 1) % 3];
      if ((x + 1) % 4 == y) {
        ek[v] = f.edge_key[x];
      } else if ((y + 1) % 4 == x) {
        ek[v] = f.edge_key[y];
      } else {
        ek[v] = diag_key;
      }
    }
    triangle_segments(lab, id, pos, ek, f.base + 1 + static_cast<std::uint64_t>(t),
                      static_cast<std::int8_t>(t), out);
  }
  if (triangle_mode) return;
  int a = -1, b = -1;
  for (std::size_t s = first; s < out.size(); ++s) {
    if (out[s].u == diag_key || out[s].w == diag_key) (a < 0 ? a : b) = static_cast<int>(s);
  }
  if (a < 0) return;
  Seg& sa = out[static_cast<std::size_t>(a)];
  Seg sb = out[static_cast<std::size_t>(b)];
  auto reverse = [](Seg& s) {
    std::swap(s.u, s.w);
    std::swap(s.pu, s.pw);
    std::swap(s.left, s.right);
  };
  // Chain them head to tail through the diagonal point (both keep the same labels on each side).
  if (sa.u == diag_key) reverse(sa);
  if (sb.w == diag_key) reverse(sb);
  sa.w = sb.w;
  sa.pw = sb.pw;
  out.erase(out.begin() + b);
}

// ---- the padded grid ----------------------------------------------------------------------------

struct Grid {
  std::int64_t n[3] = {0, 0, 0};  // padded samples per axis
  std::int64_t c[3] = {0, 0, 0};  // cells per axis (n - 1)
  std::vector<std::int32_t> lab;  // padded labels

  std::int64_t flat(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i + n[0] * (j + n[1] * k);
  }
  std::int64_t cell_flat(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i + c[0] * (j + c[1] * k);
  }
};

inline int corner_bit(int corner, int axis) { return (corner >> axis) & 1; }

// One cell: its corners and the graph on its faces.
struct CellView {
  std::int64_t base[3] = {0, 0, 0};
  std::int32_t lab[9];  // corners 0-7, [8] the centre of a tet cell
  Vec3 pos[9];
  std::int64_t sample[8];
};

CellView make_cell(const Grid& g, std::int64_t i, std::int64_t j, std::int64_t k) {
  CellView v;
  v.base[0] = i;
  v.base[1] = j;
  v.base[2] = k;
  for (int b = 0; b < 8; ++b) {
    const std::int64_t x = i + corner_bit(b, 0), y = j + corner_bit(b, 1), z = k + corner_bit(b, 2);
    v.sample[b] = g.flat(x, y, z);
    v.lab[b] = g.lab[static_cast<std::size_t>(v.sample[b])];
    v.pos[b] = Vec3(static_cast<double>(x), static_cast<double>(y), static_cast<double>(z));
  }
  v.lab[8] = 0;
  v.pos[8] = Vec3(i + 0.5, j + 0.5, k + 0.5);
  return v;
}

std::uint64_t edge_key(const CellView& v, int c0, int c1) {
  const int lo = c0 & c1, diff = c0 ^ c1;
  const int axis = diff == 1 ? 0 : (diff == 2 ? 1 : 2);
  return kEdgeKey | static_cast<std::uint64_t>(3 * v.sample[lo] + axis);
}

std::uint64_t face_base(const CellView& v, int a, int s) {
  const std::int64_t lower = v.sample[s << a];
  return kFaceKey | static_cast<std::uint64_t>(4 * (3 * lower + a));
}

// The segments of face (a, s) of the cell, seen from outside the cell, corner ids 0-7.
void cell_face_segments(const CellView& v, int a, int s, bool triangle_mode,
                        std::vector<Seg>& out) {
  FaceInput f;
  int corner[4];
  for (int x = 0; x < 4; ++x) {
    corner[x] = label_face_slot_corner(a, s, x);
    f.lab[x] = v.lab[corner[x]];
    f.pos[x] = v.pos[corner[x]];
  }
  for (int x = 0; x < 4; ++x) f.edge_key[x] = edge_key(v, corner[x], corner[(x + 1) % 4]);
  f.base = face_base(v, a, s);
  const std::size_t first = out.size();
  face_segments(f, triangle_mode, out);
  for (std::size_t i = first; i < out.size(); ++i) {
    Seg& sg = out[i];
    sg.left = static_cast<std::int8_t>(corner[sg.left]);
    sg.right = static_cast<std::int8_t>(corner[sg.right]);
    if (s == 0) std::swap(sg.left, sg.right);  // the cell sees this face from its -a side
  }
}

// Components of a segment set: comp[s] for each segment, returns the count.
int segment_components(const std::vector<Seg>& segs, std::vector<int>& comp,
                       std::vector<std::uint64_t>& keys, std::vector<int>& parent) {
  keys.clear();
  parent.clear();
  auto local = [&](std::uint64_t key) {
    for (std::size_t i = 0; i < keys.size(); ++i)
      if (keys[i] == key) return static_cast<int>(i);
    keys.push_back(key);
    parent.push_back(static_cast<int>(parent.size()));
    return static_cast<int>(keys.size() - 1);
  };
  auto find = [&](int x) {
    while (parent[static_cast<std::size_t>(x)] != x) x = parent[static_cast<std::size_t>(x)];
    return x;
  };
  for (std::size_t s = 0; s < segs.size(); ++s) {
    const int x = find(local(segs[s].u)), y = find(local(segs[s].w));
    if (x != y) parent[static_cast<std::size_t>(std::max(x, y))] = std::min(x, y);
  }
  std::vector<int> id(keys.size(), -1);
  int count = 0;
  comp.assign(segs.size(), 0);
  for (std::size_t s = 0; s < segs.size(); ++s) {
    const int r = find(local(segs[s].u));
    if (id[static_cast<std::size_t>(r)] < 0) id[static_cast<std::size_t>(r)] = count++;
    comp[s] = id[static_cast<std::size_t>(r)];
  }
  return count;
}

// True when one component of the cell's graph borders two separate regions of one label.
bool cell_conflicts(const CellView& v, const std::vector<Seg>& segs, const std::vector<int>& comp) {
  int region[8];
  label_corner_regions(v.lab, region);
  // (component, label) -> region, found by a scan: cells hold a few dozen segments at most.
  std::vector<std::array<std::int32_t, 3>> seen;
  for (std::size_t s = 0; s < segs.size(); ++s) {
    for (int side = 0; side < 2; ++side) {
      const int corner = side ? segs[s].right : segs[s].left;
      const std::int32_t label = v.lab[corner];
      bool found = false;
      for (const auto& e : seen) {
        if (e[0] == comp[s] && e[1] == label) {
          if (e[2] != region[corner]) return true;
          found = true;
        }
      }
      if (!found) seen.push_back({comp[s], label, region[corner]});
    }
  }
  return false;
}

// The most frequent corner label (ties to the lower one).
std::int32_t majority_label(const CellView& v) {
  std::int32_t best = v.lab[0];
  int best_count = 0;
  for (int b = 0; b < 8; ++b) {
    int count = 0;
    for (int c = 0; c < 8; ++c) count += v.lab[c] == v.lab[b];
    if (count > best_count || (count == best_count && v.lab[b] < best)) {
      best = v.lab[b];
      best_count = count;
    }
  }
  return best;
}

// ---- the builder --------------------------------------------------------------------------------

class Builder {
 public:
  Builder(const Grid& g, LabelContour& out) : g_(g), out_(out) {
    global_.reserve(1 << 16);
  }

  void run() {
    const std::int64_t cells = g_.c[0] * g_.c[1] * g_.c[2];
    conflict_.assign(static_cast<std::size_t>(cells), 0);
    progress_set_total(static_cast<std::uint64_t>(2 * g_.c[2]));
    for (std::int64_t k = 0; k < g_.c[2]; ++k, progress_advance()) {
      for (std::int64_t j = 0; j < g_.c[1]; ++j)
        for (std::int64_t i = 0; i < g_.c[0]; ++i) {
          if (!crossed(i, j, k)) continue;
          const CellView v = make_cell(g_, i, j, k);
          segs_.clear();
          for (int a = 0; a < 3; ++a)
            for (int s = 0; s < 2; ++s) cell_face_segments(v, a, s, false, segs_);
          segment_components(segs_, comp_, keys_, parent_);
          if (cell_conflicts(v, segs_, comp_))
            conflict_[static_cast<std::size_t>(g_.cell_flat(i, j, k))] = 1;
        }
    }
    for (std::int64_t k = 0; k < g_.c[2]; ++k, progress_advance()) {
      for (std::int64_t j = 0; j < g_.c[1]; ++j)
        for (std::int64_t i = 0; i < g_.c[0]; ++i) {
          if (!crossed(i, j, k)) continue;
          if (conflict_[static_cast<std::size_t>(g_.cell_flat(i, j, k))]) {
            tet_cell(i, j, k);
          } else {
            cone_cell(i, j, k);
          }
        }
    }
  }

 private:
  bool crossed(std::int64_t i, std::int64_t j, std::int64_t k) const {
    const std::int32_t l0 = g_.lab[static_cast<std::size_t>(g_.flat(i, j, k))];
    for (int b = 1; b < 8; ++b) {
      const std::int64_t x = i + corner_bit(b, 0), y = j + corner_bit(b, 1),
                         z = k + corner_bit(b, 2);
      if (g_.lab[static_cast<std::size_t>(g_.flat(x, y, z))] != l0) return true;
    }
    return false;
  }

  bool is_conflict(std::int64_t i, std::int64_t j, std::int64_t k) const {
    if (i < 0 || j < 0 || k < 0 || i >= g_.c[0] || j >= g_.c[1] || k >= g_.c[2]) return false;
    return conflict_[static_cast<std::size_t>(g_.cell_flat(i, j, k))] != 0;
  }

  // Whether face (a, s) of cell (i, j, k) keeps its diagonal vertex: a tet cell on either side.
  bool face_triangle_mode(const CellView& v, int a, int s) const {
    std::int64_t n[3] = {v.base[0], v.base[1], v.base[2]};
    n[a] += s ? 1 : -1;
    return is_conflict(v.base[0], v.base[1], v.base[2]) || is_conflict(n[0], n[1], n[2]);
  }

  std::int32_t add_point(const Vec3& p, LabelContour::VertexKind kind) {
    out_.mesh.points.push_back(p);
    out_.padded_index.push_back(p);
    out_.vertex_kind.push_back(kind);
    return static_cast<std::int32_t>(out_.mesh.points.size() - 1);
  }

  std::int32_t vertex(std::uint64_t key, const Vec3& p) {
    if ((key & kKeyType) == kLocalKey) {
      for (const auto& e : local_)
        if (e.first == key) return e.second;
      const std::int32_t id = add_point(p, LabelContour::kInnerVertex);
      local_.emplace_back(key, id);
      return id;
    }
    auto [it, inserted] = global_.try_emplace(key, 0);
    if (inserted) {
      it->second = add_point(p, (key & kKeyType) == kEdgeKey ? LabelContour::kEdgeVertex
                                                             : LabelContour::kFaceVertex);
    }
    return it->second;
  }

  void emit(std::int32_t apex, const Seg& s, std::int32_t left, std::int32_t right) {
    std::int32_t material = 0, other = 0;
    bool material_left = true;
    if (left == 0) {
      material = right;
      other = -1;
      material_left = false;
    } else if (right == 0) {
      material = left;
      other = -1;
    } else if (left < right) {
      material = left;
      other = right;
    } else {
      material = right;
      other = left;
      material_left = false;
    }
    const std::int32_t u = vertex(s.u, s.pu), w = vertex(s.w, s.pw);
    // A segment with the material on its left, coned from an interior vertex as (apex, w, u),
    // has its normal pointing away from the material.
    out_.mesh.tris.cells.push_back(material_left ? std::array<std::int32_t, 3>{apex, w, u}
                                                 : std::array<std::int32_t, 3>{apex, u, w});
    out_.mesh.tris.material.push_back(material);
    out_.mesh.tris.other_material.push_back(other);
  }

  void cone_cell(std::int64_t i, std::int64_t j, std::int64_t k) {
    const CellView v = make_cell(g_, i, j, k);
    segs_.clear();
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) cell_face_segments(v, a, s, face_triangle_mode(v, a, s), segs_);
    const int n = segment_components(segs_, comp_, keys_, parent_);
    // Each component's vertex: the mass point of its crossing and junction points (diagonal
    // midpoints, present only next to tet cells, are left out so the vertex does not depend on
    // the neighbours).
    std::vector<Vec3> sum(static_cast<std::size_t>(n), Vec3::Zero());
    std::vector<int> count(static_cast<std::size_t>(n), 0);
    mass_keys_.clear();
    for (std::size_t s = 0; s < segs_.size(); ++s) {
      const std::size_t c = static_cast<std::size_t>(comp_[s]);
      // Each point is the start of exactly one segment of the oriented graph on the sphere
      // except junctions and diagonal points; count every distinct point once.
      if (!is_diagonal_key(segs_[s].u)) add_unique(c, segs_[s].u, segs_[s].pu, sum, count);
      if (!is_diagonal_key(segs_[s].w)) add_unique(c, segs_[s].w, segs_[s].pw, sum, count);
    }
    LabelContour::Cell cell;
    cell.cell = g_.cell_flat(i, j, k);
    cell.first_vertex = static_cast<std::int32_t>(out_.mesh.points.size());
    cell.vertex_count = n;
    std::vector<std::int32_t> apex(static_cast<std::size_t>(n));
    for (int c = 0; c < n; ++c) {
      const std::size_t cc = static_cast<std::size_t>(c);
      apex[cc] = add_point(sum[cc] / count[cc], LabelContour::kCellVertex);
    }
    for (std::size_t s = 0; s < segs_.size(); ++s)
      emit(apex[static_cast<std::size_t>(comp_[s])], segs_[s], v.lab[segs_[s].left],
           v.lab[segs_[s].right]);
    out_.cells.push_back(cell);
    ++out_.cone_cells;
  }

  void add_unique(std::size_t c, std::uint64_t key, const Vec3& p, std::vector<Vec3>& sum,
                  std::vector<int>& count) {
    for (const auto& e : mass_keys_)
      if (e.first == key) return;
    mass_keys_.emplace_back(key, static_cast<int>(c));
    sum[c] += p;
    ++count[c];
  }

  void tet_cell(std::int64_t i, std::int64_t j, std::int64_t k) {
    CellView v = make_cell(g_, i, j, k);
    v.lab[8] = majority_label(v);
    local_.clear();
    struct Tet {
      int corner[4];  // a, b, c (counter-clockwise seen from outside the cell), centre
      std::vector<Seg> segs;
    };
    std::vector<Tet> tets;
    tets.reserve(12);
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        std::vector<Seg> face;
        cell_face_segments(v, a, s, true, face);
        std::int32_t lab[4];
        int slot[4];
        for (int x = 0; x < 4; ++x) {
          slot[x] = label_face_slot_corner(a, s, x);
          lab[x] = v.lab[slot[x]];
        }
        const int d = label_face_diagonal(lab);
        for (int t = 0; t < 2; ++t) {
          Tet tet;
          const int* c = kFaceTriangles[d][t];
          tet.corner[0] = slot[c[0]];
          tet.corner[1] = s ? slot[c[1]] : slot[c[2]];
          tet.corner[2] = s ? slot[c[2]] : slot[c[1]];
          tet.corner[3] = 8;
          for (const Seg& sg : face)
            if (sg.tri == t) tet.segs.push_back(sg);
          // The three inner faces (y, x, centre) for each edge x -> y of the outer triangle.
          for (int e = 0; e < 3; ++e) {
            const int x = tet.corner[e], y = tet.corner[(e + 1) % 3];
            const std::int32_t tl[3] = {v.lab[y], v.lab[x], v.lab[8]};
            const std::int8_t id[3] = {static_cast<std::int8_t>(y), static_cast<std::int8_t>(x), 8};
            const Vec3 tp[3] = {v.pos[y], v.pos[x], v.pos[8]};
            const bool along_edge = __builtin_popcount(static_cast<unsigned>(x ^ y)) == 1;
            const std::uint64_t ek[3] = {
                along_edge ? edge_key(v, x, y) : face_base(v, a, s),
                kLocalKey | static_cast<std::uint64_t>(16 + x),
                kLocalKey | static_cast<std::uint64_t>(16 + y)};
            const std::uint64_t junction =
                kLocalKey | static_cast<std::uint64_t>(64 + 8 * std::min(x, y) + std::max(x, y));
            triangle_segments(tl, id, tp, ek, junction, 0, tet.segs);
          }
          tets.push_back(std::move(tet));
        }
      }
    LabelContour::Cell cell;
    cell.cell = g_.cell_flat(i, j, k);
    cell.tets = true;
    cell.centre_label = v.lab[8];
    cell.first_vertex = static_cast<std::int32_t>(out_.mesh.points.size());
    // Inner vertices first (contiguous), then the triangles.
    std::vector<std::int32_t> apex(tets.size(), -1);
    for (std::size_t t = 0; t < tets.size(); ++t) {
      if (tets[t].segs.empty()) continue;
      const Vec3 centroid = 0.25 * (v.pos[tets[t].corner[0]] + v.pos[tets[t].corner[1]] +
                                    v.pos[tets[t].corner[2]] + v.pos[8]);
      apex[t] = add_point(centroid, LabelContour::kInnerVertex);
      for (const Seg& sg : tets[t].segs) {
        if ((sg.u & kKeyType) == kLocalKey) vertex(sg.u, sg.pu);
        if ((sg.w & kKeyType) == kLocalKey) vertex(sg.w, sg.pw);
      }
    }
    cell.vertex_count = static_cast<std::int32_t>(out_.mesh.points.size()) - cell.first_vertex;
    for (std::size_t t = 0; t < tets.size(); ++t)
      for (const Seg& sg : tets[t].segs) emit(apex[t], sg, v.lab[sg.left], v.lab[sg.right]);
    out_.cells.push_back(cell);
    ++out_.tet_cells;
  }

  const Grid& g_;
  LabelContour& out_;
  std::vector<std::uint8_t> conflict_;
  std::unordered_map<std::uint64_t, std::int32_t> global_;
  std::vector<std::pair<std::uint64_t, std::int32_t>> local_;
  std::vector<std::pair<std::uint64_t, int>> mass_keys_;
  std::vector<Seg> segs_;
  std::vector<int> comp_;
  std::vector<std::uint64_t> keys_;
  std::vector<int> parent_;
};

}  // namespace

std::vector<std::int32_t> labels_present(const Volume& volume) {
  std::vector<std::int32_t> l = volume.labels;
  std::sort(l.begin(), l.end());
  l.erase(std::unique(l.begin(), l.end()), l.end());
  return l;
}

std::string label_ranges(const std::vector<std::int32_t>& labels) {
  std::string s;
  for (std::size_t i = 0; i < labels.size();) {
    std::size_t j = i;
    while (j + 1 < labels.size() && labels[j + 1] == labels[j] + 1) ++j;
    if (!s.empty()) s += ' ';
    s += std::to_string(labels[i]);
    if (j > i) s += (j == i + 1 ? " " : "-") + std::to_string(labels[j]);
    i = j + 1;
  }
  return s;
}

std::vector<Mesh> label_region_surfaces(const Mesh& interfaces,
                                        const std::vector<std::int32_t>& labels) {
  std::vector<Mesh> out(labels.size());
  std::unordered_map<std::int32_t, std::size_t> slot;
  for (std::size_t i = 0; i < labels.size(); ++i) slot.emplace(labels[i], i);
  std::vector<std::vector<std::int32_t>> remap(labels.size());
  auto add = [&](std::size_t r, std::array<std::int32_t, 3> c, bool flip, std::int32_t material) {
    Mesh& m = out[r];
    std::vector<std::int32_t>& map = remap[r];
    if (map.empty()) map.assign(interfaces.points.size(), -1);
    for (std::int32_t& v : c) {
      std::int32_t& id = map[static_cast<std::size_t>(v)];
      if (id < 0) {
        id = static_cast<std::int32_t>(m.points.size());
        m.points.push_back(interfaces.points[static_cast<std::size_t>(v)]);
      }
      v = id;
    }
    if (flip) std::swap(c[1], c[2]);
    m.tris.cells.push_back(c);
    m.tris.material.push_back(material);
  };
  for (std::size_t t = 0; t < interfaces.tris.size(); ++t) {
    const std::int32_t a = interfaces.tris.material_of(t);
    const std::int32_t b =
        interfaces.tris.other_material.empty() ? -1 : interfaces.tris.other_material[t];
    if (auto it = slot.find(a); it != slot.end()) add(it->second, interfaces.tris.cells[t], false, a);
    if (auto it = slot.find(b); it != slot.end()) add(it->second, interfaces.tris.cells[t], true, b);
  }
  return out;
}

LabelContour contour_labels(const Volume& volume, const LabelContourOptions& options) {
  if (!volume.is_labels()) throw InputError("contour_labels needs a label image (integer labels)");
  const std::vector<std::int32_t> present = labels_present(volume);
  if (!present.empty() && present.front() < 0) {
    throw InputError("label image holds the negative label " + std::to_string(present.front()) +
                     "; labels must be >= 0 (0 is the background)");
  }
  std::vector<std::int32_t> nonzero;
  for (std::int32_t l : present)
    if (l != 0) nonzero.push_back(l);
  std::vector<std::int32_t> keep = options.labels;
  std::sort(keep.begin(), keep.end());
  keep.erase(std::unique(keep.begin(), keep.end()), keep.end());
  for (std::int32_t l : keep) {
    if (l == 0 || !std::binary_search(nonzero.begin(), nonzero.end(), l)) {
      throw InputError("label " + std::to_string(l) +
                       (l == 0 ? " is the background" : " is not in the image") +
                       "; its labels are " +
                       (nonzero.empty() ? std::string("none") : label_ranges(nonzero)) +
                       " (0 is the background)");
    }
  }
  if (keep.empty()) keep = nonzero;
  if (keep.empty()) throw InputError("the label image holds no label other than the background 0");

  Grid g;
  const Index3& dims = volume.geometry.dims;
  for (int a = 0; a < 3; ++a) {
    g.n[a] = dims[static_cast<std::size_t>(a)] + 2;
    g.c[a] = g.n[a] - 1;
  }
  g.lab.assign(static_cast<std::size_t>(g.n[0] * g.n[1] * g.n[2]), 0);
  const bool all = keep.size() == nonzero.size();
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i) {
        const std::int32_t l =
            volume.labels[static_cast<std::size_t>(volume.geometry.flat_index(i, j, k))];
        const bool kept = l != 0 && (all || std::binary_search(keep.begin(), keep.end(), l));
        g.lab[static_cast<std::size_t>(g.flat(i + 1, j + 1, k + 1))] = kept ? l : 0;
      }

  LabelContour out;
  out.labels = keep;
  Builder(g, out).run();

  // Padded index coordinates -> physical; a frame that reverses orientation flips the triangles.
  for (Vec3& p : out.mesh.points) p = volume.geometry.to_physical(p - Vec3::Ones());
  const Mat3 frame = volume.geometry.direction * volume.geometry.spacing.asDiagonal();
  if (frame.determinant() < 0)
    for (auto& t : out.mesh.tris.cells) std::swap(t[1], t[2]);
  out.padded_dims = {g.n[0], g.n[1], g.n[2]};
  out.padded_labels = std::move(g.lab);
  return out;
}

}  // namespace octomesh
