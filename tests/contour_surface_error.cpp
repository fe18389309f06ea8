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
  // The same sphere sampled on the grid: trilinear interpolation of the distance moves the
  // surface by less than (1/8) h^2 * trace|Hessian| <= (1/8) h^2 * 2 / 9.5 mm, i.e. 0.013 voxel
  // here; the face centroids lie up to the icosphere's sag (0.022 voxel) deeper than its points.
  const double radius = 10.0, offset = -0.5, h = 0.5;  // 1 voxel inside
  GridGeometry g;
  g.dims = {51, 51, 51};
  g.spacing = Vec3::Constant(h);
  g.origin = Vec3::Constant(-12.5);
  const Volume vol = sample_implicit(SphereDistance(radius), g);
  const VolumeField field(vol);
  const Mesh m = icosphere(4, radius + offset);
  const SurfaceErrorStats s = surface_error(m, field, 0.0);
  EXPECT_EQ(s.beyond_search, 0u);
  EXPECT_GT(s.median, 1.0);  // measured 1.0078
  EXPECT_LT(s.median, 1.013);
  EXPECT_GT(s.max, 1.0);
  EXPECT_LT(s.max, 1.0 + 0.013 + 0.022);  // measured 1.0184
}

// f = R^2 - |x|^2: the first-order estimate |f - iso| / |grad f| is wrong away from the surface
// (at |x| = R + d it gives d (2 R + d) / (2 (R + d))), the distance along the gradient line is
// exactly d, inside and outside.
class SphereSquared final : public ImplicitFunction {
 public:
  explicit SphereSquared(double r) : r_(r) {}
  double value(const Vec3& x) const override { return r_ * r_ - x.squaredNorm(); }
  Vec3 gradient(const Vec3& x) const override { return -2.0 * x; }
  std::pair<Vec3, Vec3> bounds() const override {
    return {Vec3::Constant(-r_), Vec3::Constant(r_)};
  }

 private:
  double r_;
};

TEST(SurfaceError, DistanceAlongTheGradientNotFirstOrder) {
  GridGeometry g;
  g.dims = {41, 41, 41};
  g.spacing = Vec3::Constant(0.5);  // 1 voxel = 0.5 mm
  g.origin = Vec3::Constant(-10.0);
  const ImplicitField field(std::make_shared<SphereSquared>(4.0), g);
  const Vec3 dir = Vec3(1.0, 2.0, -2.0) / 3.0;
  // 2 voxels outside, 1.5 voxels inside, 0.3 voxel outside (physical radius 4 + d / 2).
  Mesh m;
  for (double d : {2.0, -1.5, 0.3}) m.points.push_back((4.0 + 0.5 * d) * dir);
  m.tris.add({0, 1, 2});
  const Vec3 c = g.to_index((m.points[0] + m.points[1] + m.points[2]) / 3.0);
  // The corners lie on one ray, so the centroid does too, at radius 4.1333 mm: 0.2667 voxel.
  const double c_distance = 2.0 * (g.to_physical(c).norm() - 4.0);
  ASSERT_NEAR(c_distance, 0.8 / 3.0, 1e-9);
  const SurfaceErrorStats s = surface_error(m, field, 0.0);
  EXPECT_EQ(s.samples, 4u);
  EXPECT_NEAR(s.max, 2.0, 1e-6);
  EXPECT_NEAR(s.median, 0.3, 1e-6);  // of 2, 1.5, 0.3 and 0.2667
  EXPECT_NEAR(distance_to_isosurface(field, 0.0, c), c_distance, 1e-6);
  EXPECT_NEAR(distance_to_isosurface(field, 0.0, g.to_index(m.points[2])), 0.3, 1e-6);
  // The first-order estimate at the first point: f = 16 - 25 mm^2, |grad f| = 10 / mm = 5 per
  // voxel, so 1.8 voxels instead of 2.
  const Vec3 p0 = g.to_index(m.points[0]);
  EXPECT_NEAR(std::fabs(field.value(p0)) / field.gradient(p0).norm(), 1.8, 1e-9);
}

TEST(SurfaceError, FlatFieldIsClosedHalfAVoxelPastTheGrid) {
  // A constant field inside everywhere: the surface is where the octree closes it, half a voxel
  // beyond the outermost samples (index -0.5 and dims - 0.5).
  GridGeometry g;
  g.dims = {4, 4, 4};
  Volume vol;
  vol.geometry = g;
  vol.values.assign(64, 5.0f);
  const VolumeField field(vol);
  Mesh m;
  m.points = {Vec3(1, 1, 1), Vec3(2, 1, 1), Vec3(1, 2, 1), Vec3(1, 1, 2.75)};
  m.tris.add({0, 1, 2});
  m.tris.add({0, 1, 3});
  const SurfaceErrorStats in = surface_error(m, field, 4.0);
  EXPECT_EQ(in.samples, 6u);
  EXPECT_EQ(in.zero_gradient, 6u);
  EXPECT_EQ(in.beyond_search, 0u);
  EXPECT_NEAR(in.max, 1.5, 1e-6);     // the first three points and both centroids
  EXPECT_NEAR(in.median, 1.5, 1e-6);  // the fourth point is 0.75 from the face z = 3.5
  EXPECT_NEAR(distance_to_isosurface(field, 4.0, Vec3(1, 1, 2.75)), 0.75, 1e-6);
  // On the isovalue: zero error.
  const SurfaceErrorStats on = surface_error(m, field, 5.0);
  EXPECT_EQ(on.max, 0.0);
  // Above every sample: no surface at all, reported as beyond the search radius.
  const SurfaceErrorStats none = surface_error(m, field, 6.0);
  EXPECT_EQ(none.beyond_search, 6u);
  EXPECT_EQ(none.max, std::numeric_limits<double>::infinity());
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
