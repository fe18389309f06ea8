// Tetrahedral meshes of the region inside an isosurface, built from the dual-contouring surface by
// the edge-based method (seeds/003, "Another Way for Tetrahedral Mesh Generation"; Zhang, Bajaj,
// Sohn 2005).
//
// Every grid edge (uniform) or minimal octree edge (adaptive) with at least one inside endpoint
// (value >= iso) is surrounded by a ring of 3 or 4 cells. Each ring cell gives one ring point: its
// dual-contouring vertex when the cell is crossed by the surface, its centre when the cell is all
// inside. A sign-change edge gives a pyramid (apex: the inside endpoint; base: the surface polygon
// of that edge, split along the diagonal the surface uses); an interior edge gives a diamond (two
// apexes: the endpoints) split into tets around the edge. Neighbouring pyramids and diamonds share
// their side faces by construction, so the mesh is conforming and its boundary is exactly the
// surface that contour/surface.h extracts with the same options.
#pragma once

#include <cstdint>

#include "common/errors.h"
#include "contour/surface_options.h"
#include "mesh/mesh.h"
#include "octree/octree_options.h"
#include "volumes/grid_field.h"

namespace octomesh {

/// Which region of the field is meshed.
enum class TetRegion {
  kInside,    // value >= iso
  kExterior,  // value <= iso, up to the image box (the surface closes just outside the outermost
              // samples, as contour/surface.h's does for the inside)
  kInterval,  // interval_lo <= value <= interval_hi: the interval volume between two isosurfaces
};

struct TetOptions {
  double iso = 0.0;       // the region meshed is value >= iso (kInside; see region)
  TetRegion region = TetRegion::kInside;
  double interval_lo = 0.0, interval_hi = 0.0;  // kInterval only; lo < hi
  bool adaptive = false;  // adaptive octree (options below); otherwise the voxel grid
  OctreeOptions octree;   // adaptive only: error_tol, min/max level, regions, balance
  /// Largest cell (mm, the longest side of a leaf) allowed; 0: no limit. Adaptive: raises
  /// octree.min_level to the coarsest level whose cells are no larger (so every leaf, inside
  /// and crossed, obeys it, and the surface is that octree's). Uniform: the voxels must obey it.
  double max_size = 0.0;
};

/// Counts and timings of one tetrahedralization.
struct TetStats {
  std::int64_t points = 0;
  std::int64_t boundary_points = 0;  // = the surface's vertices (ids 0 .. boundary_points - 1)
  std::int64_t tets = 0;
  std::int64_t boundary_triangles = 0;   // = the surface's triangles
  std::int64_t pyramids = 0;             // sign-change edges
  std::int64_t diamonds = 0;             // edges with both endpoints inside
  std::int64_t diamond_ring_points = 0;  // sum of the diamonds' ring sizes (3 or 4 each): the
                                         // tets around their edges
  std::int64_t split_across = 0;         // diamonds split through the ring (method 1) because the
                                         // split around the edge would have inverted a tet
  std::int64_t steiner_points = 0;       // pyramids / diamonds fanned from an added interior point
                                         // because no split without one was positive
  std::int64_t unresolved = 0;           // pyramids / diamonds left with a non-positive tet
  std::int64_t unresolved_pyramids = 0;  // of those, pyramids
  std::int64_t cavities = 0;             // gaps closed next to cells with two sheets at a corner
  std::int64_t unresolved_cavities = 0;  // gaps that no fan could fill
  std::int64_t relocated_vertices = 0;   // interior vertices moved to make their tets positive
  std::int64_t kernel_moves = 0;         // interior vertices moved into the kernel of their star
                                         // (tetmesh/kernel_repair.h) after the relocation
  std::int64_t kernel_fans = 0;          // regions fanned from a point of their kernel
  std::int64_t non_positive_tets = 0;    // left at the end (0 on every input tested)
  std::int64_t sheet_conflicts = 0;      // uniform: inside components of a cell touching two or
                                         // more sheets (each gets an added point); adaptive:
                                         // cells where one inside corner touches two sheets
  std::int64_t band_tets = 0;            // tets of the bands of pyramids whose side faces use
                                         // added points (beyond one per base triangle)
  std::int64_t band_points = 0;          // adaptive: added points of crossed leaves that are the
                                         // doubled leaf of a diamond's 3-leaf ring
  std::int64_t leaves = 0;               // adaptive: leaves of the final octree
  double largest_inside_leaf = 0.0;      // adaptive: longest side (mm) of the largest leaf with
                                         // every corner inside (uniform: of a voxel)
  int surface_match_rounds = 0;  // adaptive: the surface's manifold repair rounds (its octree
                                 // and leaf -> vertex map are the tets' octree)
  double seconds_surface = 0.0;  // dual contouring
  double seconds_tets = 0.0;     // everything else
};

/// No sample of the field lies in the region to mesh.
class EmptyRegionError : public MeshingError {
 public:
  using MeshingError::MeshingError;
};

/// The tetrahedra of {value >= options.iso} (options.region: or the exterior, or an interval) of
/// `field`, in physical coordinates (mm), every tet
/// positive in the Mesh convention (decided by the exact orient3d of quality/predicates.h).
/// Points: first the surface vertices of extract_surface(field, {iso, tris, adaptive, octree})
/// in the same order and with the same coordinates (tagged kTagBoundary), then the inside grid /
/// octree vertices, the centres of inside cells and any added interior points. The boundary
/// faces of the tets are exactly that surface's triangles, with the same orientation (outward).
/// The mesh has tets only (no tris); material 0.
/// Uniform (options.adaptive false): the voxel grid, 12 tets per inside voxel away from the
/// surface. Adaptive: the balanced octree, refined like adaptive_dual_contour refines it.
/// In a cell (uniform) or voxel leaf (adaptive) where one inside component of corners touches
/// several surface sheets (next to ambiguous faces), the pyramids and diamonds at that
/// component's corners use one added point for that cell instead of a surface vertex, and each
/// pyramid closes the band between its side faces and its base with triangles shared by the
/// pyramid across the same surface edge: no gap, no overlap. Adaptive: a crossed leaf that is the
/// doubled leaf of a diamond's 3-leaf ring (an inside minimal edge along the middle line of one
/// of its faces) gets one added point too (its surface vertex far from that middle line would
/// make the diamond's tets wind the wrong way round the edge), placed by a search over its leaf
/// for the position where the most of its tets are positive; pyramids next to it close the band
/// the same way. The octree and the leaf -> vertex ids are the surface's own
/// (contour/adaptive_dc.h, AdaptiveSurfaceMap).
/// Where the plain split of a diamond or a pyramid would give a non-positive tet, the split
/// through the ring is tried, then a fan from an interior point of that polyhedron (same faces,
/// so the mesh stays conforming); then interior vertices whose tets are not all positive are
/// moved (towards the centroid of their neighbours, along the 26 lattice directions, or to a
/// lattice around them, keeping the best partial move; surface vertices never move); then each
/// interior vertex of a tet still not positive is moved into the kernel of its star, or the stars
/// of a few of them are refilled: sharp convex wedges of the region's boundary peeled off as tets
/// of four of its corners, the rest fanned from one point of its kernel (tetmesh/kernel_repair.h).
/// `stats->non_positive_tets` counts what remains. KNOWN LIMITS: uniform grids of the implicit
/// shapes tested and of Colin27 (ch2bet, iso 60) give none, adaptive octrees of the implicit
/// shapes tested (sphere, torus, shell, exterior), of ch2bet at the default error_tol and of a
/// 70 x 80 x 70 block cut out of it give none, nor ch2bet at 2 mm and error_tol 16 (coarse
/// leaves at self-intersecting faces are split: SurfaceOptions::split_intersecting_leaves); at
/// error_tol 16 at 1 mm one tet stays inverted (1 of 4,233,783: the kernel repair's Steiner
/// filling of regions no single point sees, fill_cavity, did not take its region), and where the surface intersects itself among voxel leaves (hashed images:
/// tests/tet_fixtures.h) no tets can all be positive.
/// kExterior and kInterval mesh the inside of a derived field with the same machinery: -value at
/// iso -iso, and min(value - lo, hi - value) at iso 0 (a stored field is copied into a derived
/// image, a computed one is wrapped: exact values and gradients of the active branch). Their
/// boundary is that derived field's dual-contouring surface: for kInterval both isosurfaces (and
/// the image box where the interval reaches it); crossings are exact on edges whose other end is
/// nearer its own isosurface than the other one (always when the interval is at least two
/// voxels thick).
/// Throws InputError for a non-finite iso, an interval with lo >= hi (or not finite), bad octree
/// options, or a max_size that is negative, not finite, smaller than a voxel's longest side or
/// that needs a level beyond octree.max_level; EmptyRegionError (a MeshingError) when no sample is in the region (nothing to
/// mesh); MeshingError when the octree of the adaptive surface cannot be reproduced.
/// `stats` may be null.
Mesh tetrahedralize(const GridField& field, const TetOptions& options, TetStats* stats = nullptr);

/// The surface options whose dual-contouring surface of `field` bounds tetrahedralize(field,
/// options) in kInside mode: iso, adaptivity and octree options from `options`, triangles, one
/// vertex per leaf (no collapse, no split_far_leaves; coarse leaves at self-intersecting faces
/// split: split_intersecting_leaves).
SurfaceOptions tet_surface_options(const TetOptions& options);

}  // namespace octomesh
