// Options of the surface extraction (uniform and adaptive dual contouring).
#pragma once

#include "octree/octree_options.h"

namespace octomesh {

/// `octomesh surface --adaptive`'s default collapse_tol (voxels): the adaptive surface of an image
/// merges vertices across leaves while it stays within 0.4 voxel of the isosurface.
inline constexpr double kCliCollapseTol = 0.4;

struct SurfaceOptions {
  double iso = 0.0;          // inside is value >= iso
  bool quads = false;        // quads; otherwise each quad is split along its better diagonal
  bool adaptive = false;     // adaptive octree (octree options below); otherwise voxel level
  OctreeOptions octree;
  /// Adaptive triangles only: after the octree's surface, edges are collapsed across leaves while
  /// the merged surface stays within this distance (voxels) of the isosurface, keeping its
  /// topology and avoiding self-intersections (contour/surface_collapse.h); 0: off (one vertex
  /// per surface leaf, as the tet mesher needs).
  double collapse_tol = 0.0;
  /// Adaptive only: leaves coarser than a voxel whose vertex or faces' centroids lie further than
  /// octree.distance_tol from the isosurface are split and the surface rebuilt
  /// (contour/adaptive_dc.h). The tet mesher turns it off: on the 2 mm brain its tets around the
  /// finer leaves fold once more (tests/tetmesh_adaptive.cpp), so tets keep the octree stage's
  /// surface.
  bool split_far_leaves = true;
  /// Adaptive only: leaves coarser than a voxel owning a corner of two intersecting faces are
  /// split and the surface rebuilt (contour/adaptive_dc.h). On for the tet mesher too: no tets
  /// bounded by a self-intersecting surface can all be positive.
  bool split_intersecting_leaves = true;
  /// Uniform, computed fields (implicit functions) only: each vertex at the QEF minimiser of the
  /// exact normals where that is trustworthy (sharp edges and corners; contour/surface.h). Off:
  /// at the mass point of its sheet's crossings, as for stored images, which gives the mesh of
  /// the sampled volume (sample_implicit) bit for bit, at a lower cost. Stored fields always
  /// take the mass point.
  bool qef_vertices = true;
};

}  // namespace octomesh
