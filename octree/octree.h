// The adaptive signed octree over a GridField (seeds/003 "Adaptive Dual Contouring", Ju et al.
// 2002, Zhang-Bajaj-Sohn 2005).
//
// Octree coordinates: an integer lattice of voxel-sized cells in which grid vertex (i, j, k) sits
// at (i + 1, j + 1, k + 1). The root is the cube [0, 2^L]^3 with L = octree_voxel_level(grid), so
// every grid vertex is strictly inside it and the lattice vertices off the image (the layer at 0
// and everything beyond dims) are outside (below iso) without padding the data: a surface that
// reaches the image border is closed there.
//
// A cell is (level, index): level 0 is the root, level L the voxel cells; at level l a cell has
// size 2^(L-l) and covers [index * size, (index + 1) * size] per axis. Leaves are kept as a flat
// array of 64-bit keys sorted in Morton order (the Morton code of the cell's minimum corner at
// level L, then the level in the low 5 bits); the tree itself is a set of node keys per level (no
// pointers). Neighbours are found by key arithmetic and binary search.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <unordered_set>
#include <vector>

#include "octree/octree_options.h"
#include "volumes/grid_field.h"

namespace octomesh {

/// Grid vertex (i, j, k) sits at octree coordinates (i, j, k) + kOctreeOffset.
inline constexpr std::int64_t kOctreeOffset = 1;
/// The finest level an octree may have (3 x 19 Morton bits and 5 level bits fit in a key).
inline constexpr int kOctreeMaxLevel = 19;

/// The voxel level L: the smallest L with 2^L >= max(dims) + 1 (room for the outside layer).
/// Throws InputError when a dimension is < 2 or the grid needs more than kOctreeMaxLevel levels.
int octree_voxel_level(const GridGeometry& grid);

struct OctreeCell {
  int level = 0;
  Index3 index{0, 0, 0};  // in units of the level's cell size
};

/// A minimal edge of the leaves: an edge of some leaf that properly contains no edge of another
/// leaf. It is shared by the leaves of its ring, listed counter-clockwise seen from the +axis end
/// (positions (-u,-v), (+u,-v), (+u,+v), (-u,+v) with u = axis + 1, v = axis + 2, mod 3). With 3
/// distinct leaves, two neighbouring positions hold the same leaf.
struct MinimalEdge {
  Index3 start{0, 0, 0};                             // octree coordinates of the lower end
  int axis = 0;                                      // 0, 1, 2
  int level = 0;                                     // the edge has length 2^(L - level) voxels
  std::array<std::int32_t, 4> ring{-1, -1, -1, -1};  // leaf indices
  bool start_inside = false;
  bool end_inside = false;
  bool sign_change() const { return start_inside != end_inside; }
};

/// What the dual contouring needs of a leaf: its surface vertices (minimisers) and, for each of
/// its 12 edges (edge e has axis e / 4 and offsets (e & 1) along axis + 1 and (e >> 1 & 1) along
/// axis + 2, mod 3), the vertex that a polygon around that edge uses.
struct LeafSurface {
  std::vector<Vec3> vertices;     // index coordinates (voxels), each inside the leaf's cell
  std::vector<Vec3> mass_points;  // the mass point of each vertex's crossings (same box)
  std::vector<double> residuals;  // QEF residual at each vertex (voxels^2)
  std::array<std::int8_t, 12> edge_vertex{0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  std::uint16_t crossing_edges = 0;  // voxel leaves: bit e set when edge e is a sign change
};

/// Local numbering of a cell's faces: face f = 2 w + side is the face normal to axis w at the low
/// (side 0) or high (side 1) end. The 4 edges of face f, in the numbering of LeafSurface.
std::array<int, 4> cell_face_edges(int f);

struct OctreeStats {
  std::int64_t leaves = 0;
  std::int64_t heterogeneous_leaves = 0;  // leaves whose corners do not all share one sign
  std::int64_t cells_visited = 0;         // cells examined by the top-down refinement
  std::int64_t balance_splits = 0;        // leaves split by the 2:1 (or 2-level) balance
  std::array<std::int64_t, kOctreeMaxLevel + 1> leaves_per_level{};
  // Seconds (wall clock) of the construction's phases.
  double seconds_pyramid = 0.0;  // min/max pyramid
  double seconds_blocked = 0.0;  // stored data: cells Ju's collapse may not merge
  double seconds_refine = 0.0;   // top-down refinement
  double seconds_balance = 0.0;  // balance and the sorted leaf keys (refine() adds its share)
};

class Octree {
 public:
  /// Builds the octree of `field` at isovalue `iso` (inside: value >= iso) top-down.
  /// Stored data (field.dense()) first get, bottom-up, the cells that may be leaves at all (Ju et
  /// al. 2002, topology-safe simplification): a voxel cell with one sheet, a coarser cell whose
  /// 8 children may be, whose corners show a sign change, whose corners give one sheet and that
  /// passes Ju's sign test on its 3 x 3 x 3 lattice. Every other cell crossed by the surface is
  /// split, so the surface keeps the topology of the voxel-level one.
  /// A cell is never refined when it is homogeneous: for stored data (field.dense()) decided
  /// exactly by a min/max pyramid over 8^3 blocks; for computed fields by the seed samples
  /// (options.seed_level) and the signs of its 3 x 3 x 3 lattice of samples, so only cells near
  /// the surface are sampled. Otherwise it is
  /// refined (up to max_level) while any of these holds: level < min_level or a region of
  /// interest asks for more; stored data: a crossing of its 3 x 3 x 3 lattice lies further than
  /// options.distance_tol from its vertex's tangent plane; the chosen error (feature-sensitive,
  /// in voxels, or QEF residual, in voxels^2) or the external field's maximum over its lattice exceeds error_tol; Ju's sign test
  /// fails (the middle of an edge, face or the cube differs in sign from all of that element's
  /// corners); the surface crosses its boundary in more than one loop (two sheets; faces decided
  /// by the asymptotic decider); a child holds surface that the child's corners do not show
  /// (stored data only); it touches the outside layer. Then leaves are balanced so that face,
  /// edge and vertex neighbours differ by at most max_level_difference levels.
  /// The field must outlive the octree. Throws InputError naming the option for a bad option
  /// (max_level beyond the voxel level, a negative or non-finite error_tol, ...).
  Octree(const GridField& field, double iso, const OctreeOptions& options);

  const GridField& field() const { return *field_; }
  double iso() const { return iso_; }
  const OctreeOptions& options() const { return options_; }
  int voxel_level() const { return depth_; }
  std::int64_t root_size() const { return std::int64_t{1} << depth_; }
  const OctreeStats& stats() const { return stats_; }

  std::size_t leaf_count() const { return keys_.size(); }
  /// Leaves in Morton order; index i in [0, leaf_count()).
  std::uint64_t leaf_key(std::size_t i) const { return keys_[i]; }
  OctreeCell leaf(std::size_t i) const;
  int leaf_level(std::size_t i) const { return static_cast<int>(keys_[i] & 31u); }
  std::int64_t leaf_size(std::size_t i) const {
    return std::int64_t{1} << (depth_ - leaf_level(i));
  }
  /// Minimum corner in octree coordinates.
  Index3 leaf_origin(std::size_t i) const;

  /// Index of the leaf equal to `cell`, or -1 when that cell is not a leaf.
  std::int64_t find_leaf(const OctreeCell& cell) const;
  /// Index of the leaf containing the voxel cell whose minimum corner is `voxel` (octree
  /// coordinates), or -1 when it lies outside the root.
  std::int64_t leaf_containing(const Index3& voxel) const;
  /// For each of the 26 directions (dx, dy, dz in {-1, 0, 1}, not all 0, x fastest, the centre
  /// skipped) the finest level among the leaves that touch leaf i from that side; -1 outside the
  /// root.
  std::array<int, 26> neighbour_levels(std::size_t i) const;
  /// The leaves sharing a face, an edge or a vertex with leaf i (sorted, without duplicates).
  std::vector<std::size_t> neighbours(std::size_t i) const;

  /// The sample at a vertex in octree coordinates; -infinity off the image.
  float value(const Index3& vertex) const;
  bool inside(const Index3& vertex) const { return value(vertex) >= iso_; }
  /// True when the 8 corners of leaf i do not all share one sign.
  bool heterogeneous(std::size_t i) const;

  /// The minimal edges of the leaves, each once, in the Morton order of their owner leaf; only
  /// the sign-change ones when `sign_change_only`.
  std::vector<MinimalEdge> minimal_edges(bool sign_change_only) const;

  /// The surface vertices of leaf i: one QEF minimiser per leaf whose QEF is the merge of the
  /// QEFs of its sub-cells at level min(level + max_level_difference, L) (Hermite data of their
  /// sign-change edges); at the voxel level one per sheet of the cell (faces decided by the
  /// asymptotic decider, consistently with the neighbour across each face; several sheets keep
  /// their vertices inside their own crossings' boxes). Stored data (field.dense()) take the mass
  /// point of the crossings instead of the minimiser (the trilinear normals of image data are
  /// noisy and their minimisers fold the surface), moved onto the trilinear isosurface inside
  /// the cell: along the crossings' mean normal, then by Newton steps (voxel cells with several
  /// sheets keep the mass point). Each vertex lies
  /// inside the cell shrunk by tol::kOctreeVertexMargin of its size. A leaf without any crossing
  /// gets one vertex at its centre. Thread-safe. Voxel leaves: the faces whose bit is set in
  /// `flipped_faces` (bit f for face f, see cell_face_edges) are decided against the asymptotic
  /// decider (used to separate two sheets that would otherwise share a vertex on each side of
  /// the face).
  LeafSurface leaf_surface(std::size_t i, std::uint8_t flipped_faces = 0) const;

  /// Splits the given leaves into their 8 children (leaves at the voxel level are ignored), then
  /// restores the balance. Leaf indices change.
  void refine(const std::vector<std::size_t>& leaves);

  /// Octree coordinates -> index coordinates of the grid (voxels).
  static Vec3 to_index(const Vec3& octree_point) {
    return octree_point - Vec3::Constant(static_cast<double>(kOctreeOffset));
  }

 private:
  void build();
  void find_blocked_cells();
  bool blocked(int level, const Index3& index) const;
  void balance();
  void collect_leaves();
  void insert_with_ancestors(int level, const Index3& index);
  void ensure_node(int level, const Index3& index);
  bool has_node(int level, const Index3& index) const;
  std::uint64_t morton_key(int level, const Index3& index) const;

  const GridField* field_;
  double iso_;
  OctreeOptions options_;
  int depth_ = 0;
  Index3 dims_{0, 0, 0};
  std::vector<std::unordered_set<std::uint64_t>> nodes_;  // per level: packed index of every node
  std::vector<std::uint64_t> keys_;                       // leaves, sorted Morton keys
  // Min/max pyramid: entry level p holds the cells of level pyramid_base_ - p (stored data: exact
  // over all their vertices; computed fields: over the seed samples).
  std::vector<float> pyramid_min_, pyramid_max_;
  std::vector<std::int64_t> pyramid_offset_;  // first entry of each pyramid level
  int pyramid_base_ = -1;                     // -1: no pyramid
  // Stored data: per level, the sorted packed indices of the cells that Ju's topology-safe
  // simplification may not collapse into one leaf (see build()).
  std::vector<std::vector<std::uint64_t>> blocked_;
  OctreeStats stats_;
};

}  // namespace octomesh
