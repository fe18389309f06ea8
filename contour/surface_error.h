// Geometric error of a surface mesh against the field it was extracted from.
//
// At every point of the mesh that faces use and at every face centroid (triangles; quads by the
// mean of their four corners), the first-order distance to the isosurface
//     e(p) = |f(p) - iso| / |grad f(p)|
// is evaluated with p mapped from physical to index coordinates (GridGeometry::to_index) and f,
// grad f those of the GridField in index space, so e is in voxels (grid steps). Outside the grid
// the field's own clamping applies. Tets and hexes are ignored.
#pragma once

#include <cstddef>

#include "mesh/mesh.h"
#include "volumes/grid_field.h"

namespace octomesh {

struct SurfaceErrorStats {
  std::size_t samples = 0;        // points evaluated: used mesh points + faces
  double median = 0.0;            // voxels (the lower median for an even count)
  double max = 0.0;               // voxels; +infinity when some sample has grad f = 0 and f != iso
  std::size_t zero_gradient = 0;  // samples where grad f = 0 (counted 0 when f = iso there)
};

/// The error statistics of the mesh's triangles and quads against `field` at `iso` (see above).
/// Mesh points are in physical coordinates (mm). Parallel with TBB.
/// Throws InputError when the mesh has no triangle or quad, or when a face refers to a point
/// index outside [0, points.size()).
SurfaceErrorStats surface_error(const Mesh& mesh, const GridField& field, double iso);

}  // namespace octomesh
