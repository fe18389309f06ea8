// better_diagonal (contour/uniform_dc.h) forms the quad's six vectors once and shares them
// between the four triangles; the choice must be the one of the direct per-triangle formula
// (kept below as the reference) on every quad, bit for bit, including ties and degenerate quads.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "contour/uniform_dc.h"

namespace octomesh {
namespace {

// The reference: each triangle's sides and cotangent computed from its corners.
int reference_diagonal(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  auto min_angle_cot = [](const Vec3& p0, const Vec3& p1, const Vec3& p2) {
    const double l0 = (p1 - p2).squaredNorm(), l1 = (p2 - p0).squaredNorm(),
                 l2 = (p0 - p1).squaredNorm();
    const Vec3* corner[3] = {&p0, &p1, &p2};
    int apex = 0;
    if (l1 <= l0 && l1 <= l2) {
      apex = 1;
    } else if (l2 <= l0 && l2 <= l1) {
      apex = 2;
    }
    const Vec3 e1 = *corner[(apex + 1) % 3] - *corner[apex];
    const Vec3 e2 = *corner[(apex + 2) % 3] - *corner[apex];
    const double cr = e1.cross(e2).norm();
    return cr > 0.0 ? e1.dot(e2) / cr : std::numeric_limits<double>::infinity();
  };
  const Vec3 n0a = (b - a).cross(c - a), n0b = (c - a).cross(d - a);
  const Vec3 n1a = (b - a).cross(d - a), n1b = (c - b).cross(d - b);
  const bool fold0 = !(n0a.dot(n0b) > 0.0), fold1 = !(n1a.dot(n1b) > 0.0);
  if (fold0 != fold1) return fold0 ? 1 : 0;
  const double cot0 = std::max(min_angle_cot(a, b, c), min_angle_cot(a, c, d));
  const double cot1 = std::max(min_angle_cot(a, b, d), min_angle_cot(b, c, d));
  return cot1 < cot0 ? 1 : 0;
}

TEST(UniformDcDiagonal, SharedVectorsChooseAsThePerTriangleFormula) {
  std::mt19937_64 rng(2026);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> lattice(0, 2), kind(0, 3);
  std::int64_t ones = 0, mismatches = 0, degenerate = 0;
  const int trials = 400000;
  for (int t = 0; t < trials; ++t) {
    Vec3 p[4];
    const int k = kind(rng);
    for (Vec3& x : p) {
      for (int a = 0; a < 3; ++a) {
        if (k == 0) {
          x[a] = unit(rng);  // general position
        } else if (k == 1) {
          x[a] = 0.5 * lattice(rng);  // ties, coincident and collinear corners
        } else if (k == 2) {
          x[a] = 10.0 + 1e-7 * unit(rng);  // nearly coincident, far from the origin
        } else {
          x[a] = a == 2 ? 1e-12 * unit(rng) : unit(rng);  // nearly planar
        }
      }
    }
    if (k == 1 && p[0] == p[2]) ++degenerate;
    const int want = reference_diagonal(p[0], p[1], p[2], p[3]);
    const int got = better_diagonal(p[0], p[1], p[2], p[3]);
    mismatches += got != want;
    ones += want;
  }
  EXPECT_EQ(mismatches, 0);
  // Both diagonals and degenerate quads were reached.
  EXPECT_GT(ones, trials / 5);
  EXPECT_LT(ones, trials - trials / 5);
  EXPECT_GT(degenerate, 1000);
}

}  // namespace
}  // namespace octomesh
