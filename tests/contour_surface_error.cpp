// surface_error on analytic fields where the distance to the isosurface is known exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>

#include "common/errors.h"
#include "contour/surface_error.h"
#include "tests/test_meshes.h"

namespace octomesh {
namespace {

using test_meshes::icosphere;

// A rotated, anisotropic grid: 30 degrees about z, spacing (0.5, 0.25, 2) mm.
GridGeometry tilted_grid(std::int64_t n) {
  GridGeometry g;
  g.dims = {n, n, n};
  g.spacing = Vec3(0.5, 0.25, 2.0);
  g.origin = Vec3(-3.0, 1.0, 2.0);
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  g.direction << c, -s, 0, s, c, 0, 0, 0, 1;
  return g;
}

// Samples of f(x) = n . x (mm) on the grid. Trilinear interpolation reproduces it exactly.
Volume linear_volume(const GridGeometry& g, const Vec3& normal) {
  Volume v;
  v.geometry = g;
  v.values.resize(static_cast<size_t>(g.sample_count()));
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i) {
        const Vec3 x = g.to_physical(Vec3(double(i), double(j), double(k)));
        v.values[static_cast<size_t>(g.flat_index(i, j, k))] = static_cast<float>(normal.dot(x));
      }
  return v;
}

TEST(SurfaceError, TiltedPlaneInARotatedAnisotropicGrid) {
  const GridGeometry g = tilted_grid(12);
  const Vec3 normal(0.25, 0.5, 0.0);  // f = 0.25 x + 0.5 y (mm); |grad_phys| = 0.559
  const Volume vol = linear_volume(g, normal);
  const VolumeField field(vol);
  const double iso = normal.dot(g.to_physical(Vec3(6, 6, 6)));
  // The index-space gradient: S D^T grad_phys.
  const double slope = g.spacing.cwiseProduct(g.direction.transpose() * normal).norm();
  // One triangle whose corners are at f - iso = 0.1, 0.2, 0.3 (along the normal from the centre
  // of the grid, spread sideways in the plane): samples 0.1, 0.2, 0.3 and the centroid 0.2.
  const Vec3 centre = g.to_physical(Vec3(6, 6, 6));
  const Vec3 unit = normal / normal.squaredNorm();  // f(centre + t unit) = iso + t
  const Vec3 along = Vec3(-normal.y(), normal.x(), 0.0).normalized();
  Mesh m;
  m.points = {centre + 0.1 * unit - 1.0 * along, centre + 0.2 * unit + 1.0 * along,
              centre + 0.3 * unit + Vec3(0, 0, 3.0)};
  m.tris.add({0, 1, 2});
  const SurfaceErrorStats s = surface_error(m, field, iso);
  EXPECT_EQ(s.samples, 4u);
  EXPECT_NEAR(s.median, 0.2 / slope, 1e-5);
  EXPECT_NEAR(s.max, 0.3 / slope, 1e-5);
  EXPECT_EQ(s.zero_gradient, 0u);
}

TEST(SurfaceError, QuadsUseTheirCentroidAndUnusedPointsAreSkipped) {
  const GridGeometry g = tilted_grid(10);
  const Vec3 normal(1.0, 0.0, 0.0);
  const Volume vol = linear_volume(g, normal);
  const VolumeField field(vol);
  const Vec3 centre = g.to_physical(Vec3(5, 5, 5));
  const double iso = centre.x();
  const double slope = g.spacing.cwiseProduct(g.direction.transpose() * normal).norm();
  // A quad in the plane x = iso + 0.4 and a point far off that no face uses.
  Mesh m;
  for (const auto& [dy, dz] : {std::pair{-1.0, -1.0}, {1.0, -1.0}, {1.0, 1.0}, {-1.0, 1.0}})
    m.points.push_back(centre + Vec3(0.4, dy, dz));
  m.points.push_back(centre + Vec3(3.0, 0, 0));
  m.quads.add({0, 1, 2, 3});
  const SurfaceErrorStats s = surface_error(m, field, iso);
  EXPECT_EQ(s.samples, 5u);
  EXPECT_NEAR(s.median, 0.4 / slope, 1e-5);
  EXPECT_NEAR(s.max, 0.4 / slope, 1e-5);
}

// The signed distance to a sphere, positive inside: exact value and gradient.
class SphereDistance final : public ImplicitFunction {
 public:
  explicit SphereDistance(double r) : r_(r) {}
  double value(const Vec3& x) const override { return r_ - x.norm(); }
  Vec3 gradient(const Vec3& x) const override { return -x.normalized(); }
  std::pair<Vec3, Vec3> bounds() const override {
    return {Vec3::Constant(-r_), Vec3::Constant(r_)};
  }

 private:
  double r_;
};


// Largest relative sag of a face centroid below the sphere: max over faces of 1 - |c| / radius.
double max_relative_sag(const Mesh& m, double radius) {
  double sag = 0.0;
  for (const auto& f : m.tris.cells) {
    const Vec3 c = (m.points[size_t(f[0])] + m.points[size_t(f[1])] + m.points[size_t(f[2])]) / 3;
    sag = std::max(sag, 1.0 - c.norm() / radius);
  }
  return sag;
}

TEST(SurfaceError, SphereMeshOffsetOutwardsFromAnExactField) {
  const double radius = 10.0, offset = 0.25, h = 0.5;  // error at the vertices: 0.5 voxel
  GridGeometry g;
  g.dims = {51, 51, 51};
  g.spacing = Vec3::Constant(h);
  g.origin = Vec3::Constant(-12.5);
  const ImplicitField field(std::make_shared<SphereDistance>(radius), g);
  const Mesh m = icosphere(4, radius + offset);
  const double sag = max_relative_sag(m, radius + offset) * (radius + offset);
  ASSERT_LT(sag, 0.02);  // 0.0117 mm for this icosphere
  ASSERT_GT(sag, 0.001);
  const SurfaceErrorStats s = surface_error(m, field, 0.0);
  EXPECT_EQ(s.samples, m.points.size() + m.tris.size());
  EXPECT_NEAR(s.max, offset / h, 1e-9);
  // The median is a centroid (there are twice as many faces as points), at most `sag` deeper.
  EXPECT_LE(s.median, offset / h);
  EXPECT_GE(s.median, (offset - sag) / h - 1e-9);
  EXPECT_LT(s.median, offset / h - 1e-6);
}

TEST(SurfaceError, SphereMeshOnItsSampledField) {
  // The same sphere sampled on the grid: trilinear interpolation of the distance adds an error
  // below (1/8) h^2 * trace|Hessian| <= (1/8) h^2 * 2 / 9.5 mm, i.e. below 0.0066 mm = 0.013
  // voxel here; the gradient of the interpolant differs from 1 by a few percent at most.
  const double radius = 10.0, offset = -0.5, h = 0.5;  // 1 voxel inside
  GridGeometry g;
  g.dims = {51, 51, 51};
  g.spacing = Vec3::Constant(h);
  g.origin = Vec3::Constant(-12.5);
  const Volume vol = sample_implicit(SphereDistance(radius), g);
  const VolumeField field(vol);
  const Mesh m = icosphere(4, radius + offset);
  const SurfaceErrorStats s = surface_error(m, field, 0.0);
  EXPECT_NEAR(s.median, 1.0, 0.015);  // measured 1.005
  EXPECT_GT(s.max, 1.0);
  EXPECT_LT(s.max, 1.06);  // measured 1.049 (the interpolant's gradient is shorter than 1)
}

TEST(SurfaceError, FlatFieldGivesInfiniteError) {
  GridGeometry g;
  g.dims = {4, 4, 4};
  Volume vol;
  vol.geometry = g;
  vol.values.assign(64, 5.0f);
  const VolumeField field(vol);
  Mesh m;
  m.points = {Vec3(1, 1, 1), Vec3(2, 1, 1), Vec3(1, 2, 1)};
  m.tris.add({0, 1, 2});
  const SurfaceErrorStats off = surface_error(m, field, 4.0);
  EXPECT_EQ(off.zero_gradient, 4u);
  EXPECT_EQ(off.max, std::numeric_limits<double>::infinity());
  const SurfaceErrorStats on = surface_error(m, field, 5.0);
  EXPECT_EQ(on.zero_gradient, 4u);
  EXPECT_EQ(on.max, 0.0);
}

TEST(SurfaceError, BadInputThrows) {
  GridGeometry g;
  g.dims = {4, 4, 4};
  Volume vol;
  vol.geometry = g;
  vol.values.assign(64, 1.0f);
  const VolumeField field(vol);
  Mesh empty;
  empty.points = {Vec3(1, 1, 1)};
  EXPECT_THROW(surface_error(empty, field, 0.0), InputError);
  Mesh bad;
  bad.points = {Vec3(1, 1, 1), Vec3(2, 1, 1)};
  bad.tris.add({0, 1, 2});
  EXPECT_THROW(surface_error(bad, field, 0.0), InputError);
}

}  // namespace
}  // namespace octomesh
