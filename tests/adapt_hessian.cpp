// Hessian recovery (mesh values and image intensities) and the Lp-optimal metric of complexity N
// (quality/adapt/hessian.h), against analytic values.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "common/errors.h"
#include "quality/adapt/adapt.h"
#include "quality/adapt/hessian.h"
#include "quality/adapt/metric.h"

namespace octomesh {
namespace {

// A 6^3 Kuhn cube of [0,1]^3 whose interior points are moved by up to 0.3 of a cell (the tets
// stay positive), so the fits see an unstructured neighbourhood.
Mesh jittered_cube(int n) {
  Mesh m = cube_mesh(n);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  for (auto& p : m.points) {
    for (int a = 0; a < 3; ++a) {
      if (p[a] > 0 && p[a] < 1) p[a] += u(rng) / n;
    }
  }
  return m;
}

Mat3 rotation() { return Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix(); }

TEST(AdaptHessian, QuadraticFieldIsRecoveredExactlyAtEveryVertex) {
  const Mesh m = jittered_cube(6);
  Mat3 h;
  h << 6, 1, -1.5, 1, 1, 0.7, -1.5, 0.7, -4;
  std::vector<double> u;
  for (const auto& p : m.points) u.push_back(1 + 2 * p.x() - p.y() + 0.5 * p.dot(h * p));
  const auto rec = recover_hessian(m, u);
  ASSERT_EQ(rec.size(), m.points.size());
  double worst = 0;
  for (const auto& r : rec) worst = std::max(worst, (r - h).cwiseAbs().maxCoeff());
  EXPECT_LE(worst, 1e-10);
}

TEST(AdaptHessian, CubicFieldErrorShrinksWithTheMesh) {
  // u = x^3 + y^2 z: H = [[6x, 0, 0], [0, 2z, 2y], [0, 2y, 0]]. On the jittered (not centrally
  // symmetric) neighbourhoods the least-squares fit's error is first order in h at interior
  // vertices (root mean square); halving h must at least divide it by 1.6. (On the plain Kuhn grid the stencil is
  // centrally symmetric and a cubic's Hessian comes out exact.)
  double err[2];
  for (int level = 0; level < 2; ++level) {
    const Mesh m = jittered_cube(level == 0 ? 4 : 8);
    std::vector<double> u;
    for (const auto& p : m.points) u.push_back(p.x() * p.x() * p.x() + p.y() * p.y() * p.z());
    const auto rec = recover_hessian(m, u);
    double sum = 0;
    int count = 0;
    for (size_t i = 0; i < m.points.size(); ++i) {
      const Vec3& p = m.points[i];
      if (p.minCoeff() <= 0 || p.maxCoeff() >= 1) continue;
      Mat3 h;
      h << 6 * p.x(), 0, 0, 0, 2 * p.z(), 2 * p.y(), 0, 2 * p.y(), 0;
      sum += (rec[i] - h).squaredNorm();
      ++count;
    }
    err[level] = std::sqrt(sum / count);  // root mean square over the interior vertices
  }
  EXPECT_GT(err[1], 1e-6);
  EXPECT_GE(err[0] / err[1], 1.6) << err[0] << " " << err[1];
  const Mesh kuhn = cube_mesh(6);
  std::vector<double> u;
  for (const auto& p : kuhn.points) u.push_back(p.x() * p.x() * p.x() + p.y() * p.y() * p.z());
  const auto rec = recover_hessian(kuhn, u);
  for (size_t i = 0; i < kuhn.points.size(); ++i) {
    const Vec3& p = kuhn.points[i];
    if (p.minCoeff() <= 0 || p.maxCoeff() >= 1) continue;
    Mat3 h;
    h << 6 * p.x(), 0, 0, 0, 2 * p.z(), 2 * p.y(), 0, 2 * p.y(), 0;
    EXPECT_LE((rec[i] - h).cwiseAbs().maxCoeff(), 1e-9) << p.transpose();
  }
}

TEST(AdaptHessian, RecoveryRefusesWrongSizes) {
  const Mesh m = cube_mesh(2);
  EXPECT_THROW(recover_hessian(m, std::vector<double>(3, 0.0)), InputError);
  EXPECT_THROW(recover_hessian(Mesh{}, {}), InputError);
}

// An image holding an integer quadratic of the voxel index (exact in float), on a grid with
// anisotropic power-of-two spacing and an axis flip: the physical Hessian is exact.
TEST(AdaptHessian, ImageHessianIsExactOnAQuadraticImage) {
  Volume v;
  v.geometry.dims = {20, 17, 15};
  v.geometry.spacing = Vec3(0.5, 2.0, 1.0);
  v.geometry.origin = Vec3(-3, 4, 10);
  v.geometry.direction << 1, 0, 0, 0, -1, 0, 0, 0, 1;
  v.values.resize(static_cast<size_t>(v.geometry.sample_count()));
  // u = i^2 - 3 j k + 2 k^2 + 5 i j + 7 j (index space).
  Mat3 hi;
  hi << 2, 5, 0, 5, 0, -3, 0, -3, 4;
  for (std::int64_t k = 0; k < 15; ++k) {
    for (std::int64_t j = 0; j < 17; ++j) {
      for (std::int64_t i = 0; i < 20; ++i) {
        v.values[static_cast<size_t>(v.geometry.flat_index(i, j, k))] =
            static_cast<float>(i * i - 3 * j * k + 2 * k * k + 5 * i * j + 7 * j);
      }
    }
  }
  // x = origin + J idx with J = direction * diag(spacing): H_phys = J^-T H_idx J^-1.
  const Mat3 j = v.geometry.direction * v.geometry.spacing.asDiagonal();
  const Mat3 jinv = j.inverse();
  const Mat3 expected = jinv.transpose() * hi * jinv;
  std::vector<Vec3> pts;
  for (const Vec3& idx : {Vec3(0, 0, 0), Vec3(9.3, 8.1, 7.7), Vec3(19, 16, 14), Vec3(2.6, 15, 1)}) {
    pts.push_back(v.geometry.to_physical(idx));
  }
  const auto h = image_hessian(v, pts, 2);
  for (const auto& x : h) EXPECT_LE((x - expected).cwiseAbs().maxCoeff(), 1e-9) << x;
  EXPECT_THROW(image_hessian(v, pts, 0), InputError);
  EXPECT_THROW(image_hessian(v, pts, 8), InputError);  // a 17-sample window > 15 samples
}

TEST(AdaptHessian, LpMetricOfAConstantHessianMatchesTheHandFormula) {
  // Constant H on the unit cube (volume 1): D = N^(2/3) det|H|^(-2p/(3(2p+3))), so
  // M = N^(2/3) det|H|^(-1/3) |H| for every p, and C(M) = N.
  const Mesh m = jittered_cube(5);
  const Mat3 r = rotation();
  const Mat3 h = r * Vec3(6, -2, 0.5).asDiagonal() * r.transpose();
  const Mat3 habs = r * Vec3(6, 2, 0.5).asDiagonal() * r.transpose();
  std::vector<double> u;
  for (const auto& p : m.points) u.push_back(0.5 * p.dot(h * p) - p.z());
  const auto rec = recover_hessian(m, u);
  for (double p : {1.0, 2.0, 4.0}) {
    LpOptions o;
    o.complexity = 5000;
    o.norm = p;
    const MetricField f = lp_metric(m, rec, o);
    const Mat3 expected = std::pow(5000.0, 2.0 / 3.0) * std::pow(6.0, -1.0 / 3.0) * habs;
    double worst = 0;
    for (const auto& x : f) worst = std::max(worst, (x - expected).norm() / expected.norm());
    EXPECT_LE(worst, 1e-9) << "p " << p;
    EXPECT_NEAR(metric_complexity(m, f), 5000.0, 5000.0 * 1e-9) << "p " << p;
  }
}

TEST(AdaptHessian, BoundedLpMetricKeepsTheComplexityAndTheSizes) {
  // u = exp(3x) + y^4 + x z^2: the Hessian varies by orders of magnitude, so both bounds act.
  const Mesh m = jittered_cube(8);
  std::vector<Mat3> h;
  for (const auto& p : m.points) {
    Mat3 x;
    x << 9 * std::exp(3 * p.x()), 0, 2 * p.z(), 0, 12 * p.y() * p.y(), 0, 2 * p.z(), 0,
        2 * p.x();
    h.push_back(x);
  }
  LpOptions o;
  o.complexity = 20000;
  o.norm = 2;
  o.hmin = 0.02;
  o.hmax = 0.2;
  const MetricField f = lp_metric(m, h, o);
  EXPECT_NEAR(metric_complexity(m, f), 20000.0, 20000.0 * 1e-9);
  int at_hmin = 0, at_hmax = 0;
  for (const auto& x : f) {
    Eigen::SelfAdjointEigenSolver<Mat3> es(x);
    const Eigen::Vector3d ev = es.eigenvalues();
    EXPECT_GE(ev.minCoeff(), (1 / (0.2 * 0.2)) * (1 - 1e-12));
    EXPECT_LE(ev.maxCoeff(), (1 / (0.02 * 0.02)) * (1 + 1e-12));
    at_hmax += ev.minCoeff() <= (1 / (0.2 * 0.2)) * (1 + 1e-9);
    at_hmin += ev.maxCoeff() >= (1 / (0.02 * 0.02)) * (1 - 1e-9);
  }
  EXPECT_GT(at_hmax, 0);  // the bound on large sizes is active somewhere
  // Unbounded, the same N gives another metric with the same complexity.
  o.hmin = o.hmax = 0;
  EXPECT_NEAR(metric_complexity(m, lp_metric(m, h, o)), 20000.0, 20000.0 * 1e-9);
  // Out of reach: all at hmax is 1 / 0.2^3 = 125 > 100.
  o.complexity = 100;
  o.hmin = 0.02;
  o.hmax = 0.2;
  EXPECT_THROW(lp_metric(m, h, o), InputError);
  o.complexity = 2e5;  // all at hmin is 125000 < 2e5
  EXPECT_THROW(lp_metric(m, h, o), InputError);
}

TEST(AdaptHessian, LpMetricRefusesBadInput) {
  const Mesh m = cube_mesh(2);
  const std::vector<Mat3> zero(m.points.size(), Mat3::Zero());
  LpOptions o;
  o.complexity = 100;
  EXPECT_THROW(lp_metric(m, zero, o), InputError);  // a linear field: no curvature
  const std::vector<Mat3> id(m.points.size(), Mat3::Identity());
  o.complexity = 0;
  EXPECT_THROW(lp_metric(m, id, o), InputError);
  o.complexity = 100;
  o.norm = 0.5;
  EXPECT_THROW(lp_metric(m, id, o), InputError);
  o.norm = 2;
  o.hmin = 0.5;
  o.hmax = 0.1;
  EXPECT_THROW(lp_metric(m, id, o), InputError);
}

}  // namespace
}  // namespace octomesh
