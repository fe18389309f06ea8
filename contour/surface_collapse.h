// Error-bounded, topology-preserving edge collapse of a dual-contouring surface: the vertices of
// neighbouring leaves are merged across leaf boundaries wherever the merged surface stays within
// a distance tolerance of the isosurface (seeds/003 "Adaptive Dual Contouring": vertex clustering
// beyond what the balanced octree can merge; Garland-Heckbert quadrics order the collapses).
// Index coordinates (voxels) throughout.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "volumes/grid_field.h"

namespace octomesh {

struct CollapseOptions {
  /// Every face centroid and every edge midpoint that a collapse creates, and the merged vertex,
  /// lie within this distance (voxels) of the isosurface, measured to the first crossing of the
  /// line through the point along grad f, or when that line finds none, to the nearest
  /// other-sign corner of its voxel or the first crossing along the 26 lattice directions (an
  /// upper bound of the true distance either way). 0: no collapse.
  double tolerance = 0.0;
};

struct CollapseStats {
  std::int64_t refitted_vertices = 0;  // vertices beyond the tolerance moved onto the surface
  std::int64_t split_faces = 0;        // faces beyond the tolerance split at an edge
  std::int64_t collapses = 0;
  std::int64_t refused_topology = 0;      // link condition or a vertex of degree 3
  std::int64_t refused_shape = 0;         // a face would turn, flip or become a sliver
  std::int64_t refused_error = 0;         // a sample would leave the tolerance
  std::int64_t refused_intersection = 0;  // a new face would cross another face
  std::int64_t intersecting_pairs = 0;    // intersecting face pairs of the surface given
  std::int64_t untangled_vertices = 0;    // vertices of those faces moved to mend them
  double seconds = 0.0;
};

/// The distance bound the collapse uses (see CollapseOptions): an upper bound of the distance
/// (voxels) from p (index coordinates) to the isosurface {f = iso} of `field`, or +infinity when
/// none within `limit` is found. The field beyond half a voxel past the grid counts as outside.
double isosurface_distance_bound(const GridField& field, double iso, const Vec3& p, double limit);

/// Collapses edges of the closed, oriented triangle surface (points, tris) of the isosurface
/// {f = iso} of `field` (faces counter-clockwise seen from outside, value < iso), cheapest first
/// by the quadric error of the merged vertex, as long as every collapse
///  - keeps the surface a closed 2-manifold of the same topology (link condition: the two ends
///    share exactly the two neighbours opposite the edge; no vertex falls below degree 3);
///  - puts the merged vertex (the quadric minimiser near the edge, moved onto the isosurface by
///    Newton steps along the gradient) and the centroids and new edge midpoints of its faces within
///    options.tolerance of the isosurface (see CollapseOptions);
///  - turns no face by more than about 70 degrees, flips none, makes no sliver (a face may not fall
///    below a radius-ratio-like quality of 0.1 unless it was already worse), and
///  - creates no face that intersects another face, new or nearby (the exact test of
///    quality/self_intersection.h: triangles_intersect).
/// Before the collapses, vertices beyond the tolerance are moved onto the isosurface where no
/// face centroid of theirs ends beyond the tolerance and beyond the worst of the vertex and those
/// centroids before, and faces beyond it are split at an edge where each half is within the
/// tolerance or nearer than 0.9 times its parent face.
/// Faces that intersect another face in the surface given (exact test) first have their vertices
/// moved towards the mean of their neighbours where the moved faces intersect nothing and stay
/// within the tolerance, then the edges of those still intersecting are collapsed first, so that
/// collapses replace them where the rules above allow.
/// The field beyond half a voxel past the grid counts as outside (as in surface_error.h).
/// Dead points and faces are removed; the remaining ones keep their relative order.
/// \pre the surface is a closed oriented 2-manifold; indices in range.
void collapse_edges(const GridField& field, double iso, const CollapseOptions& options,
                    std::vector<Vec3>& points, std::vector<std::array<std::int32_t, 3>>& tris,
                    CollapseStats* stats = nullptr);

}  // namespace octomesh
