// surface_error where the other side of iso has zero thickness: samples equal to iso amid lower
// ones (integer images at an integer iso: ch2bet at 60 has a one-voxel sheet of 59, 60, 61 between
// zeros). The trilinear field reaches iso only on grid edges there, which no line through the
// sample meets; the distance is that to the nearest point of those edges.
#include <gtest/gtest.h>

#include <cmath>

#include "contour/surface_error.h"
#include "volumes/grid_field.h"

namespace octomesh {
namespace {

// 8^3 zeros with, on the plane x = 4, the samples 59 at (y, z) = (3, 3) and 60 at (4, 3), (3, 4),
// (4, 4). At iso 60 the inside set {f >= 60} is the two grid edges (4, 4, [3, 4]) and
// (4, [3, 4], 4): f = 60 on them, below elsewhere (off the plane f is a fraction of the plane's
// values; on it, the bilinear patch is 60 - (4 - y)(4 - z) in the square and below 60 around it).
Volume thin_volume() {
  Volume v;
  v.geometry.dims = {8, 8, 8};
  v.values.assign(512, 0.0f);
  auto at = [&](std::int64_t i, std::int64_t j, std::int64_t k) -> float& {
    return v.values[static_cast<size_t>(v.geometry.flat_index(i, j, k))];
  };
  at(4, 3, 3) = 59.0f;
  at(4, 4, 3) = 60.0f;
  at(4, 3, 4) = 60.0f;
  at(4, 4, 4) = 60.0f;
  return v;
}

TEST(SurfaceErrorThin, DistanceToEdgesOfZeroThickness) {
  const Volume vol = thin_volume();
  const VolumeField field(vol);
  // ch2bet's worst vertex of session 4 sat like this: 0.02 off the plane, in the middle of the
  // square (the lines gave 0.579 there, an upper bound far from the true 0.409).
  const Vec3 p(3.98, 3.591, 3.591);
  const double want = std::hypot(0.02, 0.409);  // to (4, 4, 3.591) or (4, 3.591, 4)
  EXPECT_NEAR(distance_to_isosurface(field, 60.0, p), want, 1e-6);
  // Beside the edge (4, 4, [3, 4]): 0.028 (the lines gave 0.501).
  EXPECT_NEAR(distance_to_isosurface(field, 60.0, Vec3(3.98, 4.02, 3.5)), std::hypot(0.02, 0.02),
              1e-6);
  // Past the end of the edge: to its end (4, 4, 4)... unless the other edge is nearer: here the
  // nearest point is (4, 4, 4) itself, at distance |(0.03, 0.2, 0.3)|.
  EXPECT_NEAR(distance_to_isosurface(field, 60.0, Vec3(4.03, 4.2, 4.3)),
              std::sqrt(0.03 * 0.03 + 0.2 * 0.2 + 0.3 * 0.3), 1e-6);
  // On the other side of the plane, symmetric.
  EXPECT_NEAR(distance_to_isosurface(field, 60.0, Vec3(4.02, 3.591, 3.591)), want, 1e-6);
  // The foot point it reports is on one of the two edges.
  Vec3 q;
  ASSERT_TRUE(nearest_isosurface_point(field, 60.0, p, &q));
  EXPECT_NEAR(q.x(), 4.0, 1e-6);
  EXPECT_TRUE(std::fabs(q.y() - 4.0) < 1e-6 || std::fabs(q.z() - 4.0) < 1e-6) << q.transpose();
  EXPECT_NEAR((q - p).norm(), want, 1e-6);
}

TEST(SurfaceErrorThin, ASampleAtIsoIsAPoint) {
  // A single sample equal to iso amid zeros: the surface is that grid point.
  Volume vol;
  vol.geometry.dims = {6, 6, 6};
  vol.values.assign(216, 0.0f);
  vol.values[static_cast<size_t>(vol.geometry.flat_index(3, 3, 3))] = 60.0f;
  const VolumeField field(vol);
  const Vec3 p(3.3, 2.8, 3.1);
  EXPECT_NEAR(distance_to_isosurface(field, 60.0, p), (p - Vec3(3, 3, 3)).norm(), 1e-6);
}

}  // namespace
}  // namespace octomesh
