// Uniform (voxel-level) dual contouring: the fast path behind extract_surface.
#pragma once

#include "contour/surface.h"

namespace octomesh {

/// Uniform dual contouring of {value = iso}; the contract is extract_surface's (contour/surface.h)
/// with options.adaptive ignored. `stats` may be null.
Mesh uniform_dual_contour(const GridField& field, const SurfaceOptions& options,
                          SurfaceStats* stats);

/// The diagonal to split the quad (a, b, c, d) along: 0 for a-c (triangles abc, acd), 1 for b-d
/// (triangles abd, bcd). A diagonal whose two triangles fold (normals at more than 90 degrees) is
/// avoided when the other does not fold; otherwise the larger minimum angle wins (ties: 0).
int better_diagonal(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

}  // namespace octomesh
