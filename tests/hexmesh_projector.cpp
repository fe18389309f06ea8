// hexmesh/hexahedralize: the hex pipeline's projector and distance (hex_isosurface_projector,
// hex_isosurface_distance): surface points where the Newton walk of isosurface_projector fails
// (points more than two voxels off, flat parts of a mask), the nearest sample-edge crossing
// within 7 voxels, and upper bounds of the distance no larger than isosurface_distance's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "hexmesh/hexahedralize.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

// A ball mask: 100 at the samples within r voxels of c, 0 elsewhere, anisotropic spacing. With
// iso 50 the trilinear isosurface crosses every sign-changing sample edge at its midpoint, and
// the field is flat (zero gradient) in the cells whose samples are all equal.
Volume ball_mask(int n, const Vec3& c, double r, const Vec3& spacing) {
  Volume v;
  v.geometry.dims = {n, n, n};
  v.geometry.spacing = spacing;
  v.geometry.origin = Vec3(-3.0, 1.0, 2.0);
  v.values.resize(static_cast<size_t>(v.geometry.sample_count()));
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        v.values[static_cast<size_t>(v.geometry.flat_index(i, j, k))] =
            (Vec3(i, j, k) - c).norm() <= r ? 100.0f : 0.0f;
  return v;
}

// The nearest (physical) of the midpoints of the sign-changing sample edges, by brute force.
double nearest_midpoint(const Volume& v, const Vec3& x) {
  const auto& d = v.geometry.dims;
  double best = std::numeric_limits<double>::infinity();
  for (std::int64_t k = 0; k < d[2]; ++k)
    for (std::int64_t j = 0; j < d[1]; ++j)
      for (std::int64_t i = 0; i < d[0]; ++i) {
        const std::int64_t a[3] = {i, j, k};
        for (int axis = 0; axis < 3; ++axis) {
          std::int64_t b[3] = {i, j, k};
          ++b[axis];
          if (b[axis] >= d[axis]) continue;
          if ((v.at(a[0], a[1], a[2]) >= 50) == (v.at(b[0], b[1], b[2]) >= 50)) continue;
          Vec3 m(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k));
          m[axis] += 0.5;
          best = std::min(best, (v.geometry.to_physical(m) - x).norm());
        }
      }
  return best;
}

TEST(HexmeshProjector, MaskPointsInFlatCellsReachTheNearestCrossing) {
  const Vec3 spacing(1.0, 1.2, 0.9);
  const Volume v = ball_mask(28, Vec3(13.3, 13.6, 12.8), 7.5, spacing);
  const VolumeField field(v);
  const SurfaceProjector old_project = isosurface_projector(field, 50.0);
  const SurfaceProjector project = hex_isosurface_projector(field, 50.0);
  const SurfaceDistance old_distance = isosurface_distance(field, 50.0);
  const SurfaceDistance distance = hex_isosurface_distance(field, 50.0);
  const double voxel = spacing.minCoeff();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(2.0, 25.0);
  int tested = 0, old_failed = 0, old_infinite = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Vec3 p(u(rng), u(rng), u(rng));
    const Vec3 x = v.geometry.to_physical(p);
    const double brute = nearest_midpoint(v, x);
    if (!(brute <= 6.5 * voxel)) continue;  // within the 7 voxels the search covers
    ++tested;
    if (old_project(x) == x) ++old_failed;
    const Vec3 q = project(x);
    ASSERT_NE(q, x) << "trial " << trial;
    // On the isosurface, and no further than the nearest crossing (or the half voxel within
    // which a Newton landing is kept without the search).
    const Vec3 qi = v.geometry.to_index(q);
    EXPECT_LE(std::abs(field.value(qi) - 50.0) / field.gradient(qi).norm(), 1e-3)
        << "trial " << trial;
    EXPECT_LE((q - x).norm(), std::max(brute, 0.5 * voxel) + 1e-9) << "trial " << trial;
    const double d = distance(x), d_old = old_distance(x);
    if (!std::isfinite(d_old)) ++old_infinite;
    EXPECT_TRUE(std::isfinite(d)) << "trial " << trial;
    EXPECT_LE(d, std::max(brute, 0.25 * voxel) + 1e-9) << "trial " << trial;
    EXPECT_LE(d, d_old) << "trial " << trial;
  }
  std::printf("mask: %d points tested, Newton walk failed at %d, isosurface_distance infinite at %d\n",
              tested, old_failed, old_infinite);
  // The cases the fallback is for occur (measured: 302 tested, 269 and 201).
  EXPECT_GE(tested, 250);
  EXPECT_GE(old_failed, 200);
  EXPECT_GE(old_infinite, 150);
  // No crossing within 7 voxels: the point itself, and +infinity.
  const Volume empty = ball_mask(28, Vec3(3, 3, 3), 1.0, spacing);
  const VolumeField flat(empty);
  const Vec3 far = empty.geometry.to_physical(Vec3(22, 22, 22));
  EXPECT_EQ(hex_isosurface_projector(flat, 50.0)(far), far);
  EXPECT_EQ(hex_isosurface_distance(flat, 50.0)(far), std::numeric_limits<double>::infinity());
}

TEST(HexmeshProjector, SphereDistancesAreUpperBoundsCloseToTheExactOnes) {
  // An exact signed distance: the true distance of x is |f(x)|.
  const ImplicitPtr f = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(f, grid_for(*f, 48));
  const SurfaceProjector project = hex_isosurface_projector(field, 0.0);
  const SurfaceDistance distance = hex_isosurface_distance(field, 0.0);
  const SurfaceProjector old_project = isosurface_projector(field, 0.0);
  const double voxel = field.geometry().spacing.minCoeff();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> radial(-6.0, 6.0), angle(-1.0, 1.0);
  int old_failed = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Vec3 dir(angle(rng), angle(rng), angle(rng));
    if (dir.norm() < 0.1) continue;
    dir.normalize();
    const double off = radial(rng) * voxel;
    const Vec3 x = (20.0 + off) * dir;
    const double exact = std::abs(f->value(x));
    if (old_project(x) == x) ++old_failed;
    const Vec3 q = project(x);
    ASSERT_NE(q, x) << "trial " << trial;
    EXPECT_NEAR(f->value(q), 0.0, 1e-5 * voxel) << "trial " << trial;
    EXPECT_GE((q - x).norm(), exact - 1e-6) << "trial " << trial;
    EXPECT_LE((q - x).norm(), exact + 0.05 * voxel) << "trial " << trial;
    const double d = distance(x);
    EXPECT_GE(d, exact - 1e-6) << "trial " << trial;
    EXPECT_LE(d, exact + 0.05 * voxel) << "trial " << trial;
  }
  EXPECT_GT(old_failed, 50);  // the points more than two voxels off
}

}  // namespace
}  // namespace octomesh
