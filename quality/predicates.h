// Exact geometric predicates: orientation signs decided exactly for double inputs.
//
// Each predicate first evaluates its determinant in double precision together with a static
// forward error bound (Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast Robust
// Geometric Predicates", 1997: the "A" bounds of orient2d and orient3d). When the rounded value is
// larger than the bound its sign is the exact sign; otherwise the determinant is recomputed in
// exact rational arithmetic (GMP; every finite double converts to a rational exactly).
// The result is therefore the sign of the determinant of the exact input values, never a guess.
//
// Preconditions: all coordinates are finite (NaN or infinity give an unspecified sign).
// Nothing here throws. Safe to call from several threads at once.
#pragma once

#include <array>
#include <cstdint>

#include "mesh/mesh.h"

namespace octomesh {

/// Sign (+1, 0, -1) of dot((b - a) x (c - a), d - a): +1 when d lies on the side the normal of the
/// counter-clockwise triangle (a, b, c) points to. Equals the sign of a tetrahedron's volume in
/// the Mesh orientation convention (positive tet (a, b, c, d)).
int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// Sign (+1, 0, -1) of (b - a) x (c - a) in 2D: +1 when a, b, c turn counter-clockwise.
int orient2d(const double a[2], const double b[2], const double c[2]);

/// Sign of the `axis` component (0 = x, 1 = y, 2 = z) of the normal (b - a) x (c - a), decided
/// exactly. It is orient2d on the projection onto the coordinates ((axis + 1) % 3, (axis + 2) % 3),
/// so a triangle whose normal has a positive `axis` component projects counter-clockwise.
/// Precondition: 0 <= axis <= 2.
int orient2d_projected(const Vec3& a, const Vec3& b, const Vec3& c, int axis);

/// The coordinate axis along which the normal (b - a) x (c - a) has the largest absolute
/// component, compared exactly; ties go to the lowest axis. For a degenerate triangle (all three
/// components zero) returns 2. Projecting along this axis never collapses a non-degenerate
/// triangle, and coplanar triangles (same plane) share a valid projection axis this way.
int dominant_normal_axis(const Vec3& a, const Vec3& b, const Vec3& c);

/// True when a, b and c lie on one line (exactly; includes repeated points).
bool collinear(const Vec3& a, const Vec3& b, const Vec3& c);

/// True when p lies strictly between a and b on the segment ab (exactly; not at an endpoint).
/// False when a == b.
bool strictly_inside_segment(const Vec3& p, const Vec3& a, const Vec3& b);

/// True when p lies in the plane of the non-degenerate triangle (a, b, c) and strictly inside it
/// (not on its edges or corners), decided exactly. False for a degenerate triangle.
bool strictly_inside_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

/// The Verdict corner tetrahedra of a hexahedron in VTK order: row i is (i, n1, n2, n3), the
/// corner and its three neighbours ordered so that the corner Jacobian det[n1 - i, n2 - i, n3 - i]
/// is positive for a valid hex (and equals 1 at every corner of the unit cube).
inline constexpr std::array<std::array<int, 4>, 8> kHexCornerTets = {{{0, 1, 3, 4},
                                                                      {1, 2, 0, 5},
                                                                      {2, 3, 1, 6},
                                                                      {3, 0, 2, 7},
                                                                      {4, 7, 5, 0},
                                                                      {5, 4, 6, 1},
                                                                      {6, 5, 7, 2},
                                                                      {7, 6, 4, 3}}};

/// Exact orientation of a hexahedron (VTK order) from its 8 corner tets: +1 when all are
/// positive, -1 when any is negative, 0 when none is negative and some are flat.
int hex_orientation(const std::array<Vec3, 8>& corners);

}  // namespace octomesh
