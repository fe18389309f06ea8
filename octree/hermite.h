// Hermite data on the edges of a sampling grid: where the isosurface {value = iso} crosses an
// edge, and the surface normal there. Index coordinates (voxels) throughout.
// Sign convention: a sample is inside when value >= iso (a sample equal to iso is inside); an
// edge is a sign-change edge when exactly one of its two samples is inside.
#pragma once

#include "volumes/grid_field.h"

namespace octomesh {

/// True when the sample counts as inside (value >= iso; NaN is outside).
inline bool is_inside(double value, double iso) { return value >= iso; }

/// Root t in [0, 1] of the linear interpolant f0 + t (f1 - f0) = iso.
/// \pre is_inside(f0, iso) != is_inside(f1, iso). Rounding is clamped into [0, 1].
/// (Inline: the uniform contourer calls it for every crossing.)
inline double linear_crossing(double f0, double f1, double iso) {
  const double t = (iso - f0) / (f1 - f0);
  if (!(t >= 0.0)) return 0.0;  // also catches NaN
  return t < 1.0 ? t : 1.0;
}

/// A crossing of an edge: position (index coordinates) and unit normal, the normalised gradient
/// of the field there (it points towards larger values, i.e. into the solid); zero when the
/// gradient vanishes or is not finite.
struct HermiteSample {
  Vec3 point;
  Vec3 normal;
};

/// Parameter t in [0, 1] of the crossing on the grid edge from vertex v to v + e_axis, where
/// f0 = field.sample(v) and f1 = field.sample(v + e_axis).
/// Stored data (field.dense() != nullptr): the exact root of the linear interpolant along the
/// edge (the trilinear interpolant restricted to an edge is linear). Computed fields: at most
/// 2 tol::kHermiteRefineSteps evaluations of field.value along the edge, the first at that root,
/// then secant steps through the last two evaluated points, or, where such a step would leave
/// the bracket, the bracket's regula falsi step (Illinois variant); a bisection instead of any
/// step not below half the one before (kinks, flat stretches); stopping when the next step would
/// move the estimate by less than tol::kHermiteRefineWidth voxels (or the bracket is narrower
/// than that). A smooth field takes about 3 evaluations a crossing (the gyroid at 64^3: 3.23,
/// every root within 1e-9 voxel; tests/octree_hermite_refine.cpp).
/// The bracket keeps the signs of the stored samples, so the result always lies on the edge.
/// \pre axis in {0, 1, 2}; both vertices in the grid; is_inside(f0, iso) != is_inside(f1, iso).
double edge_crossing_parameter(const GridField& field, const Index3& v, int axis, double f0,
                               double f1, double iso);

/// The Hermite sample of that crossing: point v + t e_axis and the normalised field.gradient at
/// it. Same preconditions as edge_crossing_parameter.
HermiteSample edge_crossing(const GridField& field, const Index3& v, int axis, double f0, double f1,
                            double iso);

}  // namespace octomesh
