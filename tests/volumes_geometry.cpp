// GridGeometry: index <-> physical round trips through rotated (also mirrored and sheared),
// anisotropic grids, with the cached inverse direction (set_direction) and without it (a direct
// write to `direction`, which must be noticed).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <random>

#include "volumes/volume.h"

namespace octomesh {
namespace {

Mat3 random_rotation(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
}

GridGeometry random_grid(std::mt19937_64& rng, const Mat3& direction) {
  std::uniform_real_distribution<double> spacing(0.2, 3.0), offset(-200.0, 200.0);
  GridGeometry g;
  g.dims = {181, 217, 181};
  g.spacing = Vec3(spacing(rng), spacing(rng), spacing(rng));
  g.origin = Vec3(offset(rng), offset(rng), offset(rng));
  g.set_direction(direction);
  return g;
}

TEST(VolumesGeometry, RoundTripThroughRotatedAnisotropicGrids) {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> index(-20.0, 240.0), u(-1.0, 1.0);
  for (int grid = 0; grid < 60; ++grid) {
    Mat3 d = random_rotation(rng);
    if (grid % 3 == 1) d.col(0) = -d.col(0);  // mirrored (det -1), as LPS/RAS flips give
    if (grid % 3 == 2) d.col(2) += 0.3 * d.col(0);  // sheared (not orthogonal)
    const GridGeometry g = random_grid(rng, d);
    EXPECT_EQ(g.direction, d);
    EXPECT_NEAR((g.inverse_direction() * d - Mat3::Identity()).norm(), 0.0, 1e-14);
    for (int s = 0; s < 200; ++s) {
      const Vec3 p(index(rng), index(rng), index(rng));
      const Vec3 x = g.to_physical(p);
      EXPECT_NEAR((x - (g.origin + d * g.spacing.cwiseProduct(p))).norm(), 0.0, 1e-12);
      EXPECT_NEAR((g.to_index(x) - p).norm(), 0.0, 1e-12 * std::max(1.0, p.norm()));
      // The gradient of the linear function f(index) = c . index in physical space is the w
      // with w . (x - origin) = c . index, i.e. c = S D^T w.
      const Vec3 c(u(rng), u(rng), u(rng));
      const Vec3 w = g.gradient_to_physical(c);
      EXPECT_NEAR((g.spacing.cwiseProduct(d.transpose() * w) - c).norm(), 0.0, 1e-12);
    }
  }
}

TEST(VolumesGeometry, DirectWritesToTheDirectionAreHonoured) {
  std::mt19937_64 rng(32);
  GridGeometry g = random_grid(rng, random_rotation(rng));
  const GridGeometry cached = g;
  // A direct write after set_direction: the cache belongs to the old matrix and is not used.
  const Mat3 other = random_rotation(rng);
  g.direction = other;
  EXPECT_NEAR((g.inverse_direction() - other.inverse()).norm(), 0.0, 1e-14);
  // One entry changed in place.
  GridGeometry h = cached;
  h.direction(0, 0) = -h.direction(0, 0);
  EXPECT_NEAR((h.inverse_direction() - h.direction.inverse()).norm(), 0.0, 1e-12);
  std::uniform_real_distribution<double> index(0.0, 180.0);
  for (int s = 0; s < 100; ++s) {
    const Vec3 p(index(rng), index(rng), index(rng));
    EXPECT_NEAR((g.to_index(g.to_physical(p)) - p).norm(), 0.0, 1e-12 * std::max(1.0, p.norm()));
    EXPECT_NEAR((h.to_index(h.to_physical(p)) - p).norm(), 0.0, 1e-12 * std::max(1.0, p.norm()));
    // The copy keeps its own cache, for its own direction.
    EXPECT_NEAR((cached.to_index(cached.to_physical(p)) - p).norm(), 0.0,
                1e-12 * std::max(1.0, p.norm()));
  }
  // A default grid: identity direction, identity inverse.
  const GridGeometry plain;
  EXPECT_EQ(plain.inverse_direction(), Mat3::Identity());
  EXPECT_EQ(plain.to_index(Vec3(1.5, -2, 7)), Vec3(1.5, -2, 7));
}

}  // namespace
}  // namespace octomesh
