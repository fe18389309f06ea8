// Adaptive dual contouring over the signed octree (seeds/003 "Adaptive Dual Contouring",
// "Polygon Generation for Simplified Octrees", "Manifold Surface Construction"; Ju et al. 2002).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "contour/surface_collapse.h"
#include "contour/surface_options.h"
#include "mesh/mesh.h"
#include "octree/octree.h"
#include "volumes/grid_field.h"

namespace octomesh {

struct AdaptiveStats {
  std::int64_t leaves = 0;          // leaves of the final octree
  std::int64_t surface_leaves = 0;  // leaves in the ring of a sign-change minimal edge
  std::int64_t minimal_edges = 0;   // sign-change minimal edges (one polygon each)
  std::int64_t vertices = 0;
  std::int64_t triangles = 0;
  std::int64_t quads = 0;
  int repair_rounds = 0;               // rounds that split leaves around a non-manifold vertex
  std::int64_t repaired_leaves = 0;    // leaves split by those rounds
  std::int64_t reverted_vertices = 0;  // vertices moved back to their mass point (folds)
  std::int64_t flipped_faces = 0;      // voxel faces decided against the asymptotic decider
  int distance_rounds = 0;             // rounds that split leaves of faces beyond distance_tol
  std::int64_t distance_leaves = 0;    // leaves split by those rounds
  int intersection_rounds = 0;         // rounds that split coarse leaves of intersecting faces
  std::int64_t intersection_leaves = 0;  // leaves split by those rounds
  std::array<std::int64_t, kOctreeMaxLevel + 1> surface_leaves_per_level{};
  OctreeStats octree;  // of the final octree
  // Seconds (wall clock), summed over the repair rounds.
  double seconds_octree = 0.0;    // the Octree's construction (phases in octree.seconds_*)
  double seconds_edges = 0.0;     // minimal edges
  double seconds_vertices = 0.0;  // leaf surfaces (vertices) and sheet separation
  double seconds_faces = 0.0;     // polygons, fold reversion, triangles
  double seconds_check = 0.0;     // the manifold check of every round
  double seconds_repair = 0.0;    // splitting the leaves of non-manifold vertices
  CollapseStats collapse;         // options.collapse_tol > 0
};

/// The isosurface {value = options.iso} of `field` (inside: value >= iso) by adaptive dual
/// contouring on the octree of options.octree (see octree/octree.h for the refinement rules).
/// One vertex per surface leaf, the QEF minimiser of its merged Hermite data kept inside the leaf
/// (voxel-level leaves holding two sheets get one vertex per sheet, the sheets separated by the
/// asymptotic decider, which equals splitting the cell until each part holds one sheet). One
/// polygon per sign-change minimal edge: the edge's ring of 3 or 4 leaves gives a triangle or a
/// quad (split along the diagonal whose two triangles bend the least, unless options.quads).
/// Faces are counter-clockwise seen from outside (the normal points from value >= iso to value <
/// iso); points are in physical coordinates (mm). A vertex whose faces do not form one disc (or
/// an edge not in exactly two faces) has its leaf split and the surface rebuilt, past max_level
/// if need be, so the result is a closed, oriented 2-manifold with no edge in more than two
/// faces. Surfaces reaching the image border are closed there (octree.h).
/// With options.split_far_leaves and options.octree.distance_tol > 0 (stored and computed fields): a leaf coarser than the
/// voxel level whose vertex, or a corner of a face whose centroid (quads: mean of the corners),
/// lies further than distance_tol from the isosurface (isosurface_distance_bound) is split and
/// the surface rebuilt, so every such sample of the result within distance_tol comes from voxel
/// leaves only.
/// Then, with options.split_intersecting_leaves (the tet mesher's too), a leaf coarser than the
/// voxel level that owns a corner of two faces that intersect (the exact test of
/// quality/self_intersection.h; quads by both of their splits) is split and the surface rebuilt,
/// so intersecting pairs remain only among faces of voxel leaves.
/// With options.collapse_tol > 0 (and triangles), the manifold surface is then simplified by
/// collapse_edges (contour/surface_collapse.h) at that tolerance: vertices no longer map to
/// leaves one to one, but topology, orientation and closedness are kept.
/// Throws InputError for bad options (from Octree), MeshingError when iso crosses no edge of the
/// grid or when a non-manifold vertex remains among voxel-level leaves.
Mesh adaptive_dual_contour(const GridField& field, const SurfaceOptions& options,
                           AdaptiveStats* stats = nullptr);

/// What the surface was built from, for meshes that share its vertices (tetmesh/): the final
/// octree and, per surface leaf (a leaf in the ring of a sign-change minimal edge), the
/// LeafSurface used (voxel faces flipped by the sheet separation applied; vertex positions as
/// computed there, before folds moved some back to their mass points) and the mesh id of its
/// first vertex (vertex k of the leaf has id first_vertex + k).
struct AdaptiveSurfaceMap {
  std::unique_ptr<Octree> tree;
  std::vector<std::int32_t> leaf_slot;  // per leaf of *tree: index into the arrays below, or -1
  std::vector<LeafSurface> surfaces;
  std::vector<std::int32_t> first_vertex;
};

/// As above, and fills `map` (not null) with the leaf -> vertex map of the returned surface.
/// Throws InputError when options.collapse_tol > 0 with triangles (collapsed vertices map to no
/// leaf).
Mesh adaptive_dual_contour(const GridField& field, const SurfaceOptions& options,
                           AdaptiveStats* stats, AdaptiveSurfaceMap* map);

}  // namespace octomesh
