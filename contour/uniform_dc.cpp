#include "contour/uniform_dc.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <type_traits>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "common/errors.h"
#include "common/progress.h"
#include "common/tolerances.h"
#include "contour/quad_diagonal.h"
#include "octree/hermite.h"
#include "octree/qef.h"

namespace octomesh {

namespace {

// ---- the grid seen by the contourer ---------------------------------------------------------
// Extended coordinates: sample s' = s + 1 for the image sample s, so s' = 0 and s' = n + 1 are
// the virtual outside layer; cell c' spans samples c' and c' + 1, c' in [0, n]. Blocks hold
// kB^3 cells; a block's buffer holds its cells' corners plus one more sample layer on every side
// (for the neighbour cells the manifold test looks at).
constexpr int kB = 8;
constexpr int kL = kB + 3;  // buffer samples per axis: local sample index -1 .. kB + 1
constexpr int kCells = kB * kB * kB;

inline int buf_index(int i, int j, int k) { return (i + 1) + kL * ((j + 1) + kL * (k + 1)); }
constexpr int kCornerOffset[8] = {0,      1,          kL,          1 + kL,
                                  kL* kL, 1 + kL* kL, kL + kL* kL, 1 + kL + kL* kL};
constexpr int kAxisStride[3] = {1, kL, kL* kL};

// ---- cube conventions ----------------------------------------------------------------------
// Corner b has coordinates (b & 1, b >> 1 & 1, b >> 2 & 1). Edge 4 a + u + 2 v runs along axis
// a, with coordinate u on axis (a + 1) % 3 and v on axis (a + 2) % 3. Face 2 a + side lies in
// the plane {coordinate a = side}.
inline int corner_bit(int corner, int axis) { return (corner >> axis) & 1; }

int edge_from_corner(int axis, int corner) {
  return 4 * axis + corner_bit(corner, (axis + 1) % 3) + 2 * corner_bit(corner, (axis + 2) % 3);
}

int edge_lower_corner(int edge) {
  const int a = edge / 4, u = edge & 1, v = (edge >> 1) & 1;
  return (u << ((a + 1) % 3)) | (v << ((a + 2) % 3));
}

// The four corners of face f in cyclic order (p, q) = (0,0), (1,0), (1,1), (0,1), with
// p = (a + 1) % 3, q = (a + 2) % 3, and the edges between consecutive corners.
struct FaceLayout {
  int corner[4];
  int edge[4];  // edge[i] joins corner[i] and corner[(i + 1) % 4]
};

FaceLayout face_layout(int face) {
  const int a = face / 2, side = face % 2, p = (a + 1) % 3, q = (a + 2) % 3;
  const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  FaceLayout f{};
  for (int i = 0; i < 4; ++i) f.corner[i] = (side << a) | (uv[i][0] << p) | (uv[i][1] << q);
  for (int i = 0; i < 4; ++i) {
    const int c0 = f.corner[i], c1 = f.corner[(i + 1) % 4];
    const int diff = c0 ^ c1;
    const int axis = diff == 1 ? 0 : (diff == 2 ? 1 : 2);
    f.edge[i] = edge_from_corner(axis, std::min(c0, c1));
  }
  return f;
}

// Sheet components of a cell for each sign configuration (bit b: corner b inside) and each set
// of face decisions (bit f: on an ambiguous face f the two inside corners are connected across
// the face; ignored on other faces). A component is a cycle of face segments: the boundary of
// one disk of the surface inside the cell.
struct CellTopology {
  std::uint32_t edge_component = 0;  // 2 bits per edge (valid on sign-change edges)
  std::uint8_t components = 0;
  std::uint8_t joined_faces = 0;  // bit f: ambiguous face f's two segments in one component
};

class TopologyTable {
 public:
  TopologyTable() {
    for (int f = 0; f < 6; ++f) layout_[f] = face_layout(f);
    for (int config = 0; config < 256; ++config)
      for (int decisions = 0; decisions < 64; ++decisions)
        table_[config * 64 + decisions] = build(config, decisions);
  }
  const CellTopology& get(int config, int decisions) const {
    return table_[config * 64 + decisions];
  }
  const FaceLayout& layout(int face) const { return layout_[face]; }

 private:
  CellTopology build(int config, int decisions) const {
    int parent[12];
    for (int e = 0; e < 12; ++e) parent[e] = e;
    auto find = [&](int e) {
      while (parent[e] != e) e = parent[e] = parent[parent[e]];
      return e;
    };
    auto unite = [&](int x, int y) { parent[find(x)] = find(y); };
    int seg_a[6] = {-1, -1, -1, -1, -1, -1}, seg_b[6] = {-1, -1, -1, -1, -1, -1};
    for (int f = 0; f < 6; ++f) {
      const FaceLayout& fl = layout_[f];
      bool in[4], change[4];
      int changes = 0;
      for (int i = 0; i < 4; ++i) in[i] = (config >> fl.corner[i]) & 1;
      for (int i = 0; i < 4; ++i) changes += change[i] = in[i] != in[(i + 1) % 4];
      if (changes == 2) {
        int first = -1;
        for (int i = 0; i < 4; ++i)
          if (change[i]) {
            if (first < 0) {
              first = fl.edge[i];
            } else {
              unite(first, fl.edge[i]);
            }
          }
      } else if (changes == 4) {
        // Cut off the corners that are not connected across the face: the outside ones when the
        // inside corners are connected, else the inside ones.
        const bool inside_connected = (decisions >> f) & 1;
        int cut = 0;
        for (int i = 0; i < 4; ++i) {
          if (in[i] != inside_connected) {
            const int e0 = fl.edge[(i + 3) % 4], e1 = fl.edge[i];
            unite(e0, e1);
            (cut++ == 0 ? seg_a[f] : seg_b[f]) = e0;
          }
        }
      }
    }
    CellTopology t;
    int label[12];
    for (int e = 0; e < 12; ++e) label[e] = -1;
    for (int e = 0; e < 12; ++e) {
      const int c0 = edge_lower_corner(e), c1 = c0 | (1 << (e / 4));
      if (((config >> c0) & 1) == ((config >> c1) & 1)) continue;
      const int root = find(e);
      if (label[root] < 0) label[root] = t.components++;
      t.edge_component |= static_cast<std::uint32_t>(label[root]) << (2 * e);
    }
    for (int f = 0; f < 6; ++f)
      if (seg_a[f] >= 0 && find(seg_a[f]) == find(seg_b[f])) t.joined_faces |= 1 << f;
    return t;
  }

  FaceLayout layout_[6];
  std::vector<CellTopology> table_ = std::vector<CellTopology>(256 * 64);
};

const TopologyTable& topology() {
  static const TopologyTable table;
  return table;
}

inline int edge_component(std::uint32_t bits, int edge) { return (bits >> (2 * edge)) & 3; }

// ---- per-block work --------------------------------------------------------------------------

struct Grid {
  const GridField* field = nullptr;
  const float* dense = nullptr;
  // A computed field's samples of image z layers slab_z .. slab_z + slab_layers - 1 (x fastest,
  // whole layers), when the fast path has sampled them (load_samples reads them there).
  const float* slab = nullptr;
  std::int64_t slab_z = 0, slab_layers = 0;
  std::int64_t n[3] = {0, 0, 0};       // image samples per axis
  std::int64_t blocks[3] = {0, 0, 0};  // blocks per axis over the extended cells [0, n]
  double iso = 0.0;
  float nan = std::numeric_limits<float>::quiet_NaN();
};

// What the phases keep of an active block (inactive blocks keep nothing).
struct BlockData {
  bool active = false;
  std::vector<float> samples;              // a computed field's block samples (kL^3 layout)
  std::vector<std::uint8_t> config;        // per cell: sign configuration
  std::vector<std::uint8_t> ambiguous;     // per cell: ambiguous faces
  std::vector<std::uint8_t> decisions;     // per cell: face decisions (asymptotic, corrected)
  std::vector<std::uint32_t> faces;        // ambiguous upper faces: 4 * cell + axis
  std::vector<std::int32_t> first_vertex;  // per cell: first local vertex, -1 when none
  std::vector<std::uint32_t> components;   // per cell: edge -> component bits
  std::vector<Vec3> points;                // QEF vertices, index coordinates
  std::vector<Vec3> mass;                  // the same vertices' mass points
  std::int64_t offset = 0;                 // global id of the first vertex
  std::vector<std::array<std::int32_t, 4>> quads;
  std::vector<std::uint8_t> quad_dir;  // 2 * axis + (outward normal along -axis)
  std::int64_t surface_cells = 0, multi_sheet_cells = 0, qef_rejected = 0;
};

// Scratch reused by one thread across blocks.
struct Scratch {
  std::vector<float> samples = std::vector<float>(kL * kL * kL);
  std::vector<float> real;  // a computed field's block samples
  std::vector<std::int32_t> stamp = std::vector<std::int32_t>(3 * kL * kL * kL, -1);
  std::vector<HermiteSample> crossing = std::vector<HermiteSample>(3 * kL * kL * kL);
  std::int32_t block_stamp = 0;
};

// Loads the samples of local indices [lo_local, hi_local] (inclusive, within -1 .. kB + 1) of the
// block whose local sample 0 is extended sample `origin`; outside the image: NaN (outside).
void load_samples(const Grid& g, const std::int64_t origin[3], int lo_local, int hi_local,
                  Scratch& s) {
  std::int64_t rlo[3], rhi[3];  // the image part, in image sample indices
  bool empty = false;
  for (int a = 0; a < 3; ++a) {
    rlo[a] = std::max<std::int64_t>(origin[a] + lo_local - 1, 0);
    rhi[a] = std::min<std::int64_t>(origin[a] + hi_local - 1, g.n[a] - 1);
    if (rlo[a] > rhi[a]) empty = true;
  }
  for (int k = lo_local; k <= hi_local; ++k)
    for (int j = lo_local; j <= hi_local; ++j) {
      float* row = &s.samples[static_cast<size_t>(buf_index(lo_local, j, k))];
      std::fill(row, row + (hi_local - lo_local + 1), g.nan);
    }
  if (empty) return;
  const Index3 lo{rlo[0], rlo[1], rlo[2]};
  const Index3 cnt{rhi[0] - rlo[0] + 1, rhi[1] - rlo[1] + 1, rhi[2] - rlo[2] + 1};
  const int off[3] = {static_cast<int>(rlo[0] + 1 - origin[0]),
                      static_cast<int>(rlo[1] + 1 - origin[1]),
                      static_cast<int>(rlo[2] + 1 - origin[2])};
  if (g.dense != nullptr || g.slab != nullptr) {
    const float* base = g.dense != nullptr ? g.dense : g.slab;
    const std::int64_t z0 = g.dense != nullptr ? 0 : g.slab_z;
    for (std::int64_t k = 0; k < cnt[2]; ++k)
      for (std::int64_t j = 0; j < cnt[1]; ++j) {
        const float* src = base + (lo[0] + g.n[0] * (lo[1] + j + g.n[1] * (lo[2] + k - z0)));
        float* dst = &s.samples[static_cast<size_t>(
            buf_index(off[0], off[1] + static_cast<int>(j), off[2] + static_cast<int>(k)))];
        std::copy(src, src + cnt[0], dst);
      }
  } else {
    s.real.resize(static_cast<size_t>(cnt[0] * cnt[1] * cnt[2]));
    g.field->sample_block(lo, cnt, s.real.data());
    const float* src = s.real.data();
    for (std::int64_t k = 0; k < cnt[2]; ++k)
      for (std::int64_t j = 0; j < cnt[1]; ++j, src += cnt[0]) {
        float* dst = &s.samples[static_cast<size_t>(
            buf_index(off[0], off[1] + static_cast<int>(j), off[2] + static_cast<int>(k)))];
        std::copy(src, src + cnt[0], dst);
      }
  }
}

inline int cell_config(const float* corner0, double iso) {
  int config = 0;
  for (int b = 0; b < 8; ++b) config |= is_inside(corner0[kCornerOffset[b]], iso) << b;
  return config;
}

// Asymptotic decisions (bit f: inside corners connected across ambiguous face f) and the mask of
// ambiguous faces, from the cell's corner values.
void face_decisions(const float value[8], int config, double iso, int* decisions, int* ambiguous) {
  const TopologyTable& topo = topology();
  *decisions = 0;
  *ambiguous = 0;
  for (int f = 0; f < 6; ++f) {
    const FaceLayout& fl = topo.layout(f);
    const int i0 = (config >> fl.corner[0]) & 1, i1 = (config >> fl.corner[1]) & 1;
    const int i2 = (config >> fl.corner[2]) & 1, i3 = (config >> fl.corner[3]) & 1;
    if (!(i0 == i2 && i1 == i3 && i0 != i1)) continue;
    *ambiguous |= 1 << f;
    const double a0 = value[fl.corner[0]], a1 = value[fl.corner[1]];
    const double a2 = value[fl.corner[2]], a3 = value[fl.corner[3]];
    const double saddle = (a0 * a2 - a1 * a3) / (a0 + a2 - a1 - a3);
    if (is_inside(saddle, iso)) *decisions |= 1 << f;
  }
}

// Crossing point (index coordinates) of the edge of local axis `a` from local sample (i, j, k)
// of stored data, with end values f0, f1: the root of the linear interpolant; at the inside end
// for an edge to a sample outside the image (or a NaN sample).
inline Vec3 crossing_point(const Grid& g, const std::int64_t origin[3], double f0, double f1, int i,
                           int j, int k, int a) {
  Vec3 p(static_cast<double>(origin[0] + i - 1), static_cast<double>(origin[1] + j - 1),
         static_cast<double>(origin[2] + k - 1));
  if (std::isnan(f0) || std::isnan(f1)) {
    if (!is_inside(f0, g.iso)) p[a] += 1.0;
  } else {
    p[a] += linear_crossing(f0, f1, g.iso);
  }
  return p;
}

// Hermite sample of the edge of local axis `a` from local sample (i, j, k) of the block.
HermiteSample compute_crossing(const Grid& g, const std::int64_t origin[3], const float* samples,
                               int i, int j, int k, int a) {
  const int idx = buf_index(i, j, k);
  const double f0 = samples[idx], f1 = samples[idx + kAxisStride[a]];
  const bool in0 = is_inside(f0, g.iso);
  Index3 v{origin[0] + i - 1, origin[1] + j - 1, origin[2] + k - 1};  // image index of the start
  Vec3 dir = Vec3::Zero();
  dir[a] = in0 ? -1.0 : 1.0;  // towards the inside end
  HermiteSample h;
  const bool real = !std::isnan(f0) && !std::isnan(f1);
  if (!real) {
    // An edge to a sample outside the image (or a NaN sample): the crossing sits at the inside
    // sample, with the edge direction as normal.
    h.point = Vec3(static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2]));
    if (!in0) h.point[a] += 1.0;
    h.normal = dir;
    return h;
  }
  if (g.dense != nullptr) {
    const double t = linear_crossing(f0, f1, g.iso);
    h.point = Vec3(static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2]));
    h.point[a] += t;
    const Vec3 grad = g.field->gradient(h.point);
    const double len = grad.norm();
    h.normal = (len > 0.0 && std::isfinite(len)) ? Vec3(grad / len) : Vec3(Vec3::Zero());
  } else {
    h = edge_crossing(*g.field, v, a, f0, f1, g.iso);
  }
  if (h.normal.squaredNorm() == 0.0) h.normal = dir;
  return h;
}

void block_origin(const Grid& g, std::int64_t b, std::int64_t origin[3]) {
  origin[0] = (b % g.blocks[0]) * kB;
  origin[1] = ((b / g.blocks[0]) % g.blocks[1]) * kB;
  origin[2] = (b / (g.blocks[0] * g.blocks[1])) * kB;
}

// Phase 1: whether the block straddles iso; its cells' sign configurations and asymptotic face
// decisions.
// Whether stored samples of the block (local 0 .. kB) lie on both sides of iso, read in place.
bool dense_block_straddles(const Grid& g, const std::int64_t origin[3]) {
  bool any_in = false, any_out = false;
  std::int64_t rlo[3], rhi[3];
  for (int a = 0; a < 3; ++a) {
    // Extended samples 0 and n + 1 are the virtual outside layer.
    if (origin[a] == 0 || origin[a] + kB >= g.n[a] + 1) any_out = true;
    rlo[a] = std::max<std::int64_t>(origin[a] - 1, 0);
    rhi[a] = std::min<std::int64_t>(origin[a] + kB - 1, g.n[a] - 1);
    if (rlo[a] > rhi[a]) return false;
  }
  const float iso = static_cast<float>(g.iso);
  const bool exact_iso = static_cast<double>(iso) == g.iso;
  for (std::int64_t k = rlo[2]; k <= rhi[2]; ++k)
    for (std::int64_t j = rlo[1]; j <= rhi[1]; ++j) {
      const float* row = g.dense + (rlo[0] + g.n[0] * (j + g.n[1] * k));
      const std::int64_t len = rhi[0] - rlo[0] + 1;
      bool in = false, out = false;
      if (exact_iso) {
        for (std::int64_t i = 0; i < len; ++i) {
          in |= row[i] >= iso;
          out |= !(row[i] >= iso);
        }
      } else {
        for (std::int64_t i = 0; i < len; ++i) {
          in |= is_inside(row[i], g.iso);
          out |= !is_inside(row[i], g.iso);
        }
      }
      any_in |= in;
      any_out |= out;
      if (any_in && any_out) return true;
    }
  return false;
}

void classify_block(const Grid& g, std::int64_t b, Scratch& s, BlockData& out) {
  std::int64_t origin[3];
  block_origin(g, b, origin);
  if (g.dense != nullptr) {
    if (!dense_block_straddles(g, origin)) return;
    load_samples(g, origin, 0, kB, s);
  } else {
    load_samples(g, origin, 0, kB, s);
    bool any_in = false, any_out = false;
    for (int k = 0; k <= kB && !(any_in && any_out); ++k)
      for (int j = 0; j <= kB; ++j) {
        const float* row = &s.samples[static_cast<size_t>(buf_index(0, j, k))];
        for (int i = 0; i <= kB; ++i) {
          if (is_inside(row[i], g.iso)) {
            any_in = true;
          } else {
            any_out = true;
          }
        }
      }
    if (!(any_in && any_out)) return;
  }
  out.active = true;
  if (g.dense == nullptr) out.samples = s.samples;
  out.config.assign(kCells, 0);
  out.ambiguous.assign(kCells, 0);
  out.decisions.assign(kCells, 0);
  const float* samples = s.samples.data();
  for (int k = 0; k < kB; ++k)
    for (int j = 0; j < kB; ++j)
      for (int i = 0; i < kB; ++i) {
        const float* c0 = samples + buf_index(i, j, k);
        const int config = cell_config(c0, g.iso);
        if (config == 0 || config == 255) continue;
        const int cell = i + kB * (j + kB * k);
        int decisions = 0, ambiguous = 0;
        float value[8];
        for (int c = 0; c < 8; ++c) value[c] = c0[kCornerOffset[c]];
        face_decisions(value, config, g.iso, &decisions, &ambiguous);
        out.config[static_cast<size_t>(cell)] = static_cast<std::uint8_t>(config);
        out.ambiguous[static_cast<size_t>(cell)] = static_cast<std::uint8_t>(ambiguous);
        out.decisions[static_cast<size_t>(cell)] = static_cast<std::uint8_t>(decisions);
        for (int a = 0; a < 3; ++a)
          if ((ambiguous >> (2 * a + 1)) & 1) out.faces.push_back(4u * cell + a);
      }
}

// Phase 2: the manifold correction of the face decisions. A cell holds one vertex per sheet
// (cycle of face segments); when an ambiguous face's two segments belong to one sheet on both of
// its sides, the two cells' vertices would share an edge of four quads. Deciding that face the
// other way separates the segments on both sides (on each side, the corners that were connected
// around the face can then not be: the cube's other five faces form a disc). A flip changes only
// the two cells of the face, so the faces of those cells are checked again, until none is bad.
// A cell is (block, local cell index); an ambiguous face is named by its lower cell and axis.
struct FixCell {
  std::int64_t block;
  int cell;
};
struct FixFace {
  std::int64_t block;
  int cell;  // the lower cell, local index in its block
  int axis;
};

// Store: where the cells' data live; it provides config(c), ambiguous(c) and a reference
// decisions(c) for every surface cell c. The work list holds every ambiguous face once (upper
// faces of the cells, in block order, then cell order, then axis); the result depends on that
// order only, so both contouring paths pass the same order.
template <class Store>
class FaceFixer {
 public:
  FaceFixer(const Grid& g, Store& store) : g_(g), store_(store) {}

  struct Result {
    std::int64_t ambiguous = 0, flipped = 0, unresolved = 0;
  };

  Result run(std::vector<FixFace> work) {
    Result r;
    r.ambiguous = static_cast<std::int64_t>(work.size());
    std::vector<int> initial;
    initial.reserve(work.size());
    for (const FixFace& f : work) initial.push_back(decision(f));
    const std::vector<FixFace> all = work;
    const size_t cap = 16 * work.size() + 64;
    for (size_t next = 0; next < work.size() && next < cap; ++next) {
      const FixFace f = work[next];
      if (!bad(f)) continue;
      flip(f);
      push_faces_of(lower(f), work);
      push_faces_of(upper(f), work);
    }
    for (size_t i = 0; i < all.size(); ++i) {
      r.flipped += decision(all[i]) != initial[i];
      r.unresolved += bad(all[i]);
    }
    return r;
  }

 private:
  FixCell neighbour(const FixCell& c, int axis, int delta) const {
    std::int64_t origin[3];
    block_origin(g_, c.block, origin);
    std::int64_t x[3] = {origin[0] + c.cell % kB, origin[1] + (c.cell / kB) % kB,
                         origin[2] + c.cell / (kB * kB)};
    x[axis] += delta;
    const std::int64_t b = x[0] / kB + g_.blocks[0] * (x[1] / kB + g_.blocks[1] * (x[2] / kB));
    return {b, static_cast<int>(x[0] % kB + kB * ((x[1] % kB) + kB * (x[2] % kB)))};
  }
  FixCell lower(const FixFace& f) const { return {f.block, f.cell}; }
  FixCell upper(const FixFace& f) const { return neighbour(lower(f), f.axis, 1); }
  bool joins(const FixCell& c, int face) const {
    const int decisions = store_.decisions(c) & store_.ambiguous(c);
    return (topology().get(store_.config(c), decisions).joined_faces >> face) & 1;
  }
  bool bad(const FixFace& f) const {
    return joins(lower(f), 2 * f.axis + 1) && joins(upper(f), 2 * f.axis);
  }
  int decision(const FixFace& f) const {
    return (store_.decisions(lower(f)) >> (2 * f.axis + 1)) & 1;
  }
  void flip(const FixFace& f) {
    store_.decisions(lower(f)) ^= static_cast<std::uint8_t>(1 << (2 * f.axis + 1));
    store_.decisions(upper(f)) ^= static_cast<std::uint8_t>(1 << (2 * f.axis));
  }
  void push_faces_of(const FixCell& c, std::vector<FixFace>& work) const {
    const int ambiguous = store_.ambiguous(c);
    for (int face = 0; face < 6; ++face) {
      if (!((ambiguous >> face) & 1)) continue;
      const int axis = face / 2;
      const FixCell lo = face % 2 ? c : neighbour(c, axis, -1);
      work.push_back({lo.block, lo.cell, axis});
    }
  }

  const Grid& g_;
  Store& store_;
};

// The block path's cell data, for the fixer.
struct BlockStore {
  std::vector<BlockData>& blocks;
  BlockData& data(const FixCell& c) const { return blocks[static_cast<size_t>(c.block)]; }
  int config(const FixCell& c) const { return data(c).config[static_cast<size_t>(c.cell)]; }
  int ambiguous(const FixCell& c) const { return data(c).ambiguous[static_cast<size_t>(c.cell)]; }
  std::uint8_t& decisions(const FixCell& c) const {
    return data(c).decisions[static_cast<size_t>(c.cell)];
  }
};

void cell_vertices(const Grid& g, const std::int64_t origin[3], Scratch& s, BlockData& out);

// Phase 3: Hermite data and one QEF vertex per sheet of every surface cell.
void block_vertices(const Grid& g, std::int64_t b, Scratch& s, BlockData& out) {
  std::int64_t origin[3];
  block_origin(g, b, origin);
  if (g.dense != nullptr) {
    load_samples(g, origin, 0, kB, s);
  } else {
    s.samples = out.samples;
  }
  cell_vertices(g, origin, s, out);
}

// The vertices of the block at `origin` from its samples (local 0 .. kB in s.samples) and cell
// records (out.config, ambiguous, decisions): out.first_vertex, components, points, mass.
void cell_vertices(const Grid& g, const std::int64_t origin[3], Scratch& s, BlockData& out) {
  ++s.block_stamp;
  out.first_vertex.assign(kCells, -1);
  out.components.assign(kCells, 0);
  const TopologyTable& topo = topology();
  const float* samples = s.samples.data();
  for (int k = 0; k < kB; ++k)
    for (int j = 0; j < kB; ++j)
      for (int i = 0; i < kB; ++i) {
        const int cell = i + kB * (j + kB * k);
        const int config = out.config[static_cast<size_t>(cell)];
        if (config == 0) continue;  // (255 is never stored)
        const int decisions =
            out.decisions[static_cast<size_t>(cell)] & out.ambiguous[static_cast<size_t>(cell)];
        const CellTopology& t = topo.get(config, decisions);
        out.first_vertex[static_cast<size_t>(cell)] = static_cast<std::int32_t>(out.points.size());
        out.components[static_cast<size_t>(cell)] = t.edge_component;
        ++out.surface_cells;
        out.multi_sheet_cells += t.components > 1;
        // Stored fields: the mass point of the sheet's crossings. Computed fields: the QEF of
        // the exact normals (sharp features), where it is trustworthy (below).
        const bool use_qef = g.dense == nullptr;
        Qef qef[4];
        Vec3 sum[4] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
        int count[4] = {0, 0, 0, 0};
        for (int e = 0; e < 12; ++e) {
          const int a = e / 4, lc = edge_lower_corner(e);
          const int c1 = lc | (1 << a);
          if (((config >> lc) & 1) == ((config >> c1) & 1)) continue;
          const int si = i + corner_bit(lc, 0), sj = j + corner_bit(lc, 1),
                    sk = k + corner_bit(lc, 2);
          const int comp = edge_component(t.edge_component, e);
          if (!use_qef) {
            const int idx = buf_index(si, sj, sk);
            sum[comp] += crossing_point(g, origin, samples[idx], samples[idx + kAxisStride[a]], si,
                                        sj, sk, a);
            ++count[comp];
            continue;
          }
          const size_t slot = static_cast<size_t>(a * kL * kL * kL + buf_index(si, sj, sk));
          if (s.stamp[slot] != s.block_stamp) {
            s.crossing[slot] = compute_crossing(g, origin, samples, si, sj, sk, a);
            s.stamp[slot] = s.block_stamp;
          }
          const HermiteSample& h = s.crossing[slot];
          qef[comp].add(h.point, h.normal);
        }
        const Vec3 lo(static_cast<double>(origin[0] + i - 1) + tol::kDcCellMargin,
                      static_cast<double>(origin[1] + j - 1) + tol::kDcCellMargin,
                      static_cast<double>(origin[2] + k - 1) + tol::kDcCellMargin);
        const Vec3 hi = lo + Vec3::Constant(1.0 - 2.0 * tol::kDcCellMargin);
        for (int c = 0; c < t.components; ++c) {
          if (!use_qef) {
            const Vec3 m = (sum[c] / static_cast<double>(count[c])).cwiseMax(lo).cwiseMin(hi);
            out.points.push_back(m);
            out.mass.push_back(m);
            continue;
          }
          // The QEF minimiser is kept where the field confirms it lies on the surface (within
          // tol::kDcQefOffSurface voxels, to first order) and the cell holds one sheet; else the
          // mass point. Minimisers of inconsistent normals, and those of two sheets sharing a
          // cell, are what makes dual contouring fold and self-intersect.
          const Vec3 m = qef[c].mass_point().cwiseMax(lo).cwiseMin(hi);
          const Qef::Solution sol = qef[c].solve(lo, hi);
          bool use_mass = t.components > 1;
          if (!use_mass && (sol.x - m).squaredNorm() > 0.0) {
            const double off = std::fabs(g.field->value(sol.x) - g.iso);
            use_mass = !(off <= tol::kDcQefOffSurface * g.field->gradient(sol.x).norm());
          }
          out.qef_rejected += use_mass && t.components == 1;
          out.points.push_back(use_mass ? m : sol.x);
          out.mass.push_back(m);
        }
      }
}

// Global vertex of extended cell x for its edge `edge`.
std::int32_t cell_vertex(const Grid& g, const std::vector<BlockData>& blocks,
                         const std::int64_t x[3], int edge) {
  const std::int64_t b = x[0] / kB + g.blocks[0] * (x[1] / kB + g.blocks[1] * (x[2] / kB));
  const BlockData& d = blocks[static_cast<size_t>(b)];
  const size_t cell = static_cast<size_t>((x[0] % kB) + kB * ((x[1] % kB) + kB * (x[2] % kB)));
  return static_cast<std::int32_t>(d.offset + d.first_vertex[cell] +
                                   edge_component(d.components[cell], edge));
}

// Phase 4: one quad per sign-change edge, from the edges at the cells' corner 0.
void block_quads(const Grid& g, std::vector<BlockData>& blocks, std::int64_t b) {
  BlockData& out = blocks[static_cast<size_t>(b)];
  std::int64_t origin[3];
  block_origin(g, b, origin);
  for (int k = 0; k < kB; ++k)
    for (int j = 0; j < kB; ++j)
      for (int i = 0; i < kB; ++i) {
        const int cell = i + kB * (j + kB * k);
        const int config = out.config[static_cast<size_t>(cell)];
        if (config == 0) continue;
        const std::int64_t c[3] = {origin[0] + i, origin[1] + j, origin[2] + k};
        for (int a = 0; a < 3; ++a) {
          // The cells below this one in p and q exist: an edge in the virtual layer has no sign
          // change.
          const bool in0 = config & 1, in1 = (config >> (1 << a)) & 1;
          if (in0 == in1) continue;
          const int p = (a + 1) % 3, q = (a + 2) % 3;
          std::int32_t ids[4];
          const int du[4] = {1, 0, 0, 1}, dv[4] = {1, 1, 0, 0};
          for (int r = 0; r < 4; ++r) {
            std::int64_t x[3] = {c[0], c[1], c[2]};
            x[p] -= du[r];
            x[q] -= dv[r];
            ids[r] = cell_vertex(g, blocks, x, 4 * a + du[r] + 2 * dv[r]);
          }
          // Counter-clockwise around +a; the outward normal is +a when corner 0 is inside.
          if (in0) {
            out.quads.push_back({ids[0], ids[1], ids[2], ids[3]});
          } else {
            out.quads.push_back({ids[3], ids[2], ids[1], ids[0]});
          }
          out.quad_dir.push_back(static_cast<std::uint8_t>(2 * a + (in0 ? 0 : 1)));
        }
      }
}

// Which diagonals of quad q split it into two triangles facing the quad's outward direction
// (index space): bit 0 for a-c, bit 1 for b-d.
int facing_diagonals(const std::vector<Vec3>& pos, const std::array<std::int32_t, 4>& q,
                     std::uint8_t dir) {
  Vec3 d = Vec3::Zero();
  d[dir / 2] = (dir & 1) ? -1.0 : 1.0;
  const Vec3& a = pos[static_cast<size_t>(q[0])];
  const Vec3& b = pos[static_cast<size_t>(q[1])];
  const Vec3& c = pos[static_cast<size_t>(q[2])];
  const Vec3& e = pos[static_cast<size_t>(q[3])];
  auto facing = [&](const Vec3& x, const Vec3& y, const Vec3& z) {
    return (y - x).cross(z - x).dot(d) > 0.0;
  };
  return (facing(a, b, c) && facing(a, c, e) ? 1 : 0) |
         (facing(a, b, e) && facing(b, c, e) ? 2 : 0);
}

// The fold rounds of QEF vertices: a quad that no diagonal splits into two triangles facing its
// outward direction is a fold (QEF minimisers of noisy normals pulled apart): its vertices go
// back to their mass points, and the check is repeated while anything changed, at most
// tol::kDcFoldRounds times (which vertices go back in a round depends on the positions at its
// start only). for_each_quad(visit) calls visit(quad, direction) for every quad, in parallel if
// it likes. Returns the number of vertices moved back.
template <class ForEachQuad>
std::int64_t revert_folds(std::vector<Vec3>& pos, const std::vector<Vec3>& mass,
                          ForEachQuad&& for_each_quad) {
  std::int64_t reverted = 0;
  for (int round = 0; round < tol::kDcFoldRounds; ++round) {
    tbb::enumerable_thread_specific<std::vector<std::int32_t>> revert;
    for_each_quad([&](const std::array<std::int32_t, 4>& q, std::uint8_t dir) {
      if (facing_diagonals(pos, q, dir) != 0) return;
      std::vector<std::int32_t>& list = revert.local();
      for (std::int32_t v : q)
        if (pos[static_cast<size_t>(v)] != mass[static_cast<size_t>(v)]) list.push_back(v);
    });
    std::int64_t changed = 0;
    for (const auto& list : revert)
      for (std::int32_t v : list) {
        if (pos[static_cast<size_t>(v)] == mass[static_cast<size_t>(v)]) continue;
        pos[static_cast<size_t>(v)] = mass[static_cast<size_t>(v)];
        ++changed;
      }
    reverted += changed;
    if (changed == 0) break;
  }
  return reverted;
}

// The two triangles of quad q split along diagonal 0 (a-c) or 1 (b-d), as faces 2 out and
// 2 out + 1; mirror reverses them.
inline void write_split(const std::array<std::int32_t, 4>& q, int diagonal, bool mirror,
                        std::int64_t out, Mesh& mesh) {
  std::array<std::int32_t, 3> ta, tb;
  if (diagonal == 0) {
    ta = {q[0], q[1], q[2]};
    tb = {q[0], q[2], q[3]};
  } else {
    ta = {q[0], q[1], q[3]};
    tb = {q[1], q[2], q[3]};
  }
  if (mirror) {
    std::swap(ta[1], ta[2]);
    std::swap(tb[1], tb[2]);
  }
  mesh.tris.cells[static_cast<size_t>(2 * out)] = ta;
  mesh.tris.cells[static_cast<size_t>(2 * out + 1)] = tb;
}

// Writes face `out` of the mesh from quad q (outward direction dir, index space): the quad, or
// its two triangles split along the diagonal facing_diagonals allows (both or neither: the
// better one, measured in physical space). mirror reverses the orientation.
void write_face(const std::vector<Vec3>& pos, Mesh& mesh, const std::array<std::int32_t, 4>& q,
                std::uint8_t dir, bool quads, bool mirror, std::int64_t out) {
  if (quads) {
    mesh.quads.cells[static_cast<size_t>(out)] =
        mirror ? std::array<std::int32_t, 4>{q[3], q[2], q[1], q[0]} : q;
    return;
  }
  const int facing = facing_diagonals(pos, q, dir);
  int diagonal = 0;
  if (facing == 1 || facing == 2) {
    diagonal = facing - 1;
  } else {
    diagonal = better_diagonal(
        mesh.points[static_cast<size_t>(q[0])], mesh.points[static_cast<size_t>(q[1])],
        mesh.points[static_cast<size_t>(q[2])], mesh.points[static_cast<size_t>(q[3])]);
  }
  write_split(q, diagonal, mirror, out, mesh);
}

// ---- stored fields: the bit-mask fast path ----------------------------------------------------
// The diagonal choice (decide_pairs) is compiled twice (GCC target_clones): for AVX, where the
// same two-lane SSE2 operations take three-operand encodings (a third fewer instructions, no
// register copies), and for the baseline; the CPU picks one at load time. Only the encoding
// differs (AVX brings no fused multiply-add), so both give the same bits. (Valgrind 3.19 runs
// this clone; it rejects some AVX encodings GCC emits in the vertex pass, which is why that
// pass has no clone.)
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define OCTOMESH_AVX_CLONES __attribute__((target_clones("avx", "default")))
#else
#define OCTOMESH_AVX_CLONES
#endif

// The same surface as the block path above, vertex for vertex and face for face in the same order
// (tests compare the two exactly), with the work reduced to what the surface needs:
// 1. one streaming pass turns every sample into an inside bit (x-rows of 64-bit words over the
//    extended grid, the virtual outside layer included as zero bits);
// 2. per block of 8^3 cells, the surface cells (corners on both sides) and the sign-change edges
//    at the cells' corner 0 (one quad each) come from a few word operations on those rows, so a
//    block the surface does not cross costs 64 row look-ups and is never read again;
// 3. surface cells get flat records (sign configuration, ambiguous faces, asymptotic decisions)
//    at offsets from prefix sums over the blocks; only cells with an ambiguous face read their
//    corner values for the decider, and only those faces go through the manifold fixpoint;
// 4. vertices (mass points of the crossings; one-sheet cells inside the image in SSE2 lanes
//    straight from the samples) and faces are written straight into the mesh's preallocated
//    arrays, at offsets from prefix sums, z-slab of blocks by z-slab and within a slab by rows
//    of blocks, a row's faces right after its vertices; a surface cell's first vertex and edge
//    components go into a dense ring over the current slab and the top layer of the previous
//    one (SlabRing), where the face pass reads the four cells of each quad directly: no maps,
//    no per-block allocation, no whole-mesh index-space copy of the vertices;
// 5. the quads whose split both or neither diagonal's facing test leaves open are decided two
//    at a time in SSE2 lanes (contour/quad_diagonal.h), as better_diagonal would: a filter with
//    a proven error bound decides almost all of them without the exact cotangents.

// Smallest float t with t >= iso: for a float v, v >= t exactly when double(v) >= iso, so the
// float comparison gives is_inside (NaN is outside in both).
float inside_threshold(double iso) {
  float t = static_cast<float>(iso);
  if (static_cast<double>(t) < iso) t = std::nextafter(t, std::numeric_limits<float>::infinity());
  return t;
}

inline int popcount64(std::uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0Full;
  return static_cast<int>((x * 0x0101010101010101ull) >> 56);
}

inline int lowest_bit(std::uint64_t x) { return __builtin_ctzll(x); }

// Inside bits of the extended grid: row (j', k') holds bit i' for extended sample (i', j', k');
// bits beyond the image (the virtual layer and the blocks' overhang) are zero.
struct SignBits {
  std::int64_t words = 0;   // per row, with one spare word for 9-bit windows
  std::int64_t rows_y = 0;  // rows per z layer
  std::int64_t rows_z = 0;
  std::unique_ptr<std::uint64_t[]> bits;
  const std::uint64_t* row(std::int64_t j, std::int64_t k) const {
    return bits.get() + (j + rows_y * k) * words;
  }
};

// Bits i' = x0 .. x0 + 8 of a row (x0 a multiple of 8).
inline std::uint32_t window9(const std::uint64_t* row, std::int64_t x0) {
  const std::int64_t w = x0 >> 6;
  const int shift = static_cast<int>(x0 & 63);
  std::uint64_t v = row[w] >> shift;
  if (shift > 55) v |= row[w + 1] << (64 - shift);
  return static_cast<std::uint32_t>(v & 0x1FFu);
}

// Sets bit s + 1 of out (zeroed) for every sample v[s] >= t.
void fill_row_bits(const float* v, std::int64_t n, float t, std::uint64_t* out) {
  std::int64_t s = 0;
#if defined(__SSE2__)
  const __m128 tt = _mm_set1_ps(t);
  // Bit i: v[s + i] >= t (NaN: clear), for 16 samples: four compares packed to bytes.
  auto bits16 = [&](std::int64_t at) {
    const __m128i c0 = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(v + at), tt));
    const __m128i c1 = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(v + at + 4), tt));
    const __m128i c2 = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(v + at + 8), tt));
    const __m128i c3 = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(v + at + 12), tt));
    const __m128i bytes = _mm_packs_epi16(_mm_packs_epi32(c0, c1), _mm_packs_epi32(c2, c3));
    return static_cast<std::uint64_t>(static_cast<std::uint32_t>(_mm_movemask_epi8(bytes)));
  };
  // 64 samples a word: sample s lands on bit s + 1, so word s / 64 gets w << 1 and the next
  // one its top bit.
  for (; s + 64 <= n; s += 64) {
    const std::uint64_t w =
        bits16(s) | bits16(s + 16) << 16 | bits16(s + 32) << 32 | bits16(s + 48) << 48;
    out[s >> 6] |= w << 1;
    out[(s >> 6) + 1] |= w >> 63;
  }
  for (; s + 16 <= n; s += 16) {
    const std::uint64_t m = bits16(s);
    const std::int64_t b = s + 1;
    const int shift = static_cast<int>(b & 63);
    out[b >> 6] |= m << shift;
    if (shift > 48) out[(b >> 6) + 1] |= m >> (64 - shift);
  }
#endif
  for (; s < n; ++s)
    if (v[s] >= t) out[(s + 1) >> 6] |= std::uint64_t{1} << ((s + 1) & 63);
}

SignBits sign_bits(const Grid& g) {
  SignBits sb;
  sb.words = (kB * g.blocks[0] + 2 + 63) / 64 + 1;
  sb.rows_y = kB * g.blocks[1] + 1;
  sb.rows_z = kB * g.blocks[2] + 1;
  sb.bits.reset(new std::uint64_t[static_cast<size_t>(sb.words * sb.rows_y * sb.rows_z)]);
  const float t = inside_threshold(g.iso);
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, sb.rows_z, 1),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
                      for (std::int64_t k = r.begin(); k != r.end(); ++k)
                        for (std::int64_t j = 0; j < sb.rows_y; ++j) {
                          std::uint64_t* out = sb.bits.get() + (j + sb.rows_y * k) * sb.words;
                          std::fill(out, out + sb.words, std::uint64_t{0});
                          if (j < 1 || j > g.n[1] || k < 1 || k > g.n[2]) continue;
                          fill_row_bits(g.dense + g.n[0] * ((j - 1) + g.n[1] * (k - 1)), g.n[0], t,
                                        out);
                        }
                    });
  return sb;
}

// What the fast path keeps per block (every block: about 140 bytes).
struct BlockMask {
  std::uint64_t surface[kB] = {};  // word k, bit i + 8 j: cell (i, j, k) is a surface cell
  std::int32_t below[kB] = {};     // surface cells of the words before k
  std::int32_t surface_count = 0, quad_count = 0, upper_ambiguous = 0;
  std::int32_t vertex_count = 0, multi_sheet = 0;
  std::int64_t first_surface = 0, first_quad = 0, first_vertex = 0;
};

// Tables over the 256 sign configurations.
struct ConfigTable {
  std::uint8_t ambiguous[256];  // faces with diagonal signs
  std::uint16_t crossing[256];  // sign-change edges (bit e)
  std::uint8_t crossing_count[256];
  ConfigTable() {
    for (int config = 0; config < 256; ++config) {
      ambiguous[config] = 0;
      for (int f = 0; f < 6; ++f) {
        const FaceLayout fl = face_layout(f);
        const int i0 = (config >> fl.corner[0]) & 1, i1 = (config >> fl.corner[1]) & 1;
        const int i2 = (config >> fl.corner[2]) & 1, i3 = (config >> fl.corner[3]) & 1;
        if (i0 == i2 && i1 == i3 && i0 != i1)
          ambiguous[config] |= static_cast<std::uint8_t>(1 << f);
      }
      crossing[config] = 0;
      for (int e = 0; e < 12; ++e) {
        const int c0 = edge_lower_corner(e), c1 = c0 | (1 << (e / 4));
        if (((config >> c0) & 1) != ((config >> c1) & 1))
          crossing[config] |= static_cast<std::uint16_t>(1 << e);
      }
      crossing_count[config] = static_cast<std::uint8_t>(popcount64(crossing[config]));
    }
  }
};

const ConfigTable& config_table() {
  static const ConfigTable table;
  return table;
}

// The 4 rows of cell row (j, k) of a block at extended origin o: bits o[0] .. o[0] + 8 of the
// sample rows (j, k), (j + 1, k), (j, k + 1), (j + 1, k + 1).
struct CellRow {
  std::uint32_t a, b, c, d;
};

inline CellRow cell_row(const SignBits& sb, const std::int64_t o[3], int j, int k) {
  const std::int64_t y = o[1] + j, z = o[2] + k;
  return {window9(sb.row(y, z), o[0]), window9(sb.row(y + 1, z), o[0]),
          window9(sb.row(y, z + 1), o[0]), window9(sb.row(y + 1, z + 1), o[0])};
}

inline int row_config(const CellRow& r, int i) {
  return static_cast<int>(((r.a >> i) & 3u) | ((r.b >> i) & 3u) << 2 | ((r.c >> i) & 3u) << 4 |
                          ((r.d >> i) & 3u) << 6);
}

// The flat records of the surface cells, indexed by BlockMask::first_surface + rank.
struct SurfaceCells {
  std::unique_ptr<std::uint8_t[]> config, ambiguous, decisions;
};

// What the face pass needs of the cells of the z-slab of blocks it works on and of the top z
// layer of the slab below (a quad's cells lie at most one layer down): per cell of those 9 z
// layers (dense, layer z at z mod 9: any 9 consecutive layers get distinct slots), the first
// vertex and the edge -> component bits (set for surface cells only), and per slab the vertices'
// index-space positions (slab z's at pos[z & 1], vertex id minus the slab's first).
struct SlabRing {
  struct Cell {
    std::int32_t first_vertex;
    std::uint32_t components;
  };
  static constexpr int kLayers = kB + 1;
  std::int64_t nx = 0, ny = 0;  // cells per row, rows per layer
  std::unique_ptr<Cell[]> cells;  // pad + kLayers * nx * ny entries
  std::int64_t pad = 0;           // entries before layer 0 (rows at x - 1, y - 1 of layer 0)
  std::vector<Vec3> pos[2];
  std::vector<std::int64_t> slab_first;  // first vertex of every slab, and the total at the end

  SlabRing(const Grid& g, const std::vector<BlockMask>& masks)
      : nx(kB * g.blocks[0]), ny(kB * g.blocks[1]), pad(nx + 1) {
    cells.reset(new Cell[static_cast<size_t>(pad + kLayers * nx * ny)]);
    const std::int64_t per_slab = g.blocks[0] * g.blocks[1];
    slab_first.assign(static_cast<size_t>(g.blocks[2]) + 1, 0);
    std::int64_t most = 0;
    for (std::int64_t z = 0; z < g.blocks[2]; ++z) {
      std::int64_t n = 0;
      for (std::int64_t b = z * per_slab; b < (z + 1) * per_slab; ++b)
        n += masks[static_cast<size_t>(b)].vertex_count;
      slab_first[static_cast<size_t>(z) + 1] = slab_first[static_cast<size_t>(z)] + n;
      most = std::max(most, n);
    }
    pos[0].resize(static_cast<size_t>(most));
    pos[1].resize(static_cast<size_t>(most));
  }
  // Entry index of the cell at extended x = 0 of row (y, z).
  std::int64_t row(std::int64_t y, std::int64_t z) const {
    return pad + nx * (y + ny * (z % kLayers));
  }
  // Index-space positions of the vertices of z layer z, and the vertex id that is their 0.
  Vec3* layer_pos(std::int64_t z, std::int64_t* first) {
    const std::int64_t slab = z / kB;
    *first = slab_first[static_cast<size_t>(slab)];
    return pos[slab & 1].data();
  }
};

struct DenseContext {
  const Grid& g;
  const SignBits& bits;
  std::vector<BlockMask>& masks;
  SurfaceCells& cells;
  // The samples of image z layers z0 and up (x fastest, whole layers): the stored grid (z0 = 0),
  // or a computed field's current slab; nullptr: a computed field sampled point by point.
  const float* samples;
  std::int64_t z0;

  // The surface-cell index of extended cell x. \pre x is a surface cell.
  std::int64_t surface_index(const std::int64_t x[3]) const {
    const std::int64_t b = (x[0] >> 3) + g.blocks[0] * ((x[1] >> 3) + g.blocks[1] * (x[2] >> 3));
    const BlockMask& m = masks[static_cast<size_t>(b)];
    const int k = static_cast<int>(x[2] & 7), bit = static_cast<int>((x[0] & 7) + 8 * (x[1] & 7));
    return m.first_surface + m.below[k] +
           popcount64(m.surface[k] & ((std::uint64_t{1} << bit) - 1));
  }
  std::int64_t surface_index(const FixCell& c) const {
    const BlockMask& m = masks[static_cast<size_t>(c.block)];
    const int k = c.cell >> 6, bit = c.cell & 63;
    return m.first_surface + m.below[k] +
           popcount64(m.surface[k] & ((std::uint64_t{1} << bit) - 1));
  }
  // Fixer store interface.
  int config(const FixCell& c) const { return cells.config[static_cast<size_t>(surface_index(c))]; }
  int ambiguous(const FixCell& c) const {
    return cells.ambiguous[static_cast<size_t>(surface_index(c))];
  }
  std::uint8_t& decisions(const FixCell& c) const {
    return cells.decisions[static_cast<size_t>(surface_index(c))];
  }
  // Value of extended sample (x, y, z): NaN outside the image.
  float value(std::int64_t x, std::int64_t y, std::int64_t z) const {
    if (x < 1 || y < 1 || z < 1 || x > g.n[0] || y > g.n[1] || z > g.n[2]) return g.nan;
    if (samples == nullptr) return g.field->sample(x - 1, y - 1, z - 1);
    return samples[(x - 1) + g.n[0] * ((y - 1) + g.n[1] * (z - 1 - z0))];
  }
  // The 8 corner values of extended cell (x, y, z), corner b at (b & 1, b >> 1 & 1, b >> 2 & 1).
  void corner_values(std::int64_t x, std::int64_t y, std::int64_t z, float v[8]) const {
    if (samples != nullptr && x >= 1 && y >= 1 && z >= 1 && x < g.n[0] && y < g.n[1] &&
        z < g.n[2]) {
      const float* p = samples + (x - 1) + g.n[0] * ((y - 1) + g.n[1] * (z - 1 - z0));
      const std::int64_t sy = g.n[0], sz = g.n[0] * g.n[1];
      v[0] = p[0];
      v[1] = p[1];
      v[2] = p[sy];
      v[3] = p[sy + 1];
      v[4] = p[sz];
      v[5] = p[sz + 1];
      v[6] = p[sz + sy];
      v[7] = p[sz + sy + 1];
      return;
    }
    for (int b = 0; b < 8; ++b) v[b] = value(x + (b & 1), y + ((b >> 1) & 1), z + ((b >> 2) & 1));
  }
};

// Per-byte population counts of x (each byte of the result counts that byte's bits).
inline std::uint64_t byte_popcounts(std::uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  return (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0Full;
}

// Pass 2: surface cells and corner-0 sign-change edges of the row of blocks (by, bz), every
// block of the row at once: cell row (j, k) of all blocks is a few operations per 64 cells.
void dense_block_row_masks(const Grid& g, const SignBits& sb, std::int64_t by, std::int64_t bz,
                           std::vector<BlockMask>& masks) {
  BlockMask* m = masks.data() + g.blocks[0] * (by + g.blocks[1] * bz);
  const std::int64_t words = sb.words - 1;  // the last one is spare (zero)
  for (int k = 0; k < kB; ++k)
    for (int j = 0; j < kB; ++j) {
      const std::int64_t y = kB * by + j, z = kB * bz + k;
      const std::uint64_t *ra = sb.row(y, z), *rb = sb.row(y + 1, z), *rc = sb.row(y, z + 1),
                          *rd = sb.row(y + 1, z + 1);
      for (std::int64_t w = 0; w < words; ++w) {
        const std::uint64_t any = ra[w] | rb[w] | rc[w] | rd[w],
                            all = ra[w] & rb[w] & rc[w] & rd[w];
        const std::uint64_t any_next = ra[w + 1] | rb[w + 1] | rc[w + 1] | rd[w + 1];
        const std::uint64_t all_next = ra[w + 1] & rb[w + 1] & rc[w + 1] & rd[w + 1];
        // Bit i: cell i has a corner inside (any of samples i, i + 1) and one outside.
        const std::uint64_t surface =
            (any | any >> 1 | any_next << 63) & ~(all & (all >> 1 | all_next << 63));
        if (surface == 0) continue;
        const std::uint64_t a_next = ra[w] >> 1 | ra[w + 1] << 63;
        const std::uint64_t quads = byte_popcounts(ra[w] ^ a_next) + byte_popcounts(ra[w] ^ rb[w]) +
                                    byte_popcounts(ra[w] ^ rc[w]);
        // The blocks whose byte has a surface cell (a corner-0 sign-change edge makes its cell
        // a surface cell, so the other bytes have no quads either; bytes past the last block
        // are zero).
        for (std::uint64_t left = surface; left != 0;) {
          const int q = lowest_bit(left) & ~7;
          left &= ~(std::uint64_t{0xFF} << q);
          BlockMask& mb = m[8 * w + q / 8];
          mb.surface[k] |= ((surface >> q) & 0xFFu) << (8 * j);
          mb.quad_count += static_cast<std::int32_t>((quads >> q) & 0xFFu);
        }
      }
    }
  for (std::int64_t bx = 0; bx < g.blocks[0]; ++bx)
    for (int k = 0; k < kB; ++k) {
      m[bx].below[k] = m[bx].surface_count;
      m[bx].surface_count += popcount64(m[bx].surface[k]);
    }
}

// Pass 3: the records of block b's surface cells: configuration, ambiguous faces, asymptotic
// decisions.
void dense_block_records(const DenseContext& ctx, std::int64_t b) {
  BlockMask& m = ctx.masks[static_cast<size_t>(b)];
  const ConfigTable& table = config_table();
  std::int64_t o[3];
  block_origin(ctx.g, b, o);
  std::int64_t idx = m.first_surface;
  for (int k = 0; k < kB; ++k) {
    if (m.surface[k] == 0) continue;
    for (int j = 0; j < kB; ++j) {
      std::uint32_t s = static_cast<std::uint32_t>(m.surface[k] >> (8 * j)) & 0xFFu;
      if (s == 0) continue;
      const CellRow r = cell_row(ctx.bits, o, j, k);
      for (; s != 0; s &= s - 1, ++idx) {
        const int i = lowest_bit(s);
        const int config = row_config(r, i);
        const int ambiguous = table.ambiguous[config];
        int decisions = 0;
        if (ambiguous != 0) {
          float v[8];
          ctx.corner_values(o[0] + i, o[1] + j, o[2] + k, v);
          int check = 0;
          face_decisions(v, config, ctx.g.iso, &decisions, &check);
          m.upper_ambiguous +=
              ((ambiguous >> 1) & 1) + ((ambiguous >> 3) & 1) + ((ambiguous >> 5) & 1);
        }
        ctx.cells.config[static_cast<size_t>(idx)] = static_cast<std::uint8_t>(config);
        ctx.cells.ambiguous[static_cast<size_t>(idx)] = static_cast<std::uint8_t>(ambiguous);
        ctx.cells.decisions[static_cast<size_t>(idx)] = static_cast<std::uint8_t>(decisions);
      }
    }
  }
}

// The fixer's work list: the ambiguous upper faces, in block order, then cell order, then axis.
std::vector<FixFace> dense_ambiguous_faces(const DenseContext& ctx) {
  std::vector<FixFace> work;
  for (std::int64_t b = 0; b < static_cast<std::int64_t>(ctx.masks.size()); ++b) {
    const BlockMask& m = ctx.masks[static_cast<size_t>(b)];
    if (m.upper_ambiguous == 0) continue;
    std::int64_t idx = m.first_surface;
    for (int k = 0; k < kB; ++k)
      for (std::uint64_t s = m.surface[k]; s != 0; s &= s - 1, ++idx) {
        const int ambiguous = ctx.cells.ambiguous[static_cast<size_t>(idx)];
        const int cell = 64 * k + lowest_bit(s);
        for (int a = 0; a < 3; ++a)
          if ((ambiguous >> (2 * a + 1)) & 1) work.push_back({b, cell, a});
      }
  }
  return work;
}

// Pass 4: block b's vertex count (sheet components of its surface cells).
void dense_block_vertex_count(const DenseContext& ctx, std::int64_t b) {
  BlockMask& m = ctx.masks[static_cast<size_t>(b)];
  const TopologyTable& topo = topology();
  const SurfaceCells& c = ctx.cells;
  int count = 0, multi = 0;
  for (std::int64_t idx = m.first_surface; idx < m.first_surface + m.surface_count; ++idx) {
    const size_t x = static_cast<size_t>(idx);
    const int components = topo.get(c.config[x], c.decisions[x] & c.ambiguous[x]).components;
    count += components;
    multi += components > 1;
  }
  m.vertex_count = count;
  m.multi_sheet = multi;
}

// The index-space point `index` in physical coordinates: GridGeometry::to_physical's expression,
// inlined here (the same Eigen expression, so the same operations and the same bits).
inline Vec3 to_physical_inline(const GridGeometry& geo, const Vec3& index) {
  return geo.origin + geo.direction * geo.spacing.cwiseProduct(index);
}

#if defined(__SSE2__)
// What the one-sheet vertex kernel needs of the grid: per cube edge the offsets of its two end
// samples from the cell's corner 0 in the stored samples, the coordinate it runs along (lane
// masks: (x, y) and z) and its lower corner's offset from corner 0; the isovalue; and, when the
// direction matrix is diagonal, index -> physical as origin + d .* (spacing .* q).
struct VertexKernel {
  struct Edge {
    __m128d along01, along2;    // all ones in the lane of the edge's axis
    __m128d offset01, offset2;  // the lower corner's offset from corner 0
    std::int64_t lower, upper;  // sample offsets of the edge's ends from corner 0
  };
  Edge edge[12];
  __m128d iso;
  bool diagonal = false;
  __m128d origin01, origin2, direction01, direction2, spacing01, spacing2;

  VertexKernel(const Grid& g, const GridGeometry& geo) {
    const std::int64_t corner_offset[8] = {0,
                                           1,
                                           g.n[0],
                                           g.n[0] + 1,
                                           g.n[0] * g.n[1],
                                           g.n[0] * g.n[1] + 1,
                                           g.n[0] * g.n[1] + g.n[0],
                                           g.n[0] * g.n[1] + g.n[0] + 1};
    const __m128d ones = _mm_castsi128_pd(_mm_set1_epi32(-1)), zero = _mm_setzero_pd();
    for (int e = 0; e < 12; ++e) {
      const int a = e / 4, lc = edge_lower_corner(e);
      Edge& x = edge[e];
      x.along01 = a == 0 ? _mm_move_sd(zero, ones) : a == 1 ? _mm_move_sd(ones, zero) : zero;
      x.along2 = a == 2 ? _mm_move_sd(zero, ones) : zero;
      x.offset01 = _mm_set_pd(corner_bit(lc, 1), corner_bit(lc, 0));
      x.offset2 = _mm_set_sd(corner_bit(lc, 2));
      x.lower = corner_offset[lc];
      x.upper = corner_offset[lc | (1 << a)];
    }
    iso = _mm_set_sd(g.iso);
    const Mat3& d = geo.direction;
    diagonal = d(0, 1) == 0.0 && d(0, 2) == 0.0 && d(1, 0) == 0.0 && d(1, 2) == 0.0 &&
               d(2, 0) == 0.0 && d(2, 1) == 0.0;
    origin01 = _mm_set_pd(geo.origin[1], geo.origin[0]);
    origin2 = _mm_set_sd(geo.origin[2]);
    direction01 = _mm_set_pd(d(1, 1), d(0, 0));
    direction2 = _mm_set_sd(d(2, 2));
    spacing01 = _mm_set_pd(geo.spacing[1], geo.spacing[0]);
    spacing2 = _mm_set_sd(geo.spacing[2]);
  }
};

// The vertex of a one-sheet cell inside the image (c0: its corner 0 in the stored samples,
// `crossing` its sign-change edges, `count` how many, base the image index of corner 0): the
// mean of its crossings clamped into the cell, written to *index (index space) and *physical.
// The same operations as the general loop in dense_block_vertices, lane by lane in the same
// order, so the same bits: every crossing's point is (base + corner offset) + t along the edge's
// axis and + 0.0 across it (exact: those sums are integers, never -0.0); t = linear_crossing
// (max with 0 sends NaN to 0, min with 1; a -0.0 that becomes +0.0 adds the same), an edge from
// a NaN (outside) sample gets t = 1 (its inside end), one to a NaN sample t = 0 from the NaN
// quotient. The physical point: to_physical's expression, or for a diagonal direction
// origin + d .* (spacing .* q), which is what the matrix product gives there (the products
// with the zero entries add +-0 to nonzero terms: q is never 0, it is clamped off the integers).
inline void write_single_sheet_vertex(const VertexKernel& kernel, const GridGeometry& geo,
                                      const float* c0, unsigned crossing, int count,
                                      const double base[3], Vec3* index, Vec3* physical) {
  const __m128d b01 = _mm_set_pd(base[1], base[0]), b2 = _mm_set_sd(base[2]);
  const __m128d zero = _mm_setzero_pd(), one = _mm_set_sd(1.0);
  __m128d s01 = _mm_setzero_pd(), s2 = _mm_setzero_pd();
  for (unsigned edges = crossing; edges != 0; edges &= edges - 1) {
    const VertexKernel::Edge& e = kernel.edge[lowest_bit(edges)];
    const __m128d f0 = _mm_cvtss_sd(zero, _mm_load_ss(c0 + e.lower));
    const __m128d f1 = _mm_cvtss_sd(zero, _mm_load_ss(c0 + e.upper));
    __m128d t = _mm_div_sd(_mm_sub_sd(kernel.iso, f0), _mm_sub_sd(f1, f0));
    t = _mm_min_sd(_mm_max_sd(t, zero), one);
    const __m128d nan0 = _mm_cmpunord_sd(f0, f0);
    t = _mm_or_pd(_mm_and_pd(nan0, one), _mm_andnot_pd(nan0, t));
    t = _mm_unpacklo_pd(t, t);
    s01 = _mm_add_pd(s01, _mm_add_pd(_mm_add_pd(b01, e.offset01), _mm_and_pd(t, e.along01)));
    s2 = _mm_add_sd(s2, _mm_add_sd(_mm_add_sd(b2, e.offset2), _mm_and_pd(t, e.along2)));
  }
  const __m128d n = _mm_set1_pd(static_cast<double>(count)),
                margin = _mm_set1_pd(tol::kDcCellMargin),
                width = _mm_set1_pd(1.0 - 2.0 * tol::kDcCellMargin);
  const __m128d lo01 = _mm_add_pd(b01, margin), lo2 = _mm_add_sd(b2, margin);
  const __m128d q01 = _mm_min_pd(_mm_max_pd(_mm_div_pd(s01, n), lo01), _mm_add_pd(lo01, width));
  const __m128d q2 = _mm_min_sd(_mm_max_sd(_mm_div_sd(s2, n), lo2), _mm_add_sd(lo2, width));
  _mm_storeu_pd(&(*index)[0], q01);
  _mm_store_sd(&(*index)[2], q2);
  if (kernel.diagonal) {
    _mm_storeu_pd(&(*physical)[0],
                  _mm_add_pd(kernel.origin01,
                             _mm_mul_pd(kernel.direction01, _mm_mul_pd(kernel.spacing01, q01))));
    _mm_store_sd(&(*physical)[2],
                 _mm_add_sd(kernel.origin2,
                            _mm_mul_sd(kernel.direction2, _mm_mul_sd(kernel.spacing2, q2))));
  } else {
    *physical = to_physical_inline(geo, *index);
  }
}
#else
struct VertexKernel {
  VertexKernel(const Grid&, const GridGeometry&) {}
};
#endif

// Pass 5: block b's vertices: the mass point of each sheet's crossings, in index coordinates
// (the ring's slab positions) and physical ones (points); the cells' first vertex and edge
// components in the ring.
void dense_block_vertices(const DenseContext& ctx, const GridGeometry& geo,
                          const VertexKernel& kernel, std::int64_t b, SlabRing& ring,
                          std::vector<Vec3>& points) {
  const BlockMask& m = ctx.masks[static_cast<size_t>(b)];
  const TopologyTable& topo = topology();
  const ConfigTable& table = config_table();
  const Grid& g = ctx.g;
  const SurfaceCells& cells = ctx.cells;
  std::int64_t o[3];
  block_origin(g, b, o);
  std::int64_t slab_first = 0;
  Vec3* pos = ring.layer_pos(o[2], &slab_first);
  std::int64_t idx = m.first_surface, vertex = m.first_vertex;
  for (int k = 0; k < kB; ++k) {
    SlabRing::Cell* layer = ring.cells.get() + ring.row(o[1], o[2] + k) + o[0];
    for (std::uint64_t s = m.surface[k]; s != 0; s &= s - 1, ++idx) {
      const int bit = lowest_bit(s);
      const int i = bit & 7, j = bit >> 3;
      const size_t x = static_cast<size_t>(idx);
      const int config = cells.config[x];
      const CellTopology& t = topo.get(config, cells.decisions[x] & cells.ambiguous[x]);
      layer[i + ring.nx * j] = {static_cast<std::int32_t>(vertex), t.edge_component};
      const std::int64_t cx = o[0] + i, cy = o[1] + j, cz = o[2] + k;
      // Image index of the cell's corner 0.
      const double base[3] = {static_cast<double>(cx - 1), static_cast<double>(cy - 1),
                              static_cast<double>(cz - 1)};
      const unsigned crossing = table.crossing[config];
#if defined(__SSE2__)
      if (t.components == 1 && cx >= 1 && cy >= 1 && cz >= 1 && cx < g.n[0] && cy < g.n[1] &&
          cz < g.n[2]) {
        // One sheet, all corners in the image (almost every cell).
        write_single_sheet_vertex(kernel, geo,
                                  ctx.samples + (cx - 1) +
                                      g.n[0] * ((cy - 1) + g.n[1] * (cz - 1 - ctx.z0)),
                                  crossing, table.crossing_count[config], base,
                                  pos + (vertex - slab_first), &points[static_cast<size_t>(vertex)]);
        ++vertex;
        continue;
      }
#endif
      float v[8];
      ctx.corner_values(cx, cy, cz, v);
      // Edges in order 0 .. 11, axis by axis, so the coordinate that moves is known statically;
      // f(e, p) gets each crossing: its edge and its point p (index coordinates).
      auto for_each_crossing = [&](auto&& f) {
        auto axis_crossings = [&](auto axis) {
          constexpr int a = decltype(axis)::value;
          for (unsigned edges = (crossing >> (4 * a)) & 15u; edges != 0; edges &= edges - 1) {
            const int e = 4 * a + lowest_bit(edges);
            const int lc = edge_lower_corner(e), c1 = lc | (1 << a);
            const double f0 = v[lc], f1 = v[c1];
            double p[3] = {base[0] + corner_bit(lc, 0), base[1] + corner_bit(lc, 1),
                           base[2] + corner_bit(lc, 2)};
            if (std::isnan(f0) || std::isnan(f1)) {
              if (!is_inside(f0, g.iso)) p[a] += 1.0;
            } else {
              p[a] += linear_crossing(f0, f1, g.iso);
            }
            f(e, p);
          }
        };
        axis_crossings(std::integral_constant<int, 0>{});
        axis_crossings(std::integral_constant<int, 1>{});
        axis_crossings(std::integral_constant<int, 2>{});
      };
      // The vertex of a sheet: the mean of its crossings, clamped into the cell.
      auto write_vertex = [&](const double sum[3], int count) {
        const double n = static_cast<double>(count);
        auto clamped = [&](int a) {
          const double lo = base[a] + tol::kDcCellMargin;
          const double hi = lo + (1.0 - 2.0 * tol::kDcCellMargin);
          return std::min(std::max(sum[a] / n, lo), hi);
        };
        const Vec3 q(clamped(0), clamped(1), clamped(2));
        pos[static_cast<size_t>(vertex - slab_first)] = q;
        points[static_cast<size_t>(vertex)] = to_physical_inline(geo, q);
        ++vertex;
      };
      if (t.components == 1) {
        // One sheet (almost every cell): the sums stay in registers.
        double sum[3] = {0.0, 0.0, 0.0};
        int count = 0;
        for_each_crossing([&](int, const double p[3]) {
          sum[0] += p[0];
          sum[1] += p[1];
          sum[2] += p[2];
          ++count;
        });
        write_vertex(sum, count);
        continue;
      }
      double sum[4][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
      int count[4] = {0, 0, 0, 0};
      for_each_crossing([&](int e, const double p[3]) {
        const int comp = edge_component(t.edge_component, e);
        sum[comp][0] += p[0];
        sum[comp][1] += p[1];
        sum[comp][2] += p[2];
        ++count[comp];
      });
      for (int c = 0; c < t.components; ++c) write_vertex(sum[c], count[c]);
    }
  }
}

// Whether triangle (x, y, z) of index-space points faces along +axis (sign > 0) or -axis: the
// axis component of (y - x) x (z - x), times the sign, is positive.
template <int axis>
inline bool faces_along(const Vec3& x, const Vec3& y, const Vec3& z, bool negative) {
  constexpr int p = (axis + 1) % 3, q = (axis + 2) % 3;
  const double u_p = y[p] - x[p], u_q = y[q] - x[q], v_p = z[p] - x[p], v_q = z[q] - x[q];
  const double c = u_p * v_q - u_q * v_p;
  return negative ? c < 0.0 : c > 0.0;
}

#if defined(__SSE2__)
// The filtered choice (quad_diagonal::choose_filtered) of quads 2 p and 2 p + 1 in the two SSE2
// lanes, for p < pairs: bits[p] bit l for lane l's diagonal, open[p] bit l where the lane is
// unsure.
OCTOMESH_AVX_CLONES
void decide_pairs(const std::array<std::int32_t, 4>* quads, int pairs, const Vec3* points,
                  std::uint8_t* bits, std::uint8_t* open) {
  using quad_diagonal::v3;
  for (int p = 0; p < pairs; ++p) {
    const std::array<std::int32_t, 4>&q = quads[2 * p], &r = quads[2 * p + 1];
    quad_diagonal::M2 unsure;
    bits[p] = static_cast<std::uint8_t>(quad_diagonal::lane_bits(quad_diagonal::choose_filtered(
        v3(points[q[0]], points[r[0]]), v3(points[q[1]], points[r[1]]),
        v3(points[q[2]], points[r[2]]), v3(points[q[3]], points[r[3]]), &unsure)));
    open[p] = static_cast<std::uint8_t>(quad_diagonal::lane_bits(unsure));
  }
}
#endif

// Quads whose split is left to better_diagonal (both diagonals or neither face outward),
// decided two at a time in the lanes of quad_diagonal::choose_filtered (better_diagonal's choice
// where rounding cannot change it; better_diagonal itself in the few lanes it leaves open) and
// written at their offsets.
class PendingQuads {
 public:
  void push(const std::array<std::int32_t, 4>& q, std::int64_t out, const Vec3* points,
            bool mirror, Mesh& mesh) {
    quad_[size_] = q;
    out_[size_] = out;
    if (++size_ == kSize) flush(points, mirror, mesh);
  }
  void flush(const Vec3* points, bool mirror, Mesh& mesh) {
    int i = 0;
#if defined(__SSE2__)
    std::uint8_t bits[kSize / 2], open[kSize / 2];
    const int pairs = size_ / 2;
    decide_pairs(quad_, pairs, points, bits, open);
    for (int pair = 0; pair < pairs; ++pair, i += 2) {
      const std::array<std::int32_t, 4>&q = quad_[i], &r = quad_[i + 1];
      int b = bits[pair];
      if (open[pair] != 0) {
        // Rounding could decide (near ties, slivers): the exact choice for those lanes.
        if (open[pair] & 1)
          b = (b & 2) | better_diagonal(points[q[0]], points[q[1]], points[q[2]], points[q[3]]);
        if (open[pair] & 2)
          b = (b & 1) | better_diagonal(points[r[0]], points[r[1]], points[r[2]], points[r[3]]) << 1;
      }
      write_split(q, b & 1, mirror, out_[i], mesh);
      write_split(r, (b >> 1) & 1, mirror, out_[i + 1], mesh);
    }
#endif
    for (; i < size_; ++i) {
      const std::array<std::int32_t, 4>& q = quad_[i];
      write_split(q, better_diagonal(points[q[0]], points[q[1]], points[q[2]], points[q[3]]),
                  mirror, out_[i], mesh);
    }
    size_ = 0;
  }

 private:
  static constexpr int kSize = 32;
  std::array<std::int32_t, 4> quad_[kSize];
  std::int64_t out_[kSize];
  int size_ = 0;
};

// Where emit_quad finds a quad's cells and their vertices' index-space positions.
struct QuadFrame {
  const SlabRing::Cell* cells;
  const Vec3* pos_here;
  std::int64_t first_here;
  const Vec3* pos_below;
  std::int64_t first_below;
};

// The face of the sign-change edge of axis a whose four cells are ring entries e0 .. e3 (cell n
// at -du along p, -dv along q: its vertex for edge 4 a + du + 2 dv; below_n: in the z layer
// below): counter-clockwise around +a when its corner 0 is inside (in0), else the other way.
// Written as quad `out`, or split: along the one diagonal whose two triangles face the quad's
// outward direction (index space, as facing_diagonals), else left to `pending` (better_diagonal
// in physical space). Quads: dirs (when not null) gets the quad's direction, as block_quads'.
template <int a, bool in0, bool below0, bool below1, bool below2, bool below3>
inline void emit_quad(const QuadFrame& f, std::int64_t e0, std::int64_t e1, std::int64_t e2,
                      std::int64_t e3, bool quads, bool mirror, std::int64_t out,
                      const Vec3* points, PendingQuads& pending, Mesh& mesh, std::uint8_t* dirs) {
  auto vertex = [&](std::int64_t entry, int edge) {
    const SlabRing::Cell& c = f.cells[entry];
    return c.first_vertex + edge_component(c.components, edge);
  };
  const std::int32_t v0 = vertex(e0, 4 * a + 3), v1 = vertex(e1, 4 * a + 2),
                     v2 = vertex(e2, 4 * a), v3 = vertex(e3, 4 * a + 1);
  auto position = [&](std::int32_t id, bool below) {
    return below ? f.pos_below + (id - f.first_below) : f.pos_here + (id - f.first_here);
  };
  const std::array<std::int32_t, 4> ids =
      in0 ? std::array<std::int32_t, 4>{v0, v1, v2, v3} : std::array<std::int32_t, 4>{v3, v2, v1, v0};
  if (quads) {
    mesh.quads.cells[static_cast<size_t>(out)] =
        mirror ? std::array<std::int32_t, 4>{ids[3], ids[2], ids[1], ids[0]} : ids;
    if (dirs != nullptr) dirs[out] = static_cast<std::uint8_t>(2 * a + (in0 ? 0 : 1));
    return;
  }
  const Vec3 *p0 = position(v0, below0), *p1 = position(v1, below1), *p2 = position(v2, below2),
             *p3 = position(v3, below3);
  const Vec3& x0 = in0 ? *p0 : *p3;
  const Vec3& x1 = in0 ? *p1 : *p2;
  const Vec3& x2 = in0 ? *p2 : *p1;
  const Vec3& x3 = in0 ? *p3 : *p0;
  // The diagonals whose two triangles face the quad's outward direction (index space), as
  // facing_diagonals; both or neither: the better one in physical space.
  constexpr bool neg = !in0;
  const bool f0 = faces_along<a>(x0, x1, x2, neg) && faces_along<a>(x0, x2, x3, neg);
  const bool f1 = faces_along<a>(x0, x1, x3, neg) && faces_along<a>(x1, x2, x3, neg);
  if (f0 != f1) {
    write_split(ids, f1 ? 1 : 0, mirror, out, mesh);
    return;
  }
  pending.push(ids, out, points, mirror, mesh);
}

// Pass 6: block b's faces: one quad per sign-change edge at a surface cell's corner 0, split
// along its better diagonal unless quads are asked for; written at the block's offset. The four
// cells around an edge are read from the ring: rows (y, z), (y - 1, z), (y, z - 1) and
// (y - 1, z - 1) at x and x - 1 (an edge on the virtual layer never changes sign, so the
// neighbours below the grid are never read).
void dense_block_faces(const DenseContext& ctx, std::int64_t b, SlabRing& ring, bool quads,
                       bool mirror, Mesh& mesh, std::uint8_t* dirs = nullptr) {
  const BlockMask& m = ctx.masks[static_cast<size_t>(b)];
  std::int64_t o[3];
  block_origin(ctx.g, b, o);
  std::int64_t out = m.first_quad;
  const SlabRing::Cell* cells = ring.cells.get();
  const Vec3* points = mesh.points.data();
  PendingQuads pending;
  for (int k = 0; k < kB; ++k) {
    if (m.surface[k] == 0) continue;
    const std::int64_t z = o[2] + k;
    std::int64_t first_here = 0, first_below = 0;
    const Vec3* pos_here = ring.layer_pos(z, &first_here);
    const Vec3* pos_below = z > 0 ? ring.layer_pos(z - 1, &first_below) : pos_here;
    for (int j = 0; j < kB; ++j) {
      if (((m.surface[k] >> (8 * j)) & 0xFFu) == 0) continue;
      const CellRow r = cell_row(ctx.bits, o, j, k);
      const std::uint32_t edge[3] = {(r.a ^ r.a >> 1) & 0xFFu, (r.a ^ r.b) & 0xFFu,
                                     (r.a ^ r.c) & 0xFFu};
      const std::int64_t y = o[1] + j;
      // Rows: here (y, z), y - 1, z - 1, both. (Row y - 1 of y = 0 and layer z - 1 of z = 0
      // are only formed, never read.)
      const std::int64_t here = ring.row(y, z) + o[0], ym = here - ring.nx;
      const std::int64_t zm = (z > 0 ? ring.row(y, z - 1) : ring.row(y, z)) + o[0];
      const std::int64_t yzm = zm - ring.nx;
      for (std::uint32_t any = edge[0] | edge[1] | edge[2]; any != 0; any &= any - 1) {
        const int i = lowest_bit(any);
        const bool in0 = (r.a >> i) & 1u;
        auto emit = [&](auto axis, auto below0, auto below1, auto below2, auto below3,
                        std::int64_t c0, std::int64_t c1, std::int64_t c2, std::int64_t c3) {
          const QuadFrame frame{cells, pos_here, first_here, pos_below, first_below};
          if (in0) {
            emit_quad<decltype(axis)::value, true, decltype(below0)::value,
                      decltype(below1)::value, decltype(below2)::value,
                      decltype(below3)::value>(frame, c0 + i, c1 + i, c2 + i, c3 + i, quads,
                                               mirror, out++, points, pending, mesh, dirs);
          } else {
            emit_quad<decltype(axis)::value, false, decltype(below0)::value,
                      decltype(below1)::value, decltype(below2)::value,
                      decltype(below3)::value>(frame, c0 + i, c1 + i, c2 + i, c3 + i, quads,
                                               mirror, out++, points, pending, mesh, dirs);
          }
        };
        using T = std::true_type;
        using F = std::false_type;
        // Axis 0 (p = y, q = z): (y-1, z-1), (z-1), here, (y-1).
        if ((edge[0] >> i) & 1u) emit(std::integral_constant<int, 0>{}, T{}, T{}, F{}, F{}, yzm, zm, here, ym);
        // Axis 1 (p = z, q = x): (z-1, x-1), (x-1), here, (z-1).
        if ((edge[1] >> i) & 1u)
          emit(std::integral_constant<int, 1>{}, T{}, F{}, F{}, T{}, zm - 1, here - 1, here, zm);
        // Axis 2 (p = x, q = y): (x-1, y-1), (y-1), here, (x-1).
        if ((edge[2] >> i) & 1u)
          emit(std::integral_constant<int, 2>{}, F{}, F{}, F{}, F{}, ym - 1, ym, here, here - 1);
      }
    }
  }
  pending.flush(points, mirror, mesh);
}

}  // namespace

int better_diagonal(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  using quad_diagonal::v3;
  return quad_diagonal::choose(v3(a), v3(b), v3(c), v3(d)) ? 1 : 0;
}

namespace {

void check_input(const GridGeometry& geo, const SurfaceOptions& options) {
  if (!std::isfinite(options.iso)) {
    std::ostringstream msg;
    msg << "--iso: " << options.iso << " is not a finite number";
    throw InputError(msg.str());
  }
  for (int a = 0; a < 3; ++a)
    if (geo.dims[static_cast<size_t>(a)] < 2) {
      std::ostringstream msg;
      msg << "surface extraction: the grid has " << geo.dims[0] << "x" << geo.dims[1] << "x"
          << geo.dims[2] << " samples; at least 2 per axis are needed";
      throw InputError(msg.str());
    }
}

Grid make_grid(const GridField& field, double iso) {
  Grid g;
  g.field = &field;
  g.dense = field.dense();
  g.iso = iso;
  for (int a = 0; a < 3; ++a) {
    g.n[a] = field.geometry().dims[static_cast<size_t>(a)];
    g.blocks[a] = (g.n[a] + 1 + kB - 1) / kB;  // extended cells 0 .. n
  }
  return g;
}

void throw_if_unusable(std::int64_t total_vertices, std::int64_t unresolved, double iso) {
  if (total_vertices == 0) {
    std::ostringstream msg;
    msg << "surface extraction: the isovalue " << iso
        << " is above every sample: nothing is inside";
    throw MeshingError(msg.str());
  }
  if (unresolved > 0) {
    std::ostringstream msg;
    msg << "surface extraction: " << unresolved
        << " ambiguous faces could not be decided manifold (iso " << iso << ")";
    throw MeshingError(msg.str());
  }
  if (total_vertices > std::numeric_limits<std::int32_t>::max()) {
    throw MeshingError("surface extraction: more than 2^31 vertices; use --adaptive");
  }
}

// ---- computed fields on the fast path ---------------------------------------------------------
// A computed field has no stored samples: the fast path samples it twice, both times in parallel
// and a few layers at a time, never the whole grid: once z layer by z layer into the inside bits
// (sampled_sign_bits), then slab by slab (the kB + 1 layers a z-slab of blocks reads, into one
// buffer that the next slab reuses) for the vertices. The records of cells with an ambiguous face
// read their corner values from the field itself (DenseContext with samples == nullptr).

// Samples of image z layers [z0, z1) of a computed field into buf (whole layers, x fastest), in
// parallel by bands of rows (the field's sample_block: tables per band for separable shapes).
void sample_layers(const Grid& g, std::int64_t z0, std::int64_t z1, std::vector<float>& buf) {
  constexpr std::int64_t kBand = 32;
  const std::int64_t layer = g.n[0] * g.n[1], bands = (g.n[1] + kBand - 1) / kBand;
  buf.resize(static_cast<size_t>((z1 - z0) * layer));
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, (z1 - z0) * bands, 1),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
                      for (std::int64_t t = r.begin(); t != r.end(); ++t) {
                        const std::int64_t z = z0 + t / bands, j0 = (t % bands) * kBand;
                        const std::int64_t jn = std::min(kBand, g.n[1] - j0);
                        g.field->sample_block(Index3{0, j0, z}, Index3{g.n[0], jn, 1},
                                              buf.data() + (z - z0) * layer + j0 * g.n[0]);
                      }
                    });
}

// sign_bits for a computed field: each band of rows of each z layer sampled into a scratch row
// buffer and turned into bits there.
SignBits sampled_sign_bits(const Grid& g) {
  constexpr std::int64_t kBand = 32;
  SignBits sb;
  sb.words = (kB * g.blocks[0] + 2 + 63) / 64 + 1;
  sb.rows_y = kB * g.blocks[1] + 1;
  sb.rows_z = kB * g.blocks[2] + 1;
  sb.bits.reset(new std::uint64_t[static_cast<size_t>(sb.words * sb.rows_y * sb.rows_z)]());
  const float t = inside_threshold(g.iso);
  const std::int64_t bands = (g.n[1] + kBand - 1) / kBand;
  tbb::enumerable_thread_specific<std::vector<float>> scratch;
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, g.n[2] * bands, 1),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
                      std::vector<float>& buf = scratch.local();
                      buf.resize(static_cast<size_t>(kBand * g.n[0]));
                      for (std::int64_t task = r.begin(); task != r.end(); ++task) {
                        const std::int64_t z = task / bands, j0 = (task % bands) * kBand;
                        const std::int64_t jn = std::min(kBand, g.n[1] - j0);
                        g.field->sample_block(Index3{0, j0, z}, Index3{g.n[0], jn, 1},
                                              buf.data());
                        for (std::int64_t j = 0; j < jn; ++j)
                          fill_row_bits(buf.data() + j * g.n[0], g.n[0], t,
                                        sb.bits.get() + (j0 + j + 1 + sb.rows_y * (z + 1)) * sb.words);
                      }
                    });
  return sb;
}

// The QEF vertices of active block b of a computed field (gs: the grid with the block's slab
// sampled): the block path's cell_vertices on the fast path's records, so the same vertices;
// written at the block's first vertex into pos (QEF or mass point, index space) and mass, and
// the cells' first vertex and edge components into the ring.
void qef_block_vertices(const DenseContext& ctx, const Grid& gs, std::int64_t b, Scratch& s,
                        BlockData& d, SlabRing& ring, std::vector<Vec3>& pos,
                        std::vector<Vec3>& mass) {
  const BlockMask& m = ctx.masks[static_cast<size_t>(b)];
  d.config.assign(kCells, 0);
  d.ambiguous.assign(kCells, 0);
  d.decisions.assign(kCells, 0);
  d.points.clear();
  d.mass.clear();
  d.surface_cells = d.multi_sheet_cells = d.qef_rejected = 0;
  std::int64_t idx = m.first_surface;
  for (int k = 0; k < kB; ++k)
    for (std::uint64_t bits = m.surface[k]; bits != 0; bits &= bits - 1, ++idx) {
      const size_t cell = static_cast<size_t>(64 * k + lowest_bit(bits));
      d.config[cell] = ctx.cells.config[static_cast<size_t>(idx)];
      d.ambiguous[cell] = ctx.cells.ambiguous[static_cast<size_t>(idx)];
      d.decisions[cell] = ctx.cells.decisions[static_cast<size_t>(idx)];
    }
  std::int64_t o[3];
  block_origin(gs, b, o);
  load_samples(gs, o, 0, kB, s);
  cell_vertices(gs, o, s, d);
  if (static_cast<std::int64_t>(d.points.size()) != m.vertex_count) {
    throw MeshingError("surface extraction: internal error: vertex counts of a block disagree");
  }
  std::copy(d.points.begin(), d.points.end(), pos.begin() + m.first_vertex);
  std::copy(d.mass.begin(), d.mass.end(), mass.begin() + m.first_vertex);
  for (int k = 0; k < kB; ++k) {
    SlabRing::Cell* layer = ring.cells.get() + ring.row(o[1], o[2] + k) + o[0];
    for (std::uint64_t bits = m.surface[k]; bits != 0; bits &= bits - 1) {
      const int bit = lowest_bit(bits);
      const size_t cell = static_cast<size_t>(64 * k + bit);
      layer[(bit & 7) + ring.nx * (bit >> 3)] = {
          static_cast<std::int32_t>(m.first_vertex + d.first_vertex[cell]), d.components[cell]};
    }
  }
}

// The bit-mask fast path (see "stored fields: the bit-mask fast path" above). Stored fields are
// read in place. Computed fields are sampled by layers and slabs (above); their vertices are the
// mass points of the crossings (options.qef_vertices off: the very code and the same mesh as
// for the sampled volume) or, by default, the block path's QEF vertices with its fold rounds
// (the quads are collected first, at the same offsets, then folds reverted, then split): the
// block path's mesh, bit for bit.
Mesh dense_dual_contour(const GridField& field, const SurfaceOptions& options,
                        SurfaceStats* stats) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const GridGeometry& geo = field.geometry();
  const Grid g = make_grid(field, options.iso);
  const bool computed = g.dense == nullptr;
  const bool qef = computed && options.qef_vertices;
  const std::int64_t nblocks = g.blocks[0] * g.blocks[1] * g.blocks[2];
  progress_set_total(static_cast<std::uint64_t>(2 * nblocks));
  const SignBits bits = computed ? sampled_sign_bits(g) : sign_bits(g);
  std::vector<BlockMask> masks(static_cast<size_t>(nblocks));
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, g.blocks[1] * g.blocks[2], 1),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
                      for (std::int64_t row = r.begin(); row != r.end(); ++row)
                        dense_block_row_masks(g, bits, row % g.blocks[1], row / g.blocks[1], masks);
                      progress_advance(static_cast<std::uint64_t>(r.size() * g.blocks[0]));
                    });
  std::vector<std::int64_t> active;
  std::int64_t nsurface = 0, nquads = 0;
  for (std::int64_t b = 0; b < nblocks; ++b) {
    BlockMask& m = masks[static_cast<size_t>(b)];
    m.first_surface = nsurface;
    m.first_quad = nquads;
    nsurface += m.surface_count;
    nquads += m.quad_count;
    if (m.surface_count > 0) active.push_back(b);
  }
  SurfaceCells cells;
  const size_t ns = static_cast<size_t>(nsurface);
  cells.config.reset(new std::uint8_t[ns]);
  cells.ambiguous.reset(new std::uint8_t[ns]);
  cells.decisions.reset(new std::uint8_t[ns]);
  const DenseContext ctx{g, bits, masks, cells, g.dense, 0};
  auto for_active = [&](auto&& body) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, active.size(), 4),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t i = r.begin(); i != r.end(); ++i) body(active[i]);
                      });
  };
  // The face array (zero-filled by its vector, one thread) meanwhile the cells are classified
  // (the QEF path sizes it once its quads are known).
  Mesh mesh;
  FaceFixer<const DenseContext>::Result faces;
  tbb::parallel_invoke(
      [&] {
        if (qef) return;
        if (options.quads) {
          mesh.quads.cells.resize(static_cast<size_t>(nquads));
        } else {
          mesh.tris.cells.resize(static_cast<size_t>(2 * nquads));
        }
      },
      [&] {
        for_active([&](std::int64_t b) { dense_block_records(ctx, b); });
        faces = FaceFixer<const DenseContext>(g, ctx).run(dense_ambiguous_faces(ctx));
        for_active([&](std::int64_t b) { dense_block_vertex_count(ctx, b); });
      });
  SurfaceStats st;
  st.blocks = nblocks;
  st.active_blocks = static_cast<std::int64_t>(active.size());
  st.surface_cells = nsurface;
  st.ambiguous_faces = faces.ambiguous;
  st.flipped_faces = faces.flipped;
  std::int64_t total_vertices = 0;
  for (std::int64_t b : active) {
    BlockMask& m = masks[static_cast<size_t>(b)];
    m.first_vertex = total_vertices;
    total_vertices += m.vertex_count;
    st.multi_sheet_cells += m.multi_sheet;
  }
  throw_if_unusable(total_vertices, faces.unresolved, options.iso);
  mesh.points.resize(static_cast<size_t>(total_vertices));
  SlabRing ring(g, masks);
  const VertexKernel kernel(g, geo);
  // A direction matrix with negative determinant mirrors index space: reverse every face.
  const bool mirror = geo.direction.determinant() < 0.0;
  // Vertices and faces slab by slab (a z layer of blocks): a slab's faces use the vertices of
  // that slab and of the top layer of the one below, kept in the ring. Within a slab, by rows
  // of blocks (same y): a row's faces need the vertices of that row and of the row before, so a
  // task over rows r0 .. r1 - 1 writes their vertices and then the faces of rows r0 + 1 ..
  // r1 - 1 while the ring entries and points it reads are still in cache; the faces of each
  // task's first row follow once every task is done. (Offsets and vertex ids come from the
  // prefix sums, so the mesh does not depend on how the rows are split.)
  // seconds_faces: the time the threads spend writing faces, summed over the threads.
  std::atomic<std::int64_t> face_nanoseconds{0};
  const size_t threads = static_cast<size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));
  const std::int64_t per_slab = g.blocks[0] * g.blocks[1];
  std::vector<size_t> rows;          // first active index of every row of the slab, and its end
  std::vector<std::uint8_t> deferred;  // per row: its faces wait for the second pass
  // A computed field's slab samples; the QEF path's index-space positions, mass points, quads.
  std::vector<float> slab;
  std::vector<Vec3> pos, mass;
  Mesh quad_mesh;
  std::vector<std::uint8_t> quad_dir;
  tbb::enumerable_thread_specific<Scratch> scratch;
  tbb::enumerable_thread_specific<BlockData> block_data;
  std::atomic<std::int64_t> qef_rejected{0};
  if (qef) {
    pos.resize(static_cast<size_t>(total_vertices));
    mass.resize(static_cast<size_t>(total_vertices));
    quad_mesh.quads.cells.resize(static_cast<size_t>(nquads));
    quad_dir.resize(static_cast<size_t>(nquads));
  }
  const DenseContext* slab_ctx = &ctx;
  auto faces_of_row = [&](size_t r) {
    const auto f0 = Clock::now();
    for (size_t i = rows[r]; i != rows[r + 1]; ++i)
      dense_block_faces(*slab_ctx, active[i], ring, options.quads, mirror, mesh);
    face_nanoseconds += std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - f0)
                            .count();
  };
  for (size_t begin = 0; begin < active.size();) {
    size_t end = begin;
    while (end < active.size() && active[end] / per_slab == active[begin] / per_slab) ++end;
    // A computed field: the image layers this slab's cells have corners on.
    std::unique_ptr<DenseContext> sampled;
    Grid gs = g;
    if (computed) {
      const std::int64_t oz = (active[begin] / per_slab) * kB;
      const std::int64_t z0 = std::max<std::int64_t>(oz - 1, 0);
      const std::int64_t z1 = std::min<std::int64_t>(oz + kB, g.n[2]);
      sample_layers(g, z0, z1, slab);
      sampled.reset(new DenseContext{g, bits, masks, cells, slab.data(), z0});
      slab_ctx = sampled.get();
      gs.slab = slab.data();
      gs.slab_z = z0;
      gs.slab_layers = z1 - z0;
    }
    if (qef) {
      tbb::parallel_for(tbb::blocked_range<size_t>(begin, end, 1),
                        [&](const tbb::blocked_range<size_t>& r) {
                          BlockData& d = block_data.local();
                          std::int64_t rejected = 0;
                          for (size_t i = r.begin(); i != r.end(); ++i) {
                            qef_block_vertices(*slab_ctx, gs, active[i], scratch.local(), d, ring,
                                               pos, mass);
                            rejected += d.qef_rejected;
                          }
                          qef_rejected += rejected;
                        });
      tbb::parallel_for(tbb::blocked_range<size_t>(begin, end, 1),
                        [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t i = r.begin(); i != r.end(); ++i)
                            dense_block_faces(*slab_ctx, active[i], ring, true, false, quad_mesh,
                                              quad_dir.data());
                        });
      begin = end;
      continue;
    }
    rows.clear();
    for (size_t i = begin; i < end; ++i)
      if (i == begin || active[i] / g.blocks[0] != active[i - 1] / g.blocks[0]) rows.push_back(i);
    rows.push_back(end);
    const size_t nrows = rows.size() - 1;
    deferred.assign(nrows, 0);
    // Ranges of about nrows / (4 threads) rows: few deferred rows, enough pieces to balance.
    const size_t grain = std::max<size_t>(1, nrows / (4 * threads));
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nrows, grain),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t i = rows[r.begin()]; i != rows[r.end()]; ++i)
                          dense_block_vertices(*slab_ctx, geo, kernel, active[i], ring,
                                               mesh.points);
                        deferred[r.begin()] = 1;
                        for (size_t row = r.begin() + 1; row != r.end(); ++row) faces_of_row(row);
                      },
                      tbb::simple_partitioner());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nrows, 1),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t row = r.begin(); row != r.end(); ++row)
                          if (deferred[row]) faces_of_row(row);
                      });
    begin = end;
  }
  slab_ctx = &ctx;
  std::vector<float>().swap(slab);
  double seconds_faces = 1e-9 * static_cast<double>(face_nanoseconds.load());
  if (qef) {
    // The block path's fold rounds (revert_folds), over the collected quads.
    st.mass_point_vertices = qef_rejected.load();
    const auto& quads = quad_mesh.quads.cells;
    st.reverted_vertices += revert_folds(pos, mass, [&](auto&& visit) {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, quads.size(), 4096),
                        [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t i = r.begin(); i != r.end(); ++i)
                            visit(quads[i], quad_dir[i]);
                        });
    });
    std::vector<Vec3>().swap(mass);
    const auto f0 = Clock::now();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, pos.size(), 4096),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t v = r.begin(); v != r.end(); ++v)
                          mesh.points[v] = geo.to_physical(pos[v]);
                      });
    if (options.quads) {
      mesh.quads.cells.resize(static_cast<size_t>(nquads));
    } else {
      mesh.tris.cells.resize(static_cast<size_t>(2 * nquads));
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, quads.size(), 4096),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t i = r.begin(); i != r.end(); ++i)
                          write_face(pos, mesh, quads[i], quad_dir[i], options.quads, mirror,
                                     static_cast<std::int64_t>(i));
                      });
    seconds_faces = std::chrono::duration<double>(Clock::now() - f0).count();
  }
  progress_advance(static_cast<std::uint64_t>(nblocks));
  const auto t2 = Clock::now();
  if (stats != nullptr) {
    st.crossings = nquads;
    st.vertices = total_vertices;
    st.quads = options.quads ? nquads : 0;
    st.triangles = options.quads ? 0 : 2 * nquads;
    st.seconds_faces = seconds_faces;
    st.seconds_vertices = std::chrono::duration<double>(t2 - t0).count() - seconds_faces;
    st.seconds_assembly = 0.0;  // faces are written into the mesh in place
    st.seconds_total = std::chrono::duration<double>(t2 - t0).count();
    *stats = st;
  }
  return mesh;
}

}  // namespace

Mesh uniform_dual_contour(const GridField& field, const SurfaceOptions& options,
                          SurfaceStats* stats) {
  check_input(field.geometry(), options);
  return dense_dual_contour(field, options, stats);
}

Mesh uniform_dual_contour_blocks(const GridField& field, const SurfaceOptions& options,
                                 SurfaceStats* stats) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const GridGeometry& geo = field.geometry();
  check_input(geo, options);
  const Grid g = make_grid(field, options.iso);
  const std::int64_t nblocks = g.blocks[0] * g.blocks[1] * g.blocks[2];
  std::vector<BlockData> blocks(static_cast<size_t>(nblocks));
  progress_set_total(static_cast<std::uint64_t>(2 * nblocks));  // two passes over the blocks
  auto for_blocks = [&](auto&& body) {
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1),
                      [&](const tbb::blocked_range<std::int64_t>& r) {
                        for (std::int64_t b = r.begin(); b != r.end(); ++b) body(b);
                        progress_advance(static_cast<std::uint64_t>(r.size()));
                      });
  };
  tbb::enumerable_thread_specific<Scratch> scratch;
  for_blocks([&](std::int64_t b) {
    classify_block(g, b, scratch.local(), blocks[static_cast<size_t>(b)]);
  });
  std::vector<FixFace> work;
  for (std::int64_t b = 0; b < nblocks; ++b)
    for (std::uint32_t f : blocks[static_cast<size_t>(b)].faces)
      work.push_back({b, static_cast<int>(f / 4), static_cast<int>(f % 4)});
  BlockStore store{blocks};
  const auto faces = FaceFixer<BlockStore>(g, store).run(std::move(work));
  for_blocks([&](std::int64_t b) {
    BlockData& d = blocks[static_cast<size_t>(b)];
    if (d.active) block_vertices(g, b, scratch.local(), d);
  });
  SurfaceStats st;
  st.blocks = nblocks;
  st.ambiguous_faces = faces.ambiguous;
  st.flipped_faces = faces.flipped;
  std::int64_t total_vertices = 0;
  for (BlockData& d : blocks) {
    d.offset = total_vertices;
    total_vertices += static_cast<std::int64_t>(d.points.size());
    st.active_blocks += d.active;
    st.surface_cells += d.surface_cells;
    st.multi_sheet_cells += d.multi_sheet_cells;
    st.mass_point_vertices += d.qef_rejected;
  }
  throw_if_unusable(total_vertices, faces.unresolved, options.iso);
  const auto t1 = Clock::now();

  for_blocks([&](std::int64_t b) {
    if (blocks[static_cast<size_t>(b)].active) block_quads(g, blocks, b);
  });
  // Vertex positions in one array, index coordinates; the mass points beside them.
  std::vector<Vec3> pos(static_cast<size_t>(total_vertices)), mass(pos.size());
  for_blocks([&](std::int64_t b) {
    const BlockData& d = blocks[static_cast<size_t>(b)];
    std::copy(d.points.begin(), d.points.end(), pos.begin() + d.offset);
    std::copy(d.mass.begin(), d.mass.end(), mass.begin() + d.offset);
  });
  // The fold rounds (revert_folds; stored fields: every vertex is its mass point already).
  if (g.dense == nullptr) {
    st.reverted_vertices += revert_folds(pos, mass, [&](auto&& visit) {
      for_blocks([&](std::int64_t b) {
        const BlockData& d = blocks[static_cast<size_t>(b)];
        for (size_t i = 0; i < d.quads.size(); ++i) visit(d.quads[i], d.quad_dir[i]);
      });
    });
  }
  const auto t2 = Clock::now();

  Mesh mesh;
  mesh.points.resize(pos.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, pos.size(), 4096),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t v = r.begin(); v != r.end(); ++v)
                        mesh.points[v] = geo.to_physical(pos[v]);
                    });
  std::vector<std::int64_t> quad_offset(static_cast<size_t>(nblocks) + 1, 0);
  for (std::int64_t b = 0; b < nblocks; ++b)
    quad_offset[static_cast<size_t>(b) + 1] =
        quad_offset[static_cast<size_t>(b)] +
        static_cast<std::int64_t>(blocks[static_cast<size_t>(b)].quads.size());
  const std::int64_t nquads = quad_offset.back();
  // A direction matrix with negative determinant mirrors index space: reverse every face.
  const bool mirror = geo.direction.determinant() < 0.0;
  if (options.quads) {
    mesh.quads.cells.resize(static_cast<size_t>(nquads));
  } else {
    mesh.tris.cells.resize(static_cast<size_t>(2 * nquads));
  }
  for_blocks([&](std::int64_t b) {
    const BlockData& d = blocks[static_cast<size_t>(b)];
    std::int64_t out = quad_offset[static_cast<size_t>(b)];
    for (size_t i = 0; i < d.quads.size(); ++i, ++out)
      write_face(pos, mesh, d.quads[i], d.quad_dir[i], options.quads, mirror, out);
  });
  const auto t3 = Clock::now();
  if (stats != nullptr) {
    st.crossings = nquads;
    st.vertices = total_vertices;
    st.quads = options.quads ? nquads : 0;
    st.triangles = options.quads ? 0 : 2 * nquads;
    st.seconds_vertices = std::chrono::duration<double>(t1 - t0).count();
    st.seconds_faces = std::chrono::duration<double>(t2 - t1).count();
    st.seconds_assembly = std::chrono::duration<double>(t3 - t2).count();
    st.seconds_total = std::chrono::duration<double>(t3 - t0).count();
    *stats = st;
  }
  return mesh;
}

}  // namespace octomesh
