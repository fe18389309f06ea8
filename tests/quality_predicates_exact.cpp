// Exact stages of orient2d and orient3d against a rational reference: random configurations that
// are exactly degenerate or within a few ulps of it, over mixed magnitudes (nearby points, points
// straddling zero, tiny and huge coordinates), so that the floating-point expansion stage, the
// 128-bit integer stage and the GMP stage all decide some of them.
#include <gtest/gtest.h>
#include <gmpxx.h>

#include <cmath>
#include <random>

#include "quality/predicates.h"

namespace octomesh {
namespace {

int reference_orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  mpq_class u[3], w[3], t[3];
  for (int k = 0; k < 3; ++k) {
    u[k] = mpq_class(b[k]) - mpq_class(a[k]);
    w[k] = mpq_class(c[k]) - mpq_class(a[k]);
    t[k] = mpq_class(d[k]) - mpq_class(a[k]);
  }
  const mpq_class det = t[0] * (u[1] * w[2] - u[2] * w[1]) + t[1] * (u[2] * w[0] - u[0] * w[2]) +
                        t[2] * (u[0] * w[1] - u[1] * w[0]);
  return sgn(det);
}

int reference_orient2d(const double a[2], const double b[2], const double c[2]) {
  const mpq_class det = (mpq_class(a[0]) - mpq_class(c[0])) * (mpq_class(b[1]) - mpq_class(c[1])) -
                        (mpq_class(a[1]) - mpq_class(c[1])) * (mpq_class(b[0]) - mpq_class(c[0]));
  return sgn(det);
}

// Moves x by k ulps (k may be negative).
double ulps(double x, int k) {
  for (; k > 0; --k) x = std::nextafter(x, INFINITY);
  for (; k < 0; ++k) x = std::nextafter(x, -INFINITY);
  return x;
}

struct Case {
  double centre;  // where the points sit
  double size;    // how far apart
};

TEST(QualityPredicatesExact, NearAndExactlyDegenerateConfigurationsMatchRationals) {
  std::mt19937_64 rng(20261214);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> nudge(-3, 3);
  std::uniform_int_distribution<int> pick(0, 5);
  const Case cases[] = {{100.0, 1.0}, {0.0, 1.0}, {0.3, 1e-3}, {-90.0, 200.0}, {1e-200, 1e-200},
                        {1e200, 1e199}, {0.0, 1e-280}, {5.0, 1e-9}};
  int zeros3 = 0, nonzeros3 = 0, zeros2 = 0, nonzeros2 = 0;
  for (const Case& cs : cases) {
    auto point = [&] {
      return Vec3(cs.centre + cs.size * unit(rng), cs.centre + cs.size * unit(rng),
                  cs.centre + cs.size * unit(rng));
    };
    for (int iter = 0; iter < 3000; ++iter) {
      const Vec3 a = point(), b = point(), c = point();
      Vec3 d;
      switch (pick(rng)) {
        case 0: {  // in the plane up to rounding, then nudged by a few ulps
          const double s = unit(rng), t = unit(rng);
          d = a + s * (b - a) + t * (c - a);
          for (int k = 0; k < 3; ++k) d[k] = ulps(d[k], nudge(rng));
          break;
        }
        case 1: {  // all four in a plane of constant coordinate: exactly zero
          const int axis = static_cast<int>(rng() % 3);
          d = point();
          Vec3 aa = a, bb = b, cc = c;
          aa[axis] = bb[axis] = cc[axis] = d[axis];
          const int expected = reference_orient3d(aa, bb, cc, d);
          EXPECT_EQ(expected, 0);
          EXPECT_EQ(orient3d(aa, bb, cc, d), 0);
          ++zeros3;
          continue;
        }
        case 2:  // a repeated point
          d = b;
          break;
        case 3: {  // on the line ab up to rounding
          d = a + unit(rng) * (b - a);
          for (int k = 0; k < 3; ++k) d[k] = ulps(d[k], nudge(rng));
          break;
        }
        default:
          d = point();
          break;
      }
      const int expected = reference_orient3d(a, b, c, d);
      ASSERT_EQ(orient3d(a, b, c, d), expected)
          << a.transpose() << " | " << b.transpose() << " | " << c.transpose() << " | "
          << d.transpose();
      (expected == 0 ? zeros3 : nonzeros3)++;

      // orient2d on the (x, y) coordinates: c near the line ab, or (one case in four) all three
      // on a line of constant x, exactly.
      const double pa[2] = {a.x(), a.y()};
      const double pb[2] = {iter % 4 == 0 ? a.x() : b.x(), b.y()};
      const double s = unit(rng);
      double pc[2] = {a.x() + s * (pb[0] - a.x()), a.y() + s * (b.y() - a.y())};
      if (iter % 4 != 0) {
        pc[0] = ulps(pc[0], nudge(rng));
        pc[1] = ulps(pc[1], nudge(rng));
      }
      const int expected2 = reference_orient2d(pa, pb, pc);
      ASSERT_EQ(orient2d(pa, pb, pc), expected2) << pa[0] << " " << pa[1] << " " << pb[0] << " "
                                                 << pb[1] << " " << pc[0] << " " << pc[1];
      (expected2 == 0 ? zeros2 : nonzeros2)++;
    }
  }
  // Both signs and exact zeros were exercised.
  EXPECT_GT(zeros3, 3000);
  EXPECT_GT(nonzeros3, 10000);
  EXPECT_GT(zeros2, 100);
  EXPECT_GT(nonzeros2, 10000);
}

}  // namespace
}  // namespace octomesh
