// Riemannian metric fields for anisotropic adaptation (seeds/000 "metric spaces", seeds/004
// "metric lengths, interpolation, gradation").
//
// A metric is a symmetric positive definite 3x3 tensor M; the length of a vector v in it is
// sqrt(v^T M v), so a size h along a unit direction u means u^T M u = 1 / h^2. A mesh is "unit"
// for a field M(x) when its edges have metric length close to 1 (in [1/sqrt(2), sqrt(2)]).
// Units: coordinates in mm, sizes in mm, metric entries in 1/mm^2.
//
// Storage: 6 values per vertex in the order of Medit .sol files (mmg's convention):
// (m11, m12, m22, m13, m23, m33).
// Functions here are pure and thread-safe. Functions taking a matrix expect it symmetric positive
// definite (checked where stated); they do not throw otherwise.
#pragma once

#include <Eigen/Core>
#include <array>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "mesh/mesh.h"

namespace octomesh {

using Mat3 = Eigen::Matrix3d;
/// (m11, m12, m22, m13, m23, m33), the Medit .sol order of a symmetric 3x3 tensor.
using SymTensor6 = std::array<double, 6>;

SymTensor6 to_sym6(const Mat3& m);
Mat3 from_sym6(const SymTensor6& s);

/// True when `m` is symmetric (to 1e-12 relative) with all eigenvalues > 0 and finite.
bool is_spd(const Mat3& m);

/// The metric with sizes h[i] (mm, > 0) along the orthonormal columns of `axes`:
/// M = axes diag(1/h0^2, 1/h1^2, 1/h2^2) axes^T.
Mat3 metric_from_sizes(const Mat3& axes, const Eigen::Vector3d& h);

/// Isotropic metric of size h (mm, > 0): I / h^2.
Mat3 isotropic_metric(double h);

/// Matrix logarithm / exponential of a symmetric matrix through its eigen-decomposition
/// (log needs SPD input; exp returns SPD for any symmetric input).
Mat3 metric_log(const Mat3& m);
Mat3 metric_exp(const Mat3& s);
/// The same exponential through the closed-form (trigonometric) eigen-solver of a symmetric 3x3
/// matrix, several times faster. Less accurate when two eigenvalues nearly coincide: over 10^6
/// random log-metrics with eigenvalues in [-2, 14] the relative error of the quadratic form
/// (|M^-1/2 (M_fast - M) M^-1/2|) stayed below 2e-5. The adapter uses it for tet qualities and
/// interpolated metrics; measurements (metric_mesh_stats) use metric_exp.
Mat3 metric_exp_fast(const Mat3& s);

/// Log-Euclidean interpolation: exp(sum_i w_i log M_i) for weights summing to 1 (not checked;
/// any non-negative weights give an SPD result). `logs` are log M_i (from metric_log).
/// Precondition: logs.size() == weights.size() >= 1.
Mat3 interpolate_log_euclidean(const std::vector<Mat3>& logs, const std::vector<double>& weights);

/// Length of the vector e in the constant metric M: sqrt(e^T M e).
double metric_norm(const Mat3& m, const Vec3& e);

/// Length of the edge a->b (e = b - a) when the metric varies along it so that the local size
/// changes geometrically between the endpoints (seeds/004): with la = |e|_Ma, lb = |e|_Mb,
/// L = (la - lb) / ln(la / lb), and L = la when la == lb (the limit; used when
/// |la - lb| <= kMetricLengthEqual * la).
double edge_length_geometric(double la, double lb);
double edge_length(const Vec3& a, const Vec3& b, const Mat3& ma, const Mat3& mb);

/// Parameter t in (0, 1) of the point of the edge a->b that halves its metric length under the
/// same geometric variation: t = ln((1 + r) / 2) / ln r with r = lb / la (t = 1/2 when r = 1).
double edge_metric_midpoint(double la, double lb);

/// Signed volume of the tet (p0, p1, p2, p3) in the constant metric M: sqrt(det M) * volume.
double tet_volume_in_metric(const std::array<Vec3, 4>& p, const Mat3& m);

/// Mean-ratio quality of the tet in the constant metric M:
/// Q = 12 (3 |V_M|)^(2/3) / (sum of the 6 squared metric edge lengths), with the sign of V.
/// Q = 1 for the regular tet of the metric (unit in M), 0 for a flat tet, < 0 for an inverted one.
/// It equals quality/metrics.h's Joe-Liu mean_ratio when M = I.
double tet_quality_in_metric(const std::array<Vec3, 4>& p, const Mat3& m);

/// Intersection of two metrics by simultaneous reduction: with P the matrix whose columns p_i are
/// the eigenvectors of M1^-1 M2 (a basis orthogonal for both metrics),
/// M = P^-T diag(max(p_i^T M1 p_i, p_i^T M2 p_i)) P^-1. Its unit ball lies inside both unit balls
/// (it asks for the smaller size in every direction of the common basis); M (x) M = M; two
/// isotropic inputs give the isotropic metric of the smaller size.
Mat3 intersect_metrics(const Mat3& m1, const Mat3& m2);

/// Bounds on a metric: its sizes (eigenvalues^-1/2) are clamped to [hmin, hmax] (mm) and then the
/// small eigenvalues raised so that sqrt(lambda_max / lambda_min) <= max_aniso.
/// Preconditions: 0 < hmin <= hmax, max_aniso >= 1 (throws InputError otherwise).
Mat3 bound_metric(const Mat3& m, double hmin, double hmax, double max_aniso);

/// A metric field: one metric per mesh vertex.
using MetricField = std::vector<Mat3>;

/// An analytic metric field M(x).
using MetricFunction = std::function<Mat3(const Vec3&)>;

/// The UGAWG analytic metrics (Ibanez et al. 2017; see ANCHORS.md), on the unit cube:
/// linear:  diag(1/0.1^2, 1/0.1^2, 1/hz^2), hz = 0.001 + 2 (0.1 - 0.001) |z - 0.5|;
/// polar-1: R(t) diag(1/hr^2, 1/ht^2, 1/hz^2) R(t)^T, r = sqrt(x^2 + y^2), t = atan2(y, x),
///          hr = 0.001 + 2 (0.1 - 0.001) |r - 0.5|, ht = hz = 0.1;
/// polar-2: as polar-1 with d = min(10 |r - 0.5|, 1), ht = 0.1 d + 0.025 (1 - d).
/// R(t) has columns (cos t, sin t, 0), (-sin t, cos t, 0), (0, 0, 1).
Mat3 ugawg_linear(const Vec3& x);
Mat3 ugawg_polar1(const Vec3& x);
Mat3 ugawg_polar2(const Vec3& x);

/// The analytic metric named "linear", "polar1" or "polar2" (also accepted with a "ugawg-"
/// prefix and "polar-1"/"polar-2"). Throws InputError naming the value and the accepted names.
MetricFunction ugawg_metric(const std::string& name);

/// M(x) at every point of the mesh.
MetricField evaluate_metric(const Mesh& mesh, const MetricFunction& f);

/// The distinct edges of the tets of `mesh` as (low id, high id), sorted.
std::vector<std::pair<std::int32_t, std::int32_t>> tet_edges(const Mesh& mesh);

/// Gradation control (seeds/004; Alauzet's metric-space propagation): along every edge pq the
/// metric M_p propagated to q is M_p scaled by (1 + |pq|_Mp ln beta)^-2, and M_q is replaced by
/// intersect(M_q, propagated). Sweeps over the edges in both directions until no metric changes by
/// more than kMetricGradationChange (relative, Frobenius) or `max_sweeps` sweeps were done.
/// Afterwards sizes grow by at most a factor of about beta per unit of metric length along edges.
/// Returns the number of sweeps done. Throws InputError if beta < 1 or field.size() differs from
/// mesh.points.size().
int apply_gradation(const Mesh& mesh, MetricField& field, double beta, int max_sweeps = 20);

/// Statistics of a mesh in a metric field (the UGAWG scores).
struct MetricMeshStats {
  std::int64_t tets = 0, edges = 0;
  double unit_edge_share = 0;  // edges with metric length in [1/sqrt(2), sqrt(2)]
  double min_length = 0, max_length = 0, mean_length = 0;
  double min_quality = 0, mean_quality = 0;  // mean ratio in the log-Euclidean mean metric
};

/// Edge lengths (edge_length) and tet qualities (tet_quality_in_metric with the log-Euclidean
/// mean of the 4 vertex metrics) of the tets of `mesh`.
/// Throws InputError if field.size() != mesh.points.size().
MetricMeshStats metric_mesh_stats(const Mesh& mesh, const MetricField& field);

}  // namespace octomesh
