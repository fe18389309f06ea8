// Geometric error of a surface mesh against the field it was extracted from.
//
// At every point of the mesh that faces use and at every face centroid (triangles; quads by the
// mean of their four corners), the distance (in voxels, index space) from the sample p to the
// isosurface {f = iso} of the GridField (trilinear for stored data, exact for implicit ones) is
// measured by a search for the nearest crossing along lines through p: the line along grad f(p)
// first, then, when that finds nothing within kSurfaceErrorSearchRadius or finds a crossing
// further than 2 kSurfaceErrorStep, the 26 lattice directions (axes, face and cube diagonals),
// each line marched in steps of kSurfaceErrorStep in both directions and its first sign change
// bisected. Every crossing found lies on the isosurface, so the result is an upper bound of the
// true distance, and equals it wherever the nearest surface point lies on one of those lines (for
// a field linear along grad f it is |f(p) - iso| / |grad f(p)|). A crossing closer to p than one
// step along a line that crosses twice within that step can be missed.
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

/// The error statistics of the mesh's triangles and quads against `field` at `iso` (see above).
/// Mesh points are in physical coordinates (mm). Parallel with TBB.
/// Throws InputError when the mesh has no triangle or quad, or when a face refers to a point
/// index outside [0, points.size()).
SurfaceErrorStats surface_error(const Mesh& mesh, const GridField& field, double iso);

}  // namespace octomesh
