// surface_error's search reaches the nearest surface point between its lines (foot-point
// iteration), on the ch2better cell where the lines alone gave every method 0.810 voxel.
#include <gtest/gtest.h>

#include <cmath>

#include "contour/surface_error.h"
#include "volumes/grid_field.h"

namespace octomesh {
namespace {

// A 4^3 grid whose middle cell [1, 2]^3 has the corner values of ch2better's cell (179, 78, 193)
// (x fastest: 0 62 61 60 / 60 63 60 0); every other sample copies the nearest corner of that cell.
Volume ch2better_cell() {
  const float corner[8] = {0, 62, 61, 60, 60, 63, 60, 0};
  Volume v;
  v.geometry.dims = {4, 4, 4};
  v.values.resize(64);
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i) {
        const int c = (i >= 2) + 2 * (j >= 2) + 4 * (k >= 2);
        v.values[static_cast<size_t>(i + 4 * (j + 4 * k))] = corner[c];
      }
  return v;
}

// The nearest lattice point (spacing h) of the other sign within radius r: an upper bound of the
// true distance, below it by at most h sqrt(3) / 2.
double brute_force(const GridField& f, double iso, const Vec3& p, double h, double r) {
  const bool in = f.value(p) >= iso;
  const int n = static_cast<int>(r / h);
  double best = 1e9;
  for (int k = -n; k <= n; ++k)
    for (int j = -n; j <= n; ++j)
      for (int i = -n; i <= n; ++i) {
        const Vec3 d = h * Vec3(i, j, k);
        const double l = d.norm();
        if (l >= best) continue;
        const Vec3 q = p + d;
        bool off = false;
        for (int a = 0; a < 3; ++a)
          off = off || q[a] < 0.0 || q[a] > static_cast<double>(f.geometry().dims[static_cast<size_t>(a)] - 1);
        if (off) continue;
        if ((f.value(q) >= iso) != in) best = l;
      }
  return best;
}

TEST(SurfaceErrorFootPoint, Ch2betterCellBetweenTheLines) {
  const Volume v = ch2better_cell();
  const VolumeField field(v);
  // The centroid of the triangle through the crossings near corner 7 (1, 1, 0), (0, 1, 1) and
  // (1, 0.048, 1), in grid coordinates of the middle cell.
  const Vec3 p = Vec3(1, 1, 1) + Vec3(2.0 / 3.0, (2.0 + 3.0 / 63.0) / 3.0, 2.0 / 3.0);
  const double d = distance_to_isosurface(field, 60.0, p);
  const double brute = brute_force(field, 60.0, p, 0.01, 1.2);
  // The lines alone found 0.81 here; the nearest surface point is about 0.70 away.
  EXPECT_LT(brute, 0.75);
  EXPECT_LE(d, brute + 1e-3);
  EXPECT_GE(d, brute - 0.01);
  Vec3 q;
  ASSERT_TRUE(nearest_isosurface_point(field, 60.0, p, &q));
  EXPECT_NEAR((q - p).norm(), d, 1e-5);
  EXPECT_NEAR(field.value(q), 60.0, 1e-3);
}

TEST(SurfaceErrorFootPoint, SphereDistancesAreExactOffTheLines) {
  // f = |x - c| on a fine grid: the distance to the sphere of radius 5 is | |p - c| - 5 |.
  GridGeometry g;
  g.dims = {24, 24, 24};
  Volume v;
  v.geometry = g;
  v.values.resize(static_cast<size_t>(g.sample_count()));
  const Vec3 c(11.3, 11.6, 11.2);
  for (int k = 0; k < 24; ++k)
    for (int j = 0; j < 24; ++j)
      for (int i = 0; i < 24; ++i)
        v.values[static_cast<size_t>(g.flat_index(i, j, k))] =
            static_cast<float>(10.0 - (Vec3(i, j, k) - c).norm());
  const VolumeField field(v);
  for (const Vec3& p : {Vec3(11.3, 11.6, 17.4), Vec3(15.0, 14.0, 12.0), Vec3(8.0, 8.5, 9.0)}) {
    const double d = distance_to_isosurface(field, 5.0, p);
    const double brute = brute_force(field, 5.0, p, 0.01, 1.5);
    EXPECT_LE(d, brute + 1e-3) << p.transpose();
    EXPECT_GE(d, brute - 0.01) << p.transpose();
  }
}

}  // namespace
}  // namespace octomesh
