// Geometric error of a surface mesh against the field it was extracted from.
//
// At every point of the mesh that faces use and at every face centroid (triangles; quads by the
// mean of their four corners), the distance (in voxels, index space) from the sample p to the
// isosurface {f = iso} of the GridField (trilinear for stored data, exact for implicit ones) is
// measured by a search for the nearest crossing along lines through p: the line along grad f(p)
// first, then, when that finds nothing within kSurfaceErrorSearchRadius or finds a crossing
// further than 2 kSurfaceErrorStep, the 26 lattice directions (axes, face and cube diagonals),
// each line marched in steps of kSurfaceErrorStep in both directions and its first sign change
// bisected, and the segments to the points of the other side on the grid vertices and edges of
// the 4 x 4 x 4 vertices around p (the nearest such point of each edge, where the field is
// linear): those find an other side of zero thickness, such as samples equal to iso amid lower
// ones, whose surface is a set of grid edges that no line through p meets (ch2bet at 60: 0.579 by
// the lines where the distance is 0.409). From the nearest crossing found, a foot-point iteration (step to p's projection on
// the tangent plane, Newton steps back onto the surface, kept only while it gets closer) moves to
// where p - q is normal to the surface, so the lines' blind spots between them do not inflate the
// result (ch2better: 0.810 by the lines alone where a dense search finds 0.70). Every point used
// lies on the isosurface (a sign change within 1e-6 voxel), so the result is an upper bound of the
// true distance, and equals it wherever the iteration reaches the nearest surface point (a
// local minimum; a nearer sheet that no line meets can be missed).
//
// The field is taken to be below iso (outside) beyond half a voxel past the grid, as the octree
// does (octree.h: off-image samples are outside and their edges cross at the middle), so surfaces
// closed at the image border and flat regions (grad f = 0) have a finite, meaningful error.
// Tets and hexes are ignored.
#pragma once

#include <cstddef>

#include "mesh/mesh.h"
#include "volumes/grid_field.h"

namespace octomesh {

/// Lines are searched up to this distance from the sample (voxels).
inline constexpr double kSurfaceErrorSearchRadius = 16.0;
/// Marching step along a line (voxels).
inline constexpr double kSurfaceErrorStep = 0.125;

struct SurfaceErrorStats {
  std::size_t samples = 0;        // points evaluated: used mesh points + faces
  double median = 0.0;            // voxels (the lower median for an even count)
  double max = 0.0;               // voxels; +infinity when beyond_search > 0
  std::size_t zero_gradient = 0;  // samples where grad f = 0 (searched along the 26 directions)
  std::size_t beyond_search = 0;  // samples with no crossing within the search radius (+infinity)
};

/// The distance (voxels) from p (index coordinates) to the isosurface of `field` at `iso`, as
/// described above; +infinity when no line finds a crossing within kSurfaceErrorSearchRadius.
/// Sets *zero_gradient (when not null) to whether grad f(p) = 0.
double distance_to_isosurface(const GridField& field, double iso, const Vec3& p,
                              bool* zero_gradient = nullptr);

/// The point of the isosurface that distance_to_isosurface found nearest to p (index
/// coordinates): within kFootPointBracket-like rounding (1e-6 voxel) of the surface; false (q
/// set to p) when none lies within kSurfaceErrorSearchRadius.
bool nearest_isosurface_point(const GridField& field, double iso, const Vec3& p, Vec3* q);

/// The error statistics of the mesh's triangles and quads against `field` at `iso` (see above).
/// Mesh points are in physical coordinates (mm). Parallel with TBB.
/// Throws InputError when the mesh has no triangle or quad, or when a face refers to a point
/// index outside [0, points.size()).
SurfaceErrorStats surface_error(const Mesh& mesh, const GridField& field, double iso);

}  // namespace octomesh
