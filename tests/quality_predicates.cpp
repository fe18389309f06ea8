// Exact predicates: near-degenerate inputs where the naive double determinant is wrong, exact
// zeros, and the permutation identities of the orientation determinants.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "quality/predicates.h"

namespace octomesh {
namespace {

int naive_orient2d(const double a[2], const double b[2], const double c[2]) {
  const double det = (a[0] - c[0]) * (b[1] - c[1]) - (a[1] - c[1]) * (b[0] - c[0]);
  return (det > 0) - (det < 0);
}

int naive_orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const double det = (b - a).cross(c - a).dot(d - a);
  return (det > 0) - (det < 0);
}

int sign(double x) { return (x > 0) - (x < 0); }

// Points a = (0.5 + i ulp, 0.5 + j ulp) near the line through b = (12, 12), c = (24, 24):
// the exact determinant is 12 (a_y - a_x), so the exact sign is sign(j - i).
TEST(QualityPredicates, Orient2dNearLineMatchesAnalyticSign) {
  const double b[2] = {12.0, 12.0}, c[2] = {24.0, 24.0};
  const double ulp = std::nextafter(0.5, 1.0) - 0.5;
  int naive_wrong = 0, checked = 0;
  for (int i = 0; i < 64; ++i) {
    for (int j = 0; j < 64; ++j) {
      const double a[2] = {0.5 + i * ulp, 0.5 + j * ulp};
      const int expected = sign(j - i);
      EXPECT_EQ(orient2d(a, b, c), expected) << i << " " << j;
      if (naive_orient2d(a, b, c) != expected) ++naive_wrong;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 4096);
  // The construction is only a test of the filter if the naive determinant fails on it.
  EXPECT_GT(naive_wrong, 100);
}

// b, c, d lie in the plane x = y, so det[b - a, c - a, d - a] = k (a_x - a_y) for a constant k
// read off at a well-conditioned point; a is perturbed by ulps around (0.5, 0.5, 0.5).
TEST(QualityPredicates, Orient3dNearPlaneMatchesAnalyticSign) {
  const Vec3 b(12.0, 12.0, 0.25), c(24.0, 24.0, 7.0), d(-3.0, -3.0, 1.0);
  const double k = (b - Vec3(1, 0, 0)).cross(c - Vec3(1, 0, 0)).dot(d - Vec3(1, 0, 0));
  ASSERT_NE(k, 0.0);
  const double ulp = std::nextafter(0.5, 1.0) - 0.5;
  int naive_wrong = 0;
  for (int i = 0; i < 48; ++i) {
    for (int j = 0; j < 48; ++j) {
      const Vec3 a(0.5 + i * ulp, 0.5 + j * ulp, 0.5);
      const int expected = sign(k) * sign(i - j);
      EXPECT_EQ(orient3d(a, b, c, d), expected) << i << " " << j;
      if (naive_orient3d(a, b, c, d) != expected) ++naive_wrong;
    }
  }
  EXPECT_GT(naive_wrong, 50);
}

TEST(QualityPredicates, Orient3dConventionAndExactZeros) {
  const Vec3 o(0, 0, 0), x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  EXPECT_EQ(orient3d(o, x, y, z), 1);
  EXPECT_EQ(orient3d(o, y, x, z), -1);
  EXPECT_EQ(orient3d(o, x, y, Vec3(0.3, 0.7, 0.0)), 0);
  // A repeated corner, and three exactly collinear points (doubling a double is exact).
  const Vec3 a(0.1, 0.2, 0.3), bb(0.15, 0.35, 0.55), c(1e-3, 7.0, -2.0);
  EXPECT_EQ(orient3d(a, bb, c, a), 0);
  EXPECT_EQ(orient3d(Vec3(0, 0, 0), Vec3(0.1, 0.2, 0.3), Vec3(0.2, 0.4, 0.6), c), 0);
  // Tiny (subnormal-product) coordinates: the filter must defer to the exact path.
  const double t = 1e-200;
  EXPECT_EQ(orient3d(o, Vec3(t, 0, 0), Vec3(0, t, 0), Vec3(0, 0, t)), 1);
  EXPECT_EQ(orient3d(o, Vec3(0, t, 0), Vec3(t, 0, 0), Vec3(0, 0, t)), -1);
}

TEST(QualityPredicates, PermutationIdentitiesOnRandomAndDegenerateInputs) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double ulp = std::ldexp(1.0, -52);
  int zeros = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    Vec3 d;
    if (trial % 2 == 0) {
      d = Vec3(u(rng), u(rng), u(rng));
    } else {
      // Nearly coplanar: d on the plane up to rounding, nudged by a few ulps.
      d = a + 0.5 * (b - a) + 0.25 * (c - a);
      d.z() += (trial % 7 - 3) * ulp;
    }
    const int s = orient3d(a, b, c, d);
    if (s == 0) ++zeros;
    EXPECT_EQ(orient3d(b, a, c, d), -s);
    EXPECT_EQ(orient3d(b, c, a, d), s);
    EXPECT_EQ(orient3d(a, c, b, d), -s);
    EXPECT_EQ(orient3d(d, b, c, a), -s);
    EXPECT_EQ(orient3d(a, b, d, c), -s);
    EXPECT_EQ(orient3d(b, a, d, c), s);
    EXPECT_EQ(orient3d(a, b, c, a), 0);
    const double pa[2] = {a.x(), a.y()}, pb[2] = {b.x(), b.y()}, pd[2] = {d.x(), d.y()};
    const int s2 = orient2d(pa, pb, pd);
    EXPECT_EQ(orient2d(pb, pa, pd), -s2);
    EXPECT_EQ(orient2d(pb, pd, pa), s2);
    EXPECT_EQ(orient2d_projected(a, b, d, 2), s2);
  }
  EXPECT_LT(zeros, 2000);
}

TEST(QualityPredicates, ProjectionAxisAndCoplanarHelpers) {
  // Normal (0, 0, 2): dominant axis z, projects counter-clockwise.
  const Vec3 a(0, 0, 5), b(2, 0, 5), c(0, 1, 5);
  EXPECT_EQ(dominant_normal_axis(a, b, c), 2);
  EXPECT_EQ(orient2d_projected(a, b, c, 2), 1);
  EXPECT_EQ(orient2d_projected(a, c, b, 2), -1);
  EXPECT_EQ(orient2d_projected(a, b, c, 0), 0);
  // Normal (1, -1, 0): a tie between x and y goes to x; sign of that component is +1.
  const Vec3 p(0, 0, 0), q(1, 1, 0), r(0, 0, 1);
  EXPECT_EQ(dominant_normal_axis(p, q, r), 0);
  EXPECT_EQ(orient2d_projected(p, q, r, 0), 1);
  EXPECT_EQ(orient2d_projected(p, q, r, 1), -1);
  // Normal (1, 1 + 2^-50, 0) after exact arithmetic: y wins by a hair.
  const double h = std::ldexp(1.0, -50);
  EXPECT_EQ(dominant_normal_axis(Vec3(0, 0, 0), Vec3(1 + h, -1, 0), Vec3(0, 0, 1)), 1);
  EXPECT_EQ(dominant_normal_axis(Vec3(0, 0, 0), Vec3(1, 1, 1), Vec3(2, 2, 2)), 2);

  EXPECT_TRUE(collinear(Vec3(0, 0, 0), Vec3(0.1, 0.2, 0.3), Vec3(0.4, 0.8, 1.2)));
  EXPECT_FALSE(collinear(Vec3(0, 0, 0), Vec3(0.1, 0.2, 0.3), Vec3(0.4, 0.8, 1.2 + 2 * h)));
  EXPECT_TRUE(collinear(Vec3(1, 2, 3), Vec3(1, 2, 3), Vec3(-4, 0, 9)));

  EXPECT_TRUE(strictly_inside_segment(Vec3(0.5, 0.5, 0.5), Vec3(0, 0, 0), Vec3(1, 1, 1)));
  EXPECT_FALSE(strictly_inside_segment(Vec3(1, 1, 1), Vec3(0, 0, 0), Vec3(1, 1, 1)));
  EXPECT_FALSE(strictly_inside_segment(Vec3(2, 2, 2), Vec3(0, 0, 0), Vec3(1, 1, 1)));
  EXPECT_FALSE(strictly_inside_segment(Vec3(0.5, 0.5, 0.5 + h), Vec3(0, 0, 0), Vec3(1, 1, 1)));

  const Vec3 t0(0, 0, 1), t1(4, 0, 1), t2(0, 4, 1);
  EXPECT_TRUE(strictly_inside_triangle(Vec3(1, 1, 1), t0, t1, t2));
  EXPECT_FALSE(strictly_inside_triangle(Vec3(2, 2, 1), t0, t1, t2));  // on edge t1-t2
  EXPECT_FALSE(strictly_inside_triangle(Vec3(1, 1, 1 + h), t0, t1, t2));
  EXPECT_FALSE(strictly_inside_triangle(Vec3(3, 3, 1), t0, t1, t2));
  EXPECT_TRUE(strictly_inside_triangle(Vec3(1, 1, 1), t0, t2, t1));  // orientation-free
}

// Exactly coplanar integer points on x + y + z = B, for B small (the 128-bit integer path of the
// exact stage) and B > 2^45 (the GMP path); one unit off the plane gives the sign of the normal
// (B^2, B^2, B^2).
TEST(QualityPredicates, ExactStageOnSmallAndLargeIntegers) {
  for (const double big : {1000.0, 35184372101177.0 /* 2^45 + 12345 */, 4503599627370493.0}) {
    const Vec3 a(big, 0, 0), b(0, big, 0), c(0, 0, big);
    const double k1 = std::floor(big / 3.0), k2 = std::floor(big / 5.0);
    const Vec3 d(k1, k2, big - k1 - k2);
    EXPECT_EQ(orient3d(a, b, c, d), 0) << big;
    EXPECT_EQ(orient3d(a, b, c, d + Vec3(0, 0, 1)), 1) << big;
    EXPECT_EQ(orient3d(a, b, c, d - Vec3(0, 0, 1)), -1) << big;
    EXPECT_EQ(orient3d(b, a, c, d + Vec3(0, 0, 1)), -1) << big;
    const double pa[2] = {big, 0}, pb[2] = {0, big}, pc[2] = {k1, big - k1};
    const double above[2] = {k1, big - k1 + 1}, below[2] = {k1, big - k1 - 1};
    EXPECT_EQ(orient2d(pa, pb, pc), 0) << big;
    // From a to b the line runs up-left: x + y > B lies to its right (clockwise).
    EXPECT_EQ(orient2d(pa, pb, above), -1) << big;
    EXPECT_EQ(orient2d(pa, pb, below), 1) << big;
    EXPECT_TRUE(collinear(Vec3(big, 0, 7), Vec3(0, big, 7), Vec3(k1, big - k1, 7)));
    EXPECT_EQ(dominant_normal_axis(a, b, c), 0);  // equal components: the lowest axis
  }
}

}  // namespace
}  // namespace octomesh
