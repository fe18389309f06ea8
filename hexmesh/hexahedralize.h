// Uniform (and adaptive: hexahedralize_adaptive) hexahedral meshes of the solid {value >= iso} (or of its complement in the image box)
// by the dual of a signed grid (seeds/003 "Isocontour-based Quad/Hex Meshing", steps 1 and 3):
// one hex around every grid vertex of the region, from the points of the eight cells around it
// (the QEF minimiser of the Hermite data for a cell the isosurface crosses, the centre for a cell
// inside the region). The grid is the octree's lattice at one level (octree/octree.h coordinates:
// grid vertex (i, j, k) at (i + 1, j + 1, k + 1), the layer off the image counts as outside), so
// the level's cells are the octree's cells of that level.
#pragma once

#include <array>
#include <cstdint>

#include "mesh/mesh.h"
#include "octree/octree_options.h"
#include "quality/hex_improve.h"
#include "quality/pillow.h"
#include "volumes/grid_field.h"

namespace octomesh {

namespace tol {
// Belongs in common/tolerances.h (see quality/hex_improve.h for why it is here).
/// hexahedralize: a boundary cell's point is kept inside the cell (clipped to the image box)
/// shrunk by this fraction of its size on every side, like tol::kOctreeVertexMargin.
inline constexpr double kHexCellMargin = 0.02;
/// isosurface_projector: Newton steps stop when |f - iso| / |grad f| is below this (voxels).
inline constexpr double kHexProjectionTolerance = 1e-6;
/// hex_fit_options: boundary vertices are brought within this many voxels (of the smallest
/// spacing) of the isosurface.
inline constexpr double kHexSurfaceToleranceVoxels = 0.4;
}  // namespace tol

struct HexOptions {
  double iso = 0.0;
  /// Mesh the image box minus the solid ({value < iso} inside the image) instead of the solid.
  bool exterior = false;
  /// Octree level of the uniform grid (0 is the root, octree_voxel_level(grid) the voxels; cells
  /// of level l are 2^(L - l) voxels wide). -1: automatic, the coarsest level reached from the
  /// voxel level up through levels that all pass Ju's sign test (seeds/003 step 1), whose cells
  /// are at most max_cell_voxels wide.
  int level = -1;
  /// Automatic level only: the widest cell allowed (voxels; 1 keeps the voxel level).
  int max_cell_voxels = 2;
  /// Put the points of the boundary cells at their cell centres too (the hexes are then boxes):
  /// the input for pillow(), which lifts the surface layer onto the isosurface itself.
  bool centres_only = false;
  /// A boundary cell's point starts this fraction of the way from the cell centre to the QEF
  /// point (in [0, 1]; the fraction is then halved where a hex is invalid).
  double point_fraction = 1.0;
  /// Adaptive mesh (hexahedralize_adaptive): the grid of `level` (chosen as above; with level -1
  /// and octree.max_level >= 0, that level) is the finest; cubes of up to 3^refinement_levels
  /// of its hexes where the octree's leaves are as wide.
  bool adaptive = false;
  /// Adaptive only: the octree whose leaf sizes bound the cube sizes (error_tol, min_level,
  /// regions, error_field; max_level as above).
  OctreeOptions octree;
  /// Adaptive only: levels of 3-refinement from the coarsest cube to the finest grid (0..5).
  int refinement_levels = 3;
};

struct HexStats {
  int voxel_level = 0;                 // L
  int level = 0;                       // the level used
  std::int64_t cell_voxels = 1;        // 2^(L - level)
  std::int64_t coarser_failures = -1;  // cells of level - 1 failing the sign test (-1: not tested)
  std::int64_t region_vertices = 0;    // grid vertices of the region = hexes
  std::int64_t manifold_fixes = 0;     // grid vertices added to the region to remove pinches
  std::int64_t boundary_cells = 0;     // cells with a point from the QEF
  std::int64_t untangled_points = 0;   // QEF points pulled toward their cell centre
  std::int64_t hexes = 0;
  std::int64_t points = 0;
  double seconds = 0.0;
  // Adaptive only.
  std::int64_t octree_leaves = 0;
  std::int64_t closure_refinements = 0;  // cubes refined so that no transition layer is pinched
  std::array<std::int64_t, 6> leaves_per_level{};  // region cubes by 3-refinement level
  std::int64_t transition_blocks = 0;              // 3 x 3 -> 1 blocks (13 hexes each)
  double seconds_octree = 0.0;
};

/// The number of cells of `level` that fail Ju's sign test against level + 1: a cell fails when
/// the middle vertex of one of its edges, faces or of the cube (a vertex of level + 1) differs in
/// sign from every vertex of that edge, face or cube. Signs: value >= iso inside, off the image
/// outside. \pre 0 <= level < octree_voxel_level(field.geometry()). Throws InputError otherwise.
std::int64_t sign_test_failures(const GridField& field, double iso, int level);

/// The hex mesh described at the top. Points in physical coordinates (mm); hexes in VTK order,
/// positive; point_tags: kTagBoundary on the points of boundary cells. Pinches of the region
/// (two region vertices of a face on one diagonal only, or a cell whose region or non-region
/// corners are not connected through its edges) would make the hexes meet along an edge or at a
/// point; they are removed first by adding the cell's or face's other grid vertices to the region
/// (HexStats::manifold_fixes), so the boundary is a closed 2-manifold quad surface. Where the
/// QEF points make a hex invalid (9-point scaled Jacobian <= tol::kHexValidScaledJacobian), the
/// points of its boundary cells are pulled toward their cell centres, halving the distance until
/// it is valid (all at the centres, the hexes are boxes): every hex is valid.
/// The whole grid at that level is sampled once (4 bytes per sample).
/// Throws InputError for a non-finite iso, a level outside [0, L], max_cell_voxels < 1.
/// Throws MeshingError when the region has no grid vertex at that level.
Mesh hexahedralize(const GridField& field, const HexOptions& options, HexStats* stats = nullptr);

/// The adaptive hex mesh of the same region (options.adaptive; hexahedralize() calls it), by a
/// 27-tree of cubes over the finest grid's hexes (the cubes around its grid vertices, corners at
/// its cell centres; a cube of 3-refinement level k is 3^(K - k) of them wide, K =
/// refinement_levels). A cube is refined while it holds both region and non-region grid
/// vertices (so the region is exactly the finest grid's, after the same pinch removal), while it
/// is wider than the octree leaf (built with options.octree, max_level at most the finest level)
/// over its centre vertex, while a cube sharing a vertex with it is more than one level finer
/// (balance), and, around a vertex where its leaves meet refined cubes, while a non-region cube is
/// there too, the leaves there are pinched or twisted (the table of remove_pinches), or the layer
/// below would make one of its hexes nearly flat (9-point scaled Jacobian <= 0.05 in the cube's
/// own frame). Transition: the leaves of each level are pillowed along their faces shared with
/// refined cubes (one copy per vertex, a quarter of the cube inward along each such face's
/// normal; the leaves use the copies), and each layer hex is split by the 3 x 3 -> 1 block of
/// Schneiders' face template (transition_block(): 13 hexes, its 3 x 3 face on the finer cubes).
/// All-hex, conforming, no hanging node. Points: cell centres as in hexahedralize() (QEF points
/// for boundary cells, pulled toward the centre where a hex is invalid; boxes with
/// centres_only), the cube corners at their lattice places, the layer copies as above, and the
/// points of each transition block at its template coordinates in its layer hex (bilinear over
/// the face, linear across; the block's inner points at 0.1 of the layer's depth, not the
/// template's 1/4), placed again from the face points and copies once the QEF points are in (a
/// point whose move would leave a hex invalid stays, with the other moved points of that hex).
/// Stats: region_vertices is the number of hexes of the uniform mesh of the finest grid. Throws
/// what hexahedralize() throws, InputError for refinement_levels outside [0, 5] or
/// octree.max_level beyond the voxel level, and what the octree throws for its options.
Mesh hexahedralize_adaptive(const GridField& field, const HexOptions& options,
                            HexStats* stats = nullptr);

/// hexahedralize() followed by pillow() without a projector (the layer's outer vertices stay at
/// the QEF points; improve_hexes() brings the boundary to the isosurface). When no layer depth
/// keeps that mesh valid (pillow's MeshingError: on real data, where the QEF points fold the
/// boundary quads), the mesh of boxes (options.centres_only) is pillowed instead; `from_boxes`
/// (may be null) tells which. Throws what hexahedralize and pillow throw.
Mesh hexahedralize_pillowed(const GridField& field, const HexOptions& options,
                            const PillowOptions& pillow_options, HexStats* stats = nullptr,
                            PillowStats* pillow_stats = nullptr, bool* from_boxes = nullptr);

/// The options of improve_hexes() for a mesh of hexahedralize_pillowed() over this grid: the
/// boundary brought to within tol::kHexSurfaceToleranceVoxels of the isosurface by up to 10
/// fitting sweeps, moves may lower a hex's scaled Jacobian down to 0.3, no feature vertices (the
/// creases of a mesh of boxes are the staircase's, not the surface's), the vertices of hexes
/// below 0.7 optimised, and 3 rounds of the last approach of the far boundary vertices, each
/// lowering hexes to 0.4 at most (then raised again by the worst-first ascent).
HexImproveOptions hex_fit_options(const GridGeometry& geometry);

/// Projection onto the isosurface {field.value = iso} for quality/ (physical coordinates, mm):
/// Newton steps along the gradient (at most one voxel each, stopping at
/// tol::kHexProjectionTolerance voxels); a point from which the walk does not converge within
/// two voxels is returned unchanged. The field must outlive the projector.
SurfaceProjector isosurface_projector(const GridField& field, double iso);

/// Distance (mm) from a point (mm) to the isosurface {field.value = iso} (the trilinear one for
/// stored data): the smaller of two upper bounds, the distance to where the projector's Newton walk
/// lands when it converges, and the distance to the nearest crossing on the voxel edges of the
/// 4 x 4 x 4 samples around the point (each crossing is on the isosurface: found by secant steps
/// on field.value along the edge). +infinity when neither finds the surface. The field must
/// outlive the function.
SurfaceDistance isosurface_distance(const GridField& field, double iso);

/// The projector of the hex pipeline (improve_hexes after hexahedralize_pillowed; the tet
/// pipeline keeps isosurface_projector): the Newton walk of isosurface_projector when it lands
/// within half a voxel; otherwise the nearest of that landing and the crossings on the voxel
/// edges (secant steps on field.value) in boxes of 4^3, 8^3, 16^3 samples around the point,
/// grown while the best is further than the box is known to cover (1, 3, 7 voxels), so the
/// nearest edge crossing within 7 voxels is found; then foot-point steps (in the tangent plane
/// toward the point, each taken back to the surface by Newton, kept while the distance falls).
/// Every point returned is on the isosurface, except the argument itself, returned when no
/// crossing is within 7 voxels (and the Newton walk fails).
SurfaceProjector hex_isosurface_projector(const GridField& field, double iso);

/// The distance (mm) of the hex pipeline: the distance to the Newton landing when it is within a
/// quarter voxel, else the distance to the surface point found as in hex_isosurface_projector
/// (an upper bound of the distance to the isosurface, at most isosurface_distance's);
/// +infinity when no crossing is within 7 voxels.
SurfaceDistance hex_isosurface_distance(const GridField& field, double iso);

/// How far the boundary vertices of a hex mesh are from the isosurface (index space, voxels): the
/// distance to the nearest surface point found as in hex_isosurface_distance, always with the
/// edge search and the foot-point steps (an upper bound of the true distance to the trilinear
/// isosurface; +infinity when no crossing is within 7 voxels).
struct BoundaryDistance {
  std::int64_t vertices = 0;          // boundary vertices (of faces used by one hex)
  double max_voxels = 0, mean_voxels = 0;
  std::int64_t beyond_half_voxel = 0;  // vertices further than 0.5 voxel
};
BoundaryDistance boundary_distance(const Mesh& mesh, const GridField& field, double iso);

}  // namespace octomesh
