// Exact geometric predicates: orientation signs decided exactly for double inputs.
//
// Each predicate first evaluates its determinant in double precision together with a static
// forward error bound (Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast Robust
// Geometric Predicates", 1997: the "A" bounds of orient2d and orient3d). When the rounded value is
// larger than the bound its sign is the exact sign; otherwise the determinant is recomputed
// exactly: with floating-point expansions (the same paper, sections 2.3 to 2.6) when the
// coordinate differences are exact doubles of moderate magnitude (the usual case: nearby points),
// else with 128-bit integers when the inputs are small multiples of one power of two, else in
// exact integer arithmetic (GMP; every finite double is an integer times a power of two).
// The result is therefore the sign of the determinant of the exact input values, never a guess.
//
// Preconditions: all coordinates are finite (NaN or infinity give an unspecified sign).
// Nothing here throws. Safe to call from several threads at once.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "mesh/mesh.h"

namespace octomesh {

namespace detail {
// Shewchuk's static relative bound for the double evaluation of orient3d below (half an ulp of
// 1.0 is 2^-53), and an absolute slack covering gradual underflow in the products.
inline constexpr double kOrient3dBound = (7.0 + 56.0 * 0x1p-53) * 0x1p-53;
inline constexpr double kUnderflowSlack = 1e-300;
// The exact stages of orient3d (predicates.cpp).
int orient3d_exact_sign(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);
}  // namespace detail

/// Sign (+1, 0, -1) of dot((b - a) x (c - a), d - a): +1 when d lies on the side the normal of the
/// counter-clockwise triangle (a, b, c) points to. Equals the sign of a tetrahedron's volume in
/// the Mesh orientation convention (positive tet (a, b, c, d)).
/// Inline: the filter is a few dozen flops, and calls sharing a, b, c share their subexpressions.
inline int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const double ux = b.x() - a.x(), uy = b.y() - a.y(), uz = b.z() - a.z();
  const double wx = c.x() - a.x(), wy = c.y() - a.y(), wz = c.z() - a.z();
  const double tx = d.x() - a.x(), ty = d.y() - a.y(), tz = d.z() - a.z();
  const double p1 = uy * wz, p2 = uz * wy;
  const double p3 = uz * wx, p4 = ux * wz;
  const double p5 = ux * wy, p6 = uy * wx;
  const double det = tx * (p1 - p2) + ty * (p3 - p4) + tz * (p5 - p6);
  const double permanent = (std::fabs(p1) + std::fabs(p2)) * std::fabs(tx) +
                           (std::fabs(p3) + std::fabs(p4)) * std::fabs(ty) +
                           (std::fabs(p5) + std::fabs(p6)) * std::fabs(tz);
  const double bound = detail::kOrient3dBound * permanent + detail::kUnderflowSlack;
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return detail::orient3d_exact_sign(a, b, c, d);
}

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
