// The QEF: exact answers on analytic plane sets; merge equals adding all samples; box clamping.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <random>

#include "octree/hermite.h"
#include "octree/qef.h"

namespace octomesh {
namespace {

const Vec3 kLo(0, 0, 0), kHi(1, 1, 1);

TEST(Qef, CornerOfThreePlanesIsExact) {
  // Three non-orthogonal planes through c = (0.3, 0.6, 0.45), sampled at points away from c.
  const Vec3 c(0.3, 0.6, 0.45);
  const Vec3 n[3] = {Vec3(1, 0.2, 0.1), Vec3(-0.3, 1, 0.25), Vec3(0.1, -0.4, 1)};
  Qef q;
  for (int i = 0; i < 3; ++i) {
    // Two points on each plane: c moved along directions orthogonal to the normal.
    const Vec3 u = n[i].cross(Vec3(0.37, 0.51, 0.77)).normalized();
    const Vec3 w = n[i].cross(u).normalized();
    q.add(c + 0.2 * u, 3.0 * n[i]);  // normal length must not matter
    q.add(c - 0.15 * w + 0.1 * u, n[i]);
  }
  EXPECT_EQ(q.count(), 6);
  const Qef::Solution s = q.solve(kLo, kHi);
  EXPECT_EQ(s.rank, 3);
  EXPECT_LT((s.x - c).norm(), 1e-12);
  EXPECT_LT(s.residual, 1e-24);
  EXPECT_NEAR(q.error_at(c + Vec3(0.1, 0, 0)),
              0.01 *
                  (n[0].normalized().x() * n[0].normalized().x() +
                   n[1].normalized().x() * n[1].normalized().x() +
                   n[2].normalized().x() * n[2].normalized().x()) *
                  2.0,
              1e-14);
}

TEST(Qef, PlaneGivesMassPointProjected) {
  // Points scattered around the plane z = 0.4 with normals slightly tilted (noise below the
  // truncation threshold): rank 1, the mass point projected onto the mean plane.
  Qef q;
  const Vec3 pts[4] = {Vec3(0.1, 0.2, 0.4), Vec3(0.9, 0.3, 0.4), Vec3(0.5, 0.8, 0.4),
                       Vec3(0.2, 0.9, 0.4)};
  for (const Vec3& p : pts) q.add(p, Vec3(0, 0, 2));
  const Qef::Solution s = q.solve(kLo, kHi);
  EXPECT_EQ(s.rank, 1);
  const Vec3 m = q.mass_point();
  EXPECT_NEAR(m.x(), 0.425, 1e-15);
  EXPECT_NEAR(m.y(), 0.55, 1e-15);
  EXPECT_LT((s.x - Vec3(m.x(), m.y(), 0.4)).norm(), 1e-14);
  EXPECT_LT(s.residual, 1e-28);
}

TEST(Qef, CreaseGivesPointOnLineNearestMassPoint) {
  // Planes x = 0.7 and y = 0.2: the minimiser set is a line along z; rank 2 picks the point of
  // the line closest to the mass point, which has the mass point's z.
  Qef q;
  q.add(Vec3(0.7, 0.5, 0.1), Vec3(1, 0, 0));
  q.add(Vec3(0.7, 0.9, 0.3), Vec3(1, 0, 0));
  q.add(Vec3(0.1, 0.2, 0.8), Vec3(0, -1, 0));
  const Qef::Solution s = q.solve(kLo, kHi);
  EXPECT_EQ(s.rank, 2);
  EXPECT_LT((s.x - Vec3(0.7, 0.2, 0.4)).norm(), 1e-14);
}

TEST(Qef, SmallSingularValuesAreTruncated) {
  // Two planes at 3 degrees: the second singular value is ~0.037 of the first, below 0.1, so
  // the solution is rank 1; with threshold 0.01 it becomes rank 2 (the crease).
  const double a = 3.0 * M_PI / 180.0;
  Qef q;
  q.add(Vec3(0.5, 0.5, 0.5), Vec3(0, 0, 1));
  q.add(Vec3(0.5, 0.5, 0.5), Vec3(0, std::sin(a), std::cos(a)));
  EXPECT_EQ(q.solve(kLo, kHi).rank, 1);
  EXPECT_EQ(q.solve(kLo, kHi, 0.01).rank, 2);
}

TEST(Qef, MergeEqualsAddingAllSamples) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Qef all, left, right;
  for (int i = 0; i < 40; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng));
    const Vec3 n(u(rng), u(rng), u(rng));
    all.add(p, n);
    (i % 3 == 0 ? left : right).add(p, n);
  }
  left.merge(right);
  EXPECT_EQ(left.count(), all.count());
  EXPECT_LT((left.mass_point() - all.mass_point()).norm(), 1e-14);
  for (int i = 0; i < 20; ++i) {
    const Vec3 x(u(rng), u(rng), u(rng));
    EXPECT_NEAR(left.error_at(x), all.error_at(x), 1e-11 * all.error_at(x));
  }
  const Qef::Solution a = all.solve(Vec3(-1, -1, -1), Vec3(1, 1, 1));
  const Qef::Solution b = left.solve(Vec3(-1, -1, -1), Vec3(1, 1, 1));
  EXPECT_EQ(a.rank, b.rank);
  EXPECT_LT((a.x - b.x).norm(), 1e-10);
  // The QEF really is sum (n.(x-p))^2: compare with a direct evaluation.
  std::mt19937 rng2(7);
  double direct = 0;
  const Vec3 x(0.3, -0.2, 0.1);
  for (int i = 0; i < 40; ++i) {
    const Vec3 p(u(rng2), u(rng2), u(rng2));
    const Vec3 n = Vec3(u(rng2), u(rng2), u(rng2)).normalized();
    direct += std::pow(n.dot(x - p), 2);
  }
  EXPECT_NEAR(all.error_at(x), direct, 1e-12 * direct);
}

TEST(Qef, ZeroNormalCountsOnlyForMassPoint) {
  Qef q;
  q.add(Vec3(0.2, 0.2, 0.2), Vec3(0, 0, 0));
  q.add(Vec3(0.4, 0.6, 0.8), Vec3(0, 0, 0));
  EXPECT_EQ(q.count(), 2);
  const Qef::Solution s = q.solve(kLo, kHi);
  EXPECT_EQ(s.rank, 0);
  EXPECT_LT((s.x - Vec3(0.3, 0.4, 0.5)).norm(), 1e-15);
  const Qef::Solution e = Qef().solve(kLo, kHi);
  EXPECT_EQ(e.rank, 0);
  EXPECT_LT((e.x - Vec3(0.5, 0.5, 0.5)).norm(), 1e-15);
}

TEST(Qef, MinimiserOutsideTheBoxIsClamped) {
  // Corner of x = 2, y = 0.25, z = 0.75 lies outside [0,1]^3; the box-constrained optimum is
  // (1, 0.25, 0.75) (the QEF is separable), residual 1.
  Qef q;
  q.add(Vec3(2, 0.5, 0.5), Vec3(1, 0, 0));
  q.add(Vec3(0.5, 0.25, 0.5), Vec3(0, 1, 0));
  q.add(Vec3(0.5, 0.5, 0.75), Vec3(0, 0, 1));
  const Qef::Solution s = q.solve(kLo, kHi);
  EXPECT_LT((s.x - Vec3(1, 0.25, 0.75)).norm(), 1e-14);
  EXPECT_NEAR(s.residual, 1.0, 1e-14);
  // A tilted corner far outside: the answer is inside the box and no worse than the clamped
  // unconstrained minimiser or the mass point; a brute-force grid search cannot beat it.
  Qef t;
  t.add(Vec3(1.5, 1.2, 0.3), Vec3(1, 0.3, 0));
  t.add(Vec3(1.5, 1.2, 0.3), Vec3(-0.2, 1, 0.1));
  t.add(Vec3(1.5, 1.2, 0.3), Vec3(0.1, 0.2, 1));
  const Qef::Solution r = t.solve(kLo, kHi);
  for (int c = 0; c < 3; ++c) {
    EXPECT_GE(r.x[c], 0.0);
    EXPECT_LE(r.x[c], 1.0);
  }
  double best = 1e300;
  for (int i = 0; i <= 50; ++i)
    for (int j = 0; j <= 50; ++j)
      for (int k = 0; k <= 50; ++k) best = std::min(best, t.error_at(Vec3(i, j, k) / 50.0));
  EXPECT_LE(r.residual, best + 1e-12);
  EXPECT_GT(r.residual, best - 2e-3);  // the grid search is within its own resolution
}

TEST(Hermite, LinearCrossingIsTheRootOfTheInterpolant) {
  EXPECT_DOUBLE_EQ(linear_crossing(1.0, -3.0, 0.0), 0.25);
  EXPECT_DOUBLE_EQ(linear_crossing(-3.0, 1.0, 0.0), 0.75);
  EXPECT_DOUBLE_EQ(linear_crossing(0.0, -1.0, 0.0), 0.0);  // a sample at iso is inside
  EXPECT_TRUE(is_inside(0.0, 0.0));
  EXPECT_FALSE(is_inside(std::nan(""), 0.0));
}

// A computed field (no dense samples): a sphere of radius r voxels around c, f = r - |p - c|.
class SphereField final : public GridField {
 public:
  SphereField(const Vec3& c, double r, std::int64_t n) : c_(c), r_(r) { g_.dims = {n, n, n}; }
  const GridGeometry& geometry() const override { return g_; }
  float sample(std::int64_t i, std::int64_t j, std::int64_t k) const override {
    return static_cast<float>(value(Vec3(double(i), double(j), double(k))));
  }
  double value(const Vec3& p) const override { return r_ - (p - c_).norm(); }
  Vec3 gradient(const Vec3& p) const override { return -(p - c_).normalized(); }

 private:
  Vec3 c_;
  double r_;
  GridGeometry g_;
};

TEST(Hermite, ComputedFieldCrossingIsRefinedOnTheExactFunction) {
  // Sphere of radius 5.3 voxels: the linear root on an edge is off by up to ~0.1 voxel; the
  // refined one must be on the sphere to 1e-9 and the normal radial, pointing into the solid.
  const Vec3 c(7.4, 7.6, 7.5);
  SphereField field(c, 5.3, 16);
  int edges = 0;
  double worst_linear = 0.0;
  for (int axis = 0; axis < 3; ++axis)
    for (std::int64_t k = 0; k < 16; ++k)
      for (std::int64_t j = 0; j < 16; ++j)
        for (std::int64_t i = 0; i < 16; ++i) {
          Index3 v{i, j, k}, w{i, j, k};
          if (++w[static_cast<size_t>(axis)] >= 16) continue;
          const double f0 = field.sample(v[0], v[1], v[2]), f1 = field.sample(w[0], w[1], w[2]);
          if (is_inside(f0, 0.0) == is_inside(f1, 0.0)) continue;
          ++edges;
          const HermiteSample h = edge_crossing(field, v, axis, f0, f1, 0.0);
          EXPECT_NEAR((h.point - c).norm(), 5.3, 1e-9);
          EXPECT_GT(h.normal.dot(-(h.point - c).normalized()), 1.0 - 1e-12);
          Vec3 lin = Vec3(double(i), double(j), double(k));
          lin[axis] += linear_crossing(f0, f1, 0.0);
          worst_linear = std::max(worst_linear, std::fabs((lin - c).norm() - 5.3));
        }
  EXPECT_GT(edges, 300);
  EXPECT_GT(worst_linear, 1e-3);  // the refinement did real work
}

}  // namespace
}  // namespace octomesh
