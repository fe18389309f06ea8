// Quality improvement of any tetrahedral mesh (seeds/003, "Quality Improvement" and
// "Edge-Contraction and Smoothing"): topological operations and vertex smoothing, every change
// checked before it is committed.
//
// The measures are the minimum dihedral angle of a tet and its Joe-Liu mean ratio. Work is local:
// only the tets whose minimum dihedral angle is below `target_dihedral` or whose mean ratio is
// below `target_mean_ratio` are worked on, through the star of their vertices (a sub-mesh copied out,
// changed, and written back); a round is repeated while it helps. In each round, on each bad tet:
//  1. edge removal (3-2, 4-4, 5-6, 6-8, 7-10: the ring of tets around an interior edge replaced
//     by the best triangulation of the ring polygon joined to the edge's two ends, dynamic
//     programming) at its obtuse dihedral angles, largest first (at all six edges when the tet
//     is under a third of the target), then 2-3 face swaps; a new edge that already exists (or
//     cannot be told from the sub-mesh) is refused;
//  2. (`cluster_length` > 0) collapse of clusters of almost coincident vertices at its edges no
//     longer than cluster_length (a sample with value exactly iso and the dual-contouring vertices
//     of its cells pressed against it: planar clusters with an interior vertex among them, which
//     single edge contractions cannot remove) into one member that keeps its position (a
//     boundary one, nearest the surface first, when the cluster has boundary vertices): the
//     minimum dihedral angle must rise, the mean ratio may drop by a factor 4 but not below the
//     mesh's minimum before improvement, the link of the kept vertex must be a disk with one
//     boundary cycle or a sphere (only with `fill_voids`: a void no larger than the cluster
//     fills in and its vertices lose kTagBoundary), boundary triangles turn by at most
//     max_normal_turn;
//     then contraction of its short edges (under 0.6 times its longest) into one end: an interior
//     vertex is merged into a neighbour (which keeps its position), when the link condition
//     holds (Lk(u) n Lk(v) = Lk(uv), vertices and edges); boundary vertices are removed only by
//     the boundary edge contraction below (off by default), so the boundary triangles are kept;
//  3. smoothing of its vertices: interior vertices towards the volume-weighted mass centre of
//     their star; boundary vertices (when `project` is given) by one step of the discrete
//     Laplace-Beltrami flow (area-weighted centroid of their boundary triangles, tangential part
//     only), then mapped back onto the modelled surface by `project`; a move of a boundary vertex
//     is refused when one of its boundary triangles would have turned by more than
//     `max_normal_turn` degrees from its normal before improvement, or degenerates (no fold).
//     Step 1, 1/2, 1/4 of the way are tried;
//  4. (`optimisation`) sliver-specific smoothing of the vertices of the tets still under
//     `target_dihedral`, worst first: a non-smooth ascent of the worst dihedral angle of the
//     vertex's star (gradients of the tets within 0.05 degrees of the worst, the direction whose
//     smallest directional derivative is largest, halving line search); boundary vertices move in
//     the plane of their boundary triangles and are projected back.
// Edge removal and contraction never create a tet with four boundary vertices under
// `min_flat_dihedral` (flat on the surface, which moves along the surface cannot repair).
// Surface operations, off unless asked for (the CLI turns them on inside an isosurface):
//  - fitting (`fit_distance` > 0): boundary vertices (kTagBoundary) farther than fit_distance from
//    their projection are moved onto it, at the start of each round, when no tet inverts, the
//    normals turn by at most max_normal_turn and the star's quality stays at least
//    min(its quality before, max(fit_min_*, the mesh minimum before improvement)): so the mesh
//    minimum still never drops;
//  - cap removal (`surface_tolerance` > 0): a bad tet with two boundary faces is removed (its two
//    other faces become boundary faces) when the surface stays a manifold, moves by at most
//    surface_tolerance and does not fold;
//  - corner removal (`surface_tolerance` > 0): a bad tet with three boundary faces whose apex is
//    in no other tet is removed with its apex (its fourth face becomes a boundary face) when the
//    apex is within surface_tolerance of that face, the face's centre within it of the surface,
//    and the face does not fold;
//  - boundary edge contraction (`surface_tolerance` > 0): step 2 also contracts a boundary vertex
//    into a neighbour along a boundary edge no longer than surface_tolerance, when the link
//    condition holds with the boundary coned to a virtual vertex and no boundary triangle turns
//    by more than max_normal_turn (on ch2bet: the needle triangles of close dual-contouring
//    vertices).
// A change is committed only when every new tet is positive (exact orient3d), and neither the
// minimum dihedral angle nor the minimum mean ratio of the new tets is smaller than that of the
// tets they replace, one of them being strictly larger. So neither the mesh's minimum dihedral angle nor its minimum
// mean ratio ever drops, no tet is inverted, the boundary triangles stay unless cap removal is on
// (boundary vertices only move along the surface), and the mesh stays conforming. Vertices tagged kTagFeature never
// move, nor kTagInterface unless `move_interfaces` (then only along their interface, through
// the projector), and no topological change touches tets of two materials, so material
// interfaces are kept. Contracted vertices and removed corners' apexes are removed from
// mesh.points (ids are compacted, order kept; boundary vertices only by boundary edge
// contraction, cluster collapse and corner removal).
// NOT YET DONE: boundary 2-3 / 4-4 swaps and face flips, point insertion (bench/tet_improve_bench
// classifies the tets left under 10 degrees: mostly needle boundary triangles whose contraction
// is refused, caps with a flat face, and slivers across the zero-thickness sheet at x = 93 of
// ch2bet; it also lists the boundary's small components and why far vertices were not fitted).
// Deterministic (serial local work; per-tet quality evaluated in parallel).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "mesh/mesh.h"

namespace octomesh {

struct TetImproveOptions {
  /// Tets with a smaller minimum dihedral angle (degrees) are worked on.
  double target_dihedral = 30.0;
  /// ... or a smaller mean ratio.
  double target_mean_ratio = 0.4;
  int rounds = 4;            // rounds of (swaps, contractions, smoothing) over the bad tets
  int smoothing_passes = 3;  // smoothing sweeps per round
  double step = 1.0;         // fraction of the way to the smoothing target tried first
  bool swaps = true;         // edge removal and 2-3 face swaps
  bool contraction = true;   // interior edge contraction
  bool smoothing = true;     // interior (and, with `project`, boundary) smoothing
  bool optimisation = true;  // ascent of the worst dihedral angle of the stars of slivers:
  double optimise_below = 30.0;  // tets under this minimum dihedral angle (degrees)
  int max_ring = 7;          // largest ring of tets around an edge that edge removal tries
  /// Edge removal and contraction create no tet with four boundary vertices whose minimum
  /// dihedral angle is under this (degrees): vertex moves along the surface cannot repair it.
  double min_flat_dihedral = 15.0;
  /// The largest turn (degrees) of a boundary triangle's normal from its normal before
  /// improvement.
  double max_normal_turn = 30.0;
  /// Boundary vertices farther than this (mm) from their projection are fitted onto the surface
  /// (`project`) at the start, when their star keeps at least the floor below. 0: no fitting.
  double fit_distance = 0.0;
  double fit_min_dihedral = 20.0;   // degrees
  double fit_min_mean_ratio = 0.3;
  /// Boundary caps (tets with two boundary faces) are removed and boundary edges up to this long
  /// contracted when the surface moves by at most this (mm). 0: the boundary triangles are never
  /// changed.
  double surface_tolerance = 0.0;
  /// Clusters of vertices joined by edges no longer than this (mm) are collapsed into one of
  /// them (boundary members only with surface_tolerance > 0, the cluster within it). 0: off.
  double cluster_length = 0.0;
  /// A cluster collapse may fill in a void (a closed boundary component no larger than the
  /// cluster: its vertices become interior, the boundary loses that component). false: such a
  /// collapse is refused, so no operation changes the boundary's topology (components and Euler
  /// characteristic).
  bool fill_voids = false;
  /// Maps a point near the boundary back onto the modelled surface (physical, mm); with
  /// fit_distance > 0 it is called from several threads. Empty: boundary vertices never move.
  std::function<Vec3(const Vec3&)> project;
  /// Per-vertex projector: maps a candidate position `p` of mesh point `v` (its id in the input
  /// mesh) onto that vertex's constraint surface (its boundary or material interface) into *out;
  /// false when it cannot. When set it replaces `project` for the vertex moves (smoothing,
  /// optimisation, fitting: then called from several threads); cap removal and cluster
  /// collapse still need `project`.
  std::function<bool(std::int32_t v, const Vec3& p, Vec3* out)> project_vertex;
  /// kTagInterface vertices move (false: they are fixed). A vertex whose star has two materials
  /// then moves along its interface as a boundary vertex does along the boundary (tangential
  /// Laplace-Beltrami step over its interface triangles, optimisation in their plane, fitting,
  /// each mapped back by the projector; normal-turn and fold checks over those triangles),
  /// when all its boundary and interface triangles separate the same two sides; a vertex on
  /// several sheets (three materials, or an interface meeting the boundary) stays. Topological
  /// operations still never touch tets of two materials.
  bool move_interfaces = false;
};

struct TetImproveStats {
  std::int64_t moves = 0;           // interior vertex moves committed
  std::int64_t boundary_moves = 0;  // boundary vertex moves committed
  std::int64_t refused = 0;         // moves tried and refused (all step sizes)
  std::int64_t edge_removals = 0;   // edge removals committed (3-2 included)
  std::int64_t face_swaps = 0;      // 2-3 swaps committed
  std::int64_t contractions = 0;    // edges contracted (one vertex removed each)
  std::int64_t boundary_contractions = 0;  // of those, boundary edges
  std::int64_t optimised = 0;       // of the moves, those by the worst-angle ascent
  std::int64_t fits = 0, fits_refused = 0;  // boundary vertices fitted onto the surface
  std::int64_t far_before = 0, far_after = 0;  // boundary vertices beyond fit_distance
  std::int64_t caps_removed = 0;    // boundary tets with two boundary faces removed
  std::int64_t corners_removed = 0; // boundary tets with three boundary faces removed (a vertex each)
  std::int64_t clusters = 0;        // clusters of almost coincident vertices collapsed
  std::int64_t voids_filled = 0;    // of those, closed boundary components (voids) filled in
  std::int64_t void_refusals = 0;   // collapses refused because they would fill a void in
  std::int64_t tets_before = 0, tets_after = 0;
  std::int64_t bad_before = 0, bad_after = 0;  // tets under a target
  int rounds = 0;                              // rounds run
  double min_mean_ratio_before = 0.0, min_mean_ratio_after = 0.0;
  double min_dihedral_before = 0.0, min_dihedral_after = 0.0;  // degrees
  /// The tets that are not strictly positive (exact orient3d): the minima above are then
  /// -infinity; these are the minima over the positive tets only (0 when there is none).
  std::int64_t inverted_before = 0, inverted_after = 0;
  double min_positive_mean_ratio_before = 0.0, min_positive_mean_ratio_after = 0.0;
  double min_positive_dihedral_before = 0.0, min_positive_dihedral_after = 0.0;  // degrees
  /// Old point id -> new point id (-1 for a removed point: contracted, or a removed corner's
  /// apex); empty when no point was removed.
  std::vector<std::int32_t> point_map;
};

/// Improves `mesh.tets` in place as described above; other cell blocks are left alone (they keep
/// referring to the same points only when no vertex is contracted: use a mesh of tets only).
/// \pre every tet positive (inverted tets are never made worse, but not repaired either).
/// Throws InputError when a tet references a vertex outside the points or an option is out of
/// range.
TetImproveStats improve_tets(Mesh& mesh, const TetImproveOptions& options = {});

/// Minimum dihedral angle (degrees) of the tet (a, b, c, d), or -infinity when it is not strictly
/// positive (exact orient3d). Used as the quality measure above.
double tet_min_dihedral_checked(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

}  // namespace octomesh
