// Metric fields: lengths, interpolation, intersection, bounds, gradation and the UGAWG metrics,
// against values computed by hand.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "common/errors.h"
#include "quality/adapt/adapt.h"
#include "quality/adapt/metric.h"
#include "quality/metrics.h"

namespace octomesh {
namespace {

Mat3 diag(double a, double b, double c) { return Eigen::Vector3d(a, b, c).asDiagonal(); }

Mat3 random_spd(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1), e(-3, 3);
  const Mat3 q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  return q * Eigen::Vector3d(std::exp(e(rng)), std::exp(e(rng)), std::exp(e(rng))).asDiagonal() *
         q.transpose();
}

double min_eigenvalue(const Mat3& m) {
  return Eigen::SelfAdjointEigenSolver<Mat3>(m).eigenvalues().minCoeff();
}

TEST(AdaptMetric, GeometricLengthClosedForm) {
  // la = 1, lb = 2: L = (1 - 2) / ln(1/2) = 1 / ln 2.
  EXPECT_NEAR(edge_length_geometric(1.0, 2.0), 1.0 / std::log(2.0), 1e-15);
  EXPECT_DOUBLE_EQ(edge_length_geometric(3.0, 3.0), 3.0);
  // Isotropic sizes 0.1 and 0.2 along a unit edge: la = 10, lb = 5, L = 5 / ln 2.
  const double l =
      edge_length(Vec3(0, 0, 0), Vec3(1, 0, 0), isotropic_metric(0.1), isotropic_metric(0.2));
  EXPECT_NEAR(l, 5.0 / std::log(2.0), 1e-12);
  // The closed form is the integral of 1 / h(t) for h(t) = 0.1^(1-t) 0.2^t (Simpson, 2000 steps).
  const int n = 2000;
  double sum = 0;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const double w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
    sum += w / (std::pow(0.1, 1 - t) * std::pow(0.2, t));
  }
  EXPECT_NEAR(sum / (3.0 * n), l, 1e-10);
  // Anisotropic: the length of e in M is sqrt(e^T M e).
  EXPECT_NEAR(metric_norm(diag(100, 1, 1e4), Vec3(0.1, 2, 0.01)), std::sqrt(1.0 + 4.0 + 1.0),
              1e-14);
}

TEST(AdaptMetric, MetricMidpointHalvesTheLength) {
  // la = 1, lb = 2: t = ln(3/2) / ln 2; the length from a to t is la (r^t - 1) / ln r = 0.5 / ln 2.
  const double t = edge_metric_midpoint(1.0, 2.0);
  EXPECT_NEAR(t, std::log(1.5) / std::log(2.0), 1e-15);
  EXPECT_NEAR((std::pow(2.0, t) - 1.0) / std::log(2.0), 0.5 * edge_length_geometric(1, 2), 1e-14);
  EXPECT_DOUBLE_EQ(edge_metric_midpoint(4.0, 4.0), 0.5);
}

TEST(AdaptMetric, LogEuclideanInterpolation) {
  // Halfway between I and 4 I is the geometric mean 2 I.
  const Mat3 m = interpolate_log_euclidean(
      {metric_log(Mat3::Identity()), metric_log(4 * Mat3::Identity())}, {0.5, 0.5});
  EXPECT_NEAR((m - 2 * Mat3::Identity()).norm(), 0, 1e-13);
  // Sizes interpolate geometrically: h = 0.001 and 0.1 along z give 0.01 at the middle.
  const Mat3 a = diag(100, 100, 1e6), b = diag(100, 100, 100);
  const Mat3 c = interpolate_log_euclidean({metric_log(a), metric_log(b)}, {0.5, 0.5});
  EXPECT_NEAR(c(2, 2), 1e4, 1e-8);
  EXPECT_NEAR(c(0, 0), 100, 1e-10);
  std::mt19937 rng(7);
  const Mat3 r = random_spd(rng);
  EXPECT_NEAR((metric_exp(metric_log(r)) - r).norm() / r.norm(), 0, 1e-13);
}

TEST(AdaptMetric, Intersection) {
  EXPECT_NEAR(
      (intersect_metrics(isotropic_metric(1), isotropic_metric(0.5)) - 4 * Mat3::Identity()).norm(),
      0, 1e-12);
  EXPECT_NEAR((intersect_metrics(diag(1, 100, 1), diag(100, 1, 1)) - diag(100, 100, 1)).norm(), 0,
              1e-10);
  std::mt19937 rng(3);
  for (int i = 0; i < 50; ++i) {
    const Mat3 m1 = random_spd(rng), m2 = random_spd(rng);
    const Mat3 r = intersect_metrics(m1, m2);
    // R asks for sizes no larger than either metric: R - M1 and R - M2 are positive semidefinite.
    const double scale = std::max(m1.norm(), m2.norm());
    EXPECT_GE(min_eigenvalue(r - m1), -1e-9 * scale);
    EXPECT_GE(min_eigenvalue(r - m2), -1e-9 * scale);
    // ... and in the common eigenbasis it is the larger of the two: det R <= det M1 + det M2 ...
    // idempotent:
    EXPECT_NEAR((intersect_metrics(m1, m1) - m1).norm() / m1.norm(), 0, 1e-10);
  }
}

TEST(AdaptMetric, VolumeAndQualityInMetric) {
  const std::array<Vec3, 4> regular = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, std::sqrt(3) / 2, 0),
                                       Vec3(0.5, std::sqrt(3) / 6, std::sqrt(2.0 / 3.0))};
  EXPECT_NEAR(tet_quality_in_metric(regular, Mat3::Identity()), 1.0, 1e-14);
  EXPECT_NEAR(tet_volume_in_metric(regular, Mat3::Identity()), 1.0 / (6 * std::sqrt(2.0)), 1e-15);
  // The same tet squeezed by h = (0.1, 2, 0.001) is regular in diag(1/h^2).
  std::array<Vec3, 4> squeezed;
  const Vec3 h(0.1, 2, 0.001);
  for (int i = 0; i < 4; ++i) squeezed[i] = regular[i].cwiseProduct(h);
  const Mat3 m = diag(1 / (h[0] * h[0]), 1 / (h[1] * h[1]), 1 / (h[2] * h[2]));
  EXPECT_NEAR(tet_quality_in_metric(squeezed, m), 1.0, 1e-12);
  EXPECT_NEAR(tet_volume_in_metric(squeezed, m), 1.0 / (6 * std::sqrt(2.0)), 1e-12);
  // Inverted: negative. With M = I it is Verdict's mean ratio.
  std::swap(squeezed[0], squeezed[1]);
  EXPECT_NEAR(tet_quality_in_metric(squeezed, m), -1.0, 1e-12);
  const std::array<Vec3, 4> any = {Vec3(0, 0, 0), Vec3(1, 0.2, 0), Vec3(0.3, 0.8, 0.1),
                                   Vec3(0.2, 0.1, 0.5)};
  EXPECT_NEAR(tet_quality_in_metric(any, Mat3::Identity()), tet_metrics(any).mean_ratio, 1e-13);
}

TEST(AdaptMetric, Bounds) {
  // Sizes 1e-4, 1, 1e4 clamped to [0.01, 10] -> eigenvalues 1e4, 1, 0.01; anisotropy <= 100
  // raises 0.01 to 1e4 / 100^2 = 1.
  const Mat3 b = bound_metric(diag(1e8, 1, 1e-8), 0.01, 10, 100);
  EXPECT_NEAR((b - diag(1e4, 1, 1)).norm(), 0, 1e-8);
  EXPECT_THROW(bound_metric(Mat3::Identity(), 0, 1, 1), InputError);
  EXPECT_THROW(bound_metric(Mat3::Identity(), 1, 0.5, 1), InputError);
}

TEST(AdaptMetric, UgawgMetrics) {
  // linear: hz = 0.001 at z = 0.5 and 0.1 at z = 0; hx = hy = 0.1.
  EXPECT_NEAR((ugawg_linear(Vec3(0.3, 0.2, 0.5)) - diag(100, 100, 1e6)).norm(), 0, 1e-6);
  EXPECT_NEAR((ugawg_linear(Vec3(0.3, 0.2, 0.0)) - diag(100, 100, 100)).norm(), 0, 1e-9);
  // z = 0.75: hz = 0.001 + 2 0.099 0.25 = 0.0505.
  EXPECT_NEAR(ugawg_linear(Vec3(0, 0, 0.75))(2, 2), 1 / (0.0505 * 0.0505), 1e-9);
  // polar-1 on r = 0.5: radial size 0.001; at t = 0 radial = x, at t = pi/2 radial = y.
  EXPECT_NEAR((ugawg_polar1(Vec3(0.5, 0, 0.3)) - diag(1e6, 100, 100)).norm(), 0, 1e-6);
  EXPECT_NEAR((ugawg_polar1(Vec3(0, 0.5, 0.3)) - diag(100, 1e6, 100)).norm(), 0, 1e-6);
  // At 45 degrees the radial direction (1,1)/sqrt(2) has size hr: u^T M u = 1 / hr^2.
  const Vec3 u = Vec3(1, 1, 0).normalized();
  const double r = 0.8, hr = 0.001 + 2 * 0.099 * 0.3;
  EXPECT_NEAR(u.dot(ugawg_polar1(r * u) * u), 1 / (hr * hr), 1e-8);
  // polar-2: ht = 0.025 on r = 0.5 (d = 0), 0.1 for |r - 0.5| >= 0.1 (d = 1), and between:
  // r = 0.55: d = 0.5, ht = 0.0625.
  EXPECT_NEAR(ugawg_polar2(Vec3(0.5, 0, 0))(1, 1), 1600, 1e-9);
  EXPECT_NEAR(ugawg_polar2(Vec3(0.7, 0, 0))(1, 1), 100, 1e-9);
  EXPECT_NEAR(ugawg_polar2(Vec3(0.55, 0, 0))(1, 1), 1 / (0.0625 * 0.0625), 1e-9);
  EXPECT_THROW(ugawg_metric("cubic"), InputError);
  EXPECT_NO_THROW(ugawg_metric("ugawg-polar-2"));
}

TEST(AdaptMetric, GradationBoundsGrowth) {
  // A cube of 4^3 cells with size 0.001 at one corner and 1 elsewhere.
  const Mesh mesh = cube_mesh(4);
  MetricField field(mesh.points.size(), isotropic_metric(1.0));
  field[0] = isotropic_metric(0.001);
  const double beta = 1.5;
  const int sweeps = apply_gradation(mesh, field, beta);
  EXPECT_GE(sweeps, 1);
  EXPECT_LE(sweeps, 20);
  EXPECT_NEAR((field[0] - isotropic_metric(0.001)).norm() / field[0].norm(), 0, 1e-12);
  // Along every edge: M_q >= M_p / (1 + |pq|_Mp ln beta)^2 (to the sweep tolerance).
  for (const auto& [a, b] : tet_edges(mesh)) {
    for (int dir = 0; dir < 2; ++dir) {
      const int p = dir ? a : b, q = dir ? b : a;
      const double l = metric_norm(field[p], mesh.points[q] - mesh.points[p]);
      const double eta = 1 / ((1 + l * std::log(beta)) * (1 + l * std::log(beta)));
      EXPECT_GE(min_eigenvalue(field[q] - eta * field[p]), -2e-3 * field[q].norm());
    }
  }
  // The neighbour of the corner at distance 0.25: size 0.001 (1 + 250 ln 1.5) = 0.10237.
  const double h1 = 0.001 * (1 + 250 * std::log(1.5));
  EXPECT_NEAR(1 / std::sqrt(field[1](0, 0)), h1, 1e-3 * h1);
  EXPECT_THROW(apply_gradation(mesh, field, 0.5), InputError);
}

TEST(AdaptMetric, MeshStats) {
  // The 1^3 cube (6 tets) in the metric I: 19 edges... 7 distinct lengths: 12 cube edges (1),
  // 6 face diagonals (sqrt 2) and the main diagonal (sqrt 3).
  const Mesh mesh = cube_mesh(1);
  const auto s = metric_mesh_stats(mesh, MetricField(8, Mat3::Identity()));
  EXPECT_EQ(s.tets, 6);
  EXPECT_EQ(s.edges, 19);
  EXPECT_NEAR(s.unit_edge_share, 18.0 / 19.0, 1e-15);  // sqrt(2) is inside the band
  EXPECT_NEAR(s.max_length, std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(s.min_length, 1.0, 1e-15);
  // Every Kuhn tet has edges 1, 1, 1, sqrt2, sqrt2, sqrt3 and volume 1/6.
  const double q = 12 * std::cbrt(9.0 / 36.0) / (3 + 4 + 3);
  EXPECT_NEAR(s.min_quality, q, 1e-14);
  EXPECT_NEAR(s.mean_quality, q, 1e-14);
}

}  // namespace
}  // namespace octomesh
