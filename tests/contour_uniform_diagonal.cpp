// better_diagonal (contour/uniform_dc.h) forms the quad's six vectors once and shares them
// between the four triangles; the choice must be the one of the direct per-triangle formula
// (kept below as the reference) on every quad, bit for bit, including ties and degenerate quads.
// The contourer decides two quads at a time in SSE2 lanes (contour/quad_diagonal.h): each lane
// must choose as the scalar function.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "contour/quad_diagonal.h"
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
  std::uniform_int_distribution<int> lattice(0, 2), kind(0, 4);
  std::int64_t ones = 0, mismatches = 0, degenerate = 0, rectangles = 0, rectangle_ones = 0;
  std::int64_t lane_mismatches = 0, lane_pairs = 0;
  Vec3 previous[4] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  int previous_choice = 0;
  // Both quads of a pair through the lanes, against the scalar choices.
  auto check_lanes = [&](const Vec3 p[4], int choice) {
#if defined(__SSE2__)
    using quad_diagonal::v3;
    const int bits = quad_diagonal::lane_bits(
        quad_diagonal::choose(v3(previous[0], p[0]), v3(previous[1], p[1]),
                              v3(previous[2], p[2]), v3(previous[3], p[3])));
    lane_mismatches += (bits & 1) != previous_choice;
    lane_mismatches += ((bits >> 1) & 1) != choice;
    ++lane_pairs;
#endif
    for (int i = 0; i < 4; ++i) previous[i] = p[i];
    previous_choice = choice;
  };
  const int trials = 400000;
  for (int t = 0; t < trials; ++t) {
    Vec3 p[4];
    const int k = kind(rng);
    if (k == 4) {
      // A rectangle in a random frame: both diagonals give the same angles, so the choice
      // hangs on the last bits of each value (any change in the order of evaluation shows).
      const Vec3 u = Vec3(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5).normalized();
      const Vec3 w = u.cross(Vec3(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5)).normalized();
      const Vec3 o(unit(rng), unit(rng), unit(rng));
      const double su = 0.2 + unit(rng), sw = 0.2 + unit(rng);
      p[0] = o;
      p[1] = o + su * u;
      p[2] = o + su * u + sw * w;
      p[3] = o + sw * w;
      const int want = reference_diagonal(p[0], p[1], p[2], p[3]);
      const int got = better_diagonal(p[0], p[1], p[2], p[3]);
      mismatches += got != want;
      check_lanes(p, got);
      rectangle_ones += want;
      ++rectangles;
      continue;
    }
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
    check_lanes(p, got);
    ones += want;
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(lane_mismatches, 0);
#if defined(__SSE2__)
  EXPECT_EQ(lane_pairs, trials);
#endif
  // Both diagonals and degenerate quads were reached.
  EXPECT_GT(ones, trials / 6);
  EXPECT_LT(ones, trials - trials / 6);
  // Rounding decides the rectangles both ways.
  EXPECT_GT(rectangle_ones, rectangles / 10);
  EXPECT_LT(rectangle_ones, rectangles - rectangles / 10);
  EXPECT_GT(degenerate, 1000);
}

}  // namespace
}  // namespace octomesh
