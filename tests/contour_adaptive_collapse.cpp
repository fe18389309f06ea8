// Adaptive dual contouring with edges collapsed across leaves (SurfaceOptions::collapse_tol,
// contour/surface_collapse.h): the same topology as the uniform surface, closed and oriented
// (every edge in exactly two faces, once each way), no self-intersecting pair (exact test), far
// fewer triangles, every sample within the tolerance where a collapse made it.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "common/errors.h"
#include "contour/adaptive_dc.h"
#include "contour/surface.h"
#include "contour/surface_error.h"
#include "quality/self_intersection.h"
#include "quality/validate.h"
#include "tests/contour_adaptive_fixtures.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

using adaptive_test::brain_options;
using adaptive_test::ch2bet;
using adaptive_test::expect_closed_outward;

struct CollapseCase {
  const char* spec;
  int resolution;
  int euler;            // 1: the surface's without the collapse (equal to the uniform one)
  double max_fraction;  // collapsed triangles / adaptive triangles without the collapse
  double max_error;     // voxels, over vertices and face centroids
};

class CollapsedShapes : public ::testing::TestWithParam<CollapseCase> {};

TEST_P(CollapsedShapes, SameTopologyFewerFacesNoIntersection) {
  const CollapseCase cc = GetParam();
  const ImplicitPtr f = parse_implicit(cc.spec);
  ImplicitField field(f, grid_for(*f, cc.resolution));
  SurfaceOptions o;
  const Mesh plain = adaptive_dual_contour(field, o);
  o.collapse_tol = 0.4;
  AdaptiveStats st;
  const Mesh m = adaptive_dual_contour(field, o, &st);
  const SurfaceCheck c = check_surface(m);
  expect_closed_outward(c);
  EXPECT_EQ(c.euler_characteristic,
            cc.euler == 1 ? check_surface(plain).euler_characteristic : cc.euler);
  EXPECT_EQ(c.components, check_surface(plain).components);
  EXPECT_EQ(find_self_intersections(m).pairs, 0u);
  EXPECT_GT(st.collapse.collapses, 0);
  EXPECT_EQ(st.triangles, static_cast<std::int64_t>(m.tris.size()));
  const double fraction = static_cast<double>(m.tris.size()) / static_cast<double>(plain.tris.size());
  EXPECT_LT(fraction, cc.max_fraction);
  // Samples made or refitted by the collapse are within 0.4 voxel.
  const SurfaceErrorStats e = surface_error(m, field, 0.0);
  EXPECT_LT(e.max, cc.max_error);
  std::printf("%s: %zu -> %zu triangles (%.3f), error median %.4f max %.4f\n", cc.spec,
              plain.tris.size(), m.tris.size(), fraction, e.median, e.max);
}

INSTANTIATE_TEST_SUITE_P(Implicit, CollapsedShapes,
                         ::testing::Values(CollapseCase{"sphere", 64, 2, 0.16, 0.401},
                                           CollapseCase{"torus", 96, 0, 0.09, 0.401},
                                           CollapseCase{"double-torus", 96, -2, 0.11, 0.401},
                                           CollapseCase{"gyroid", 48, 1, 0.16, 0.401}));

TEST(ContourAdaptiveCollapse, NegativeToleranceIsBadInput) {
  const ImplicitPtr f = make_sphere(Vec3::Zero(), 10.0);
  ImplicitField field(f, grid_for(*f, 24));
  SurfaceOptions o;
  o.collapse_tol = -0.1;
  EXPECT_THROW(adaptive_dual_contour(field, o), InputError);
}

TEST(ContourAdaptiveCollapse, QuadsAreNotCollapsed) {
  const ImplicitPtr f = parse_implicit("torus");
  ImplicitField field(f, grid_for(*f, 48));
  SurfaceOptions o;
  o.quads = true;
  const Mesh plain = adaptive_dual_contour(field, o);
  o.collapse_tol = 0.4;
  AdaptiveStats st;
  const Mesh m = adaptive_dual_contour(field, o, &st);
  EXPECT_EQ(st.collapse.collapses, 0);
  EXPECT_EQ(m.quads.cells, plain.quads.cells);
}

TEST(ContourAdaptiveCollapse, Ch2betBrainKeepsTopologyWithoutSelfIntersections) {
  VolumeField field(ch2bet());
  const SurfaceOptions o = brain_options(kCliCollapseTol);
  AdaptiveStats st;
  const Mesh m = adaptive_dual_contour(field, o, &st);
  const SurfaceCheck c = check_surface(m);
  expect_closed_outward(c);
  // The uniform surface's topology (tests/contour_adaptive.cpp checks it equals the uniform one).
  EXPECT_EQ(c.euler_characteristic, 1484);
  EXPECT_EQ(c.components, 978);
  EXPECT_EQ(find_self_intersections(m).pairs, 0u);
  // Flying Edges gives 604,564 triangles (ANCHORS.md); a third of it is 201,521. 50,448 when
  // this was written (60,290 before the distance bound looked beyond the gradient line, which
  // refused collapses whose samples were within the tolerance: the median grew with them).
  EXPECT_LT(m.tris.size(), 51000u);
  const SurfaceErrorStats e = surface_error(m, field, 60.0);
  EXPECT_LT(e.median, 0.062);  // 0.0605
  // The goal: 0.4818 when this was written, a face centroid of the collapse. 0.579 before
  // surface_error looked at the grid edges of zero-thickness inside sets (a sheet of samples
  // 59-61 between zeros at x = 93: true distance 0.409) and before the refit kept its faces'
  // centroids from getting worse (a face at 0.529); 0.737 before the octree split its coarse
  // leaves beyond distance_tol. tests/contour_adaptive_sheets.cpp has blocks around those voxels.
  EXPECT_LE(e.max, 0.5);
  std::printf("ch2bet: %zu triangles, error median %.4f max %.4f, %lld collapses, %lld splits\n",
              m.tris.size(), e.median, e.max, static_cast<long long>(st.collapse.collapses),
              static_cast<long long>(st.collapse.split_faces));
}

}  // namespace
}  // namespace octomesh
