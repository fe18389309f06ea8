// Metrics from the Hessian of a scalar field (seeds/000 "Lp-optimal metric"; seeds/002 "metric
// from error estimates").
//
// Hessian recovery: a least-squares quadratic fit around every vertex, exact when the field is a
// quadratic polynomial (its Hessian is recovered to rounding wherever the fit's points span the
// quadratics; every vertex of a conforming tet mesh qualifies once the fit is widened to the
// second ring where the first is too small).
//  - On the mesh: the values at the vertices; around vertex v the fit
//    u(w) - u(v) = g . d + d^T H d / 2 (d = x_w - x_v) over the vertices within one edge of v, or
//    two edges when one gives fewer than kHessianMinPoints points or a rank below 9.
//  - From an image: the voxels of the (2r+1)^3 window around the voxel nearest to the point
//    (shifted inside the image at its border), fitted by c + g . d + d^T H d / 2 with d the
//    voxel's physical offset (mm), so the fit is the same at every voxel and is computed once.
//
// The Lp-optimal metric of complexity N (seeds/000):
//   M_Lp(x) = D det|H(x)|^(-1/(2p+3)) |H(x)|,  D = N^(2/3) (int det|H|^(p/(2p+3)))^(-2/3),
// with |H| = R |Lambda| R^T. Its complexity C(M) = int sqrt(det M) is N. Integrals over the mesh
// are vertex-lumped: each tet gives a quarter of its volume to each of its vertices. Eigenvalues
// of |H| are floored at eigen_floor times the largest over the mesh (so that M is definite where
// the field is locally linear), and with sizes bounded to [hmin, hmax] the scale D is found by
// bisection so that the bounded metric still has complexity N.
#pragma once

#include <vector>

#include "mesh/mesh.h"
#include "quality/adapt/metric.h"
#include "volumes/volume.h"

namespace octomesh {

inline constexpr int kHessianMinPoints = 12;

/// Hessians of the field `values` (one per point of `mesh`) at the points used by its tets
/// (others get zero). Throws InputError if values.size() != mesh.points.size(), the mesh has no
/// tets, or some vertex's second ring does not span the quadratics.
std::vector<Mat3> recover_hessian(const Mesh& mesh, const std::vector<double>& values);

/// Hessians (per mm^2, physical frame) of the image intensity at `points` (physical, mm), from the
/// window of radius `radius` voxels (>= 1). Throws InputError for a label image, radius < 1, or an
/// image smaller than the window along some axis.
std::vector<Mat3> image_hessian(const Volume& volume, const std::vector<Vec3>& points,
                                int radius = 2);

/// Vertex-lumped volumes: a quarter of every tet's volume to each of its 4 vertices.
std::vector<double> lumped_volumes(const Mesh& mesh);

/// C(M) = sum over the points of lumped volume * sqrt(det M).
/// Throws InputError if field.size() != mesh.points.size().
double metric_complexity(const Mesh& mesh, const MetricField& field);

struct LpOptions {
  double complexity = 0;     // N > 0
  double norm = 2;           // p >= 1
  double hmin = 0, hmax = 0; // size bounds (mm); 0: none
  double eigen_floor = 1e-6; // relative floor of |lambda|
};

/// The Lp-optimal metric of complexity N for the Hessians `h` at the points of `mesh`.
/// Throws InputError for N <= 0, p < 1, hmin > hmax, a negative bound, a Hessian that is zero
/// everywhere, or a complexity out of reach within [hmin, hmax] (the message gives the range).
MetricField lp_metric(const Mesh& mesh, const std::vector<Mat3>& h, const LpOptions& options);

}  // namespace octomesh
