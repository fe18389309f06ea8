// Adaptive dual contouring: closed oriented 2-manifolds with the expected topology on analytic
// shapes, far fewer faces than the uniform surface at a bounded error, a 4096^3 implicit grid
// sampled only near the surface, and the Colin27 brain.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <string>

#include "common/errors.h"
#include "contour/adaptive_dc.h"
#include "contour/surface.h"
#include "contour/surface_error.h"
#include "quality/self_intersection.h"
#include "quality/validate.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"
#include "tests/contour_adaptive_fixtures.h"

namespace octomesh {
namespace {

using adaptive_test::brain_options;
using adaptive_test::ch2bet;
using adaptive_test::expect_closed_outward;

// Counts what the octree asks of a field.
class CountingField final : public GridField {
 public:
  explicit CountingField(const GridField& f) : f_(f) {}
  const GridGeometry& geometry() const override { return f_.geometry(); }
  float sample(std::int64_t i, std::int64_t j, std::int64_t k) const override {
    ++samples;
    return f_.sample(i, j, k);
  }
  double value(const Vec3& p) const override {
    ++values;
    return f_.value(p);
  }
  Vec3 gradient(const Vec3& p) const override {
    ++gradients;
    return f_.gradient(p);
  }
  mutable std::atomic<std::int64_t> samples{0}, values{0}, gradients{0};

 private:
  const GridField& f_;
};

struct ShapeCase {
  const char* spec;
  int resolution;
  int euler;          // expected Euler characteristic; 1 = take the uniform surface's
  double volume_tol;  // relative error of the enclosed volume against the exact one (< 0: none)
};

class AdaptiveShapes : public ::testing::TestWithParam<ShapeCase> {};

TEST_P(AdaptiveShapes, ClosedManifoldFewerFacesBoundedError) {
  const ShapeCase sc = GetParam();
  const ImplicitPtr f = parse_implicit(sc.spec);
  ImplicitField field(f, grid_for(*f, sc.resolution));
  SurfaceOptions o;
  AdaptiveStats st;
  const Mesh m = adaptive_dual_contour(field, o, &st);
  const SurfaceCheck c = check_surface(m);
  expect_closed_outward(c);
  EXPECT_EQ(find_self_intersections(m).pairs, 0u);

  const Mesh u = extract_surface(field, o);
  const SurfaceCheck uc = check_surface(u);
  EXPECT_EQ(c.euler_characteristic, sc.euler == 1 ? uc.euler_characteristic : sc.euler);
  EXPECT_EQ(c.components, uc.components);
  // Far fewer faces than the uniform surface of the same grid.
  EXPECT_LT(static_cast<double>(m.tris.size()), 0.45 * static_cast<double>(u.tris.size()));
  EXPECT_EQ(st.triangles, static_cast<std::int64_t>(m.tris.size()));
  EXPECT_GT(st.surface_leaves, 0);
  // Geometric error in voxels (first-order distance to the isosurface).
  const SurfaceErrorStats e = surface_error(m, field, 0.0);
  EXPECT_LT(e.median, 0.05);
  EXPECT_LT(e.max, 0.5);
  if (sc.volume_tol > 0.0) {
    EXPECT_NEAR(c.enclosed_volume / f->exact_volume(), 1.0, sc.volume_tol);
  }
}

INSTANTIATE_TEST_SUITE_P(Implicit, AdaptiveShapes,
                         ::testing::Values(ShapeCase{"sphere", 64, 2, 0.005},
                                           ShapeCase{"torus", 96, 0, 0.01},
                                           ShapeCase{"double-torus", 96, -2, -1.0},
                                           ShapeCase{"gyroid", 80, 1, -1.0}));

TEST(ContourAdaptive, QuadsAreTheTrianglesBeforeTheSplit) {
  const ImplicitPtr f = parse_implicit("torus");
  ImplicitField field(f, grid_for(*f, 64));
  SurfaceOptions o;
  const Mesh t = adaptive_dual_contour(field, o);
  o.quads = true;
  AdaptiveStats st;
  const Mesh q = adaptive_dual_contour(field, o, &st);
  ASSERT_EQ(st.repair_rounds, 0);
  EXPECT_GT(q.quads.size(), 0u);
  EXPECT_GT(q.tris.size(), 0u);  // rings of 3 leaves next to finer ones
  EXPECT_EQ(t.tris.size(), 2 * q.quads.size() + q.tris.size());
  EXPECT_EQ(t.points.size(), q.points.size());
  const SurfaceCheck c = check_surface(q);
  expect_closed_outward(c);
  EXPECT_EQ(c.euler_characteristic, 0);
}

TEST(ContourAdaptive, MirroredGridStaysOutward) {
  const ImplicitPtr f = make_sphere(Vec3::Zero(), 10.0);
  GridGeometry g = grid_for(*f, 32);
  g.direction(0, 0) = -1.0;
  g.origin.x() = -g.origin.x();  // the mirrored x axis runs from the high end
  ImplicitField field(f, g);
  const Mesh m = adaptive_dual_contour(field, SurfaceOptions());
  const SurfaceCheck c = check_surface(m);
  expect_closed_outward(c);
  EXPECT_EQ(c.euler_characteristic, 2);
}

TEST(ContourAdaptive, ExtractSurfaceDispatchesHere) {
  const ImplicitPtr f = parse_implicit("double-torus");
  ImplicitField field(f, grid_for(*f, 48));
  SurfaceOptions o;
  o.adaptive = true;
  const Mesh a = extract_surface(field, o);
  const Mesh b = adaptive_dual_contour(field, o);
  EXPECT_EQ(a.tris.cells, b.tris.cells);
  EXPECT_EQ(a.points.size(), b.points.size());
}

TEST(ContourAdaptive, BadInputIsReported) {
  const ImplicitPtr f = make_sphere(Vec3::Zero(), 10.0);
  ImplicitField field(f, grid_for(*f, 24));
  SurfaceOptions o;
  o.iso = 100.0;  // above every value of the field
  EXPECT_THROW(adaptive_dual_contour(field, o), MeshingError);
  o.iso = 0.0;
  o.octree.max_level = 12;
  EXPECT_THROW(adaptive_dual_contour(field, o), InputError);
}

TEST(ContourAdaptive, Sphere4096IsSampledOnlyNearItsSurface) {
  GridGeometry g;
  g.dims = {4095, 4095, 4095};
  g.origin = Vec3::Constant(-2047.0);
  const double radius = 1800.0;
  ImplicitField exact(make_sphere(Vec3(0.3, -0.2, 0.1), radius), g);
  CountingField field(exact);
  SurfaceOptions o;
  o.octree.error_tol = 2.0;
  AdaptiveStats st;
  const Mesh m = adaptive_dual_contour(field, o, &st);
  const SurfaceCheck c = check_surface(m);
  expect_closed_outward(c);
  EXPECT_EQ(c.euler_characteristic, 2);
  // Samples asked for: a tiny fraction of the 6.9e10 grid vertices.
  const double grid = 4095.0 * 4095.0 * 4095.0;
  const double asked = static_cast<double>(field.samples.load() + field.values.load());
  EXPECT_LT(asked, 1e-3 * grid);
  // The leaves, and so memory, follow the surface: the sphere has 4.1e7 voxels^2 of area.
  EXPECT_LT(static_cast<double>(st.leaves), 0.05 * 4.0 * M_PI * radius * radius);
  EXPECT_NEAR(c.enclosed_volume / (4.0 / 3.0 * M_PI * radius * radius * radius), 1.0, 1e-3);
  const SurfaceErrorStats e = surface_error(m, exact, 0.0);
  EXPECT_LT(e.median, 0.05);
  EXPECT_LT(e.max, 1.5);  // cells of 32 and 64 voxels on a sphere of radius 1800 voxels
}

TEST(ContourAdaptive, Ch2betBrainIsAClosedManifold) {
  VolumeField field(ch2bet());
  SurfaceOptions o = brain_options(0.0);
  o.octree.distance_tol = 0.0;  // the feature-sensitive error alone
  AdaptiveStats st;
  const Mesh m = adaptive_dual_contour(field, o, &st);
  const SurfaceCheck c = check_surface(m);
  expect_closed_outward(c);
  const Mesh u = extract_surface(field, SurfaceOptions{60.0, false, false, OctreeOptions()});
  EXPECT_LT(static_cast<double>(m.tris.size()), 0.45 * static_cast<double>(u.tris.size()));
  const SurfaceErrorStats e = surface_error(m, field, 60.0);
  EXPECT_LT(e.median, 0.1);
  // Mass-point vertices keep the surface nearly free of self-intersections; a handful of pairs
  // between coarse cells remain (6 when this was written): a regression guard, not the goal.
  EXPECT_LE(find_self_intersections(m).pairs, 10u);
}

TEST(ContourAdaptive, Ch2betBrainKeepsTheUniformTopologyWithinHalfAVoxelOfThePlane) {
  // The default distance_tol (0.5 voxel): every coarse leaf's crossings lie within half a voxel
  // of its vertex's tangent plane, and Ju's topology-safe collapse keeps the Euler characteristic
  // and the components of the voxel-level surface exactly.
  VolumeField field(ch2bet());
  SurfaceOptions o = brain_options(0.0);
  ASSERT_EQ(o.octree.distance_tol, 0.5);
  const Mesh m = adaptive_dual_contour(field, o);
  const SurfaceCheck c = check_surface(m);
  expect_closed_outward(c);
  const Mesh u = extract_surface(field, SurfaceOptions{60.0, false, false, OctreeOptions()});
  const SurfaceCheck uc = check_surface(u);
  EXPECT_EQ(c.euler_characteristic, uc.euler_characteristic);  // 1484
  EXPECT_EQ(c.components, uc.components);                      // 978
  // 431,168 triangles against 605,332 when this was written.
  EXPECT_LT(static_cast<double>(m.tris.size()), 0.75 * static_cast<double>(u.tris.size()));
  const SurfaceErrorStats e = surface_error(m, field, 60.0);
  EXPECT_LT(e.median, 0.03);  // 0.026
  EXPECT_LT(e.max, 0.75);     // 0.73: the goal is 0.5
  // A regression guard (12 pairs when this was written), not the goal of 0.
  EXPECT_LE(find_self_intersections(m).pairs, 12u);
}

}  // namespace
}  // namespace octomesh
