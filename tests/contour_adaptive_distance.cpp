// Adaptive dual contouring with the distance rule (options.octree.distance_tol, adaptive_dc.h):
// the leaves coarser than the voxel level are split until their vertices and the centroids of
// their faces lie within distance_tol of the isosurface, measured here by surface_error's own
// nearest-point search (an independent upper bound of the true distance), on the real brain and
// on an implicit gyroid (whose coarse QEF vertices and big faces left it by up to 1.2 voxels at
// 128^3 before the rule).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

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

TEST(ContourAdaptiveDistance, Ch2betCoarseLeavesStayWithinTheDistanceTolerance) {
  VolumeField field(ch2bet());
  SurfaceOptions o = brain_options(0.0);
  ASSERT_EQ(o.octree.distance_tol, 0.5);
  AdaptiveStats st;
  AdaptiveSurfaceMap map;
  const Mesh m = adaptive_dual_contour(field, o, &st, &map);
  const SurfaceCheck c = check_surface(m);
  EXPECT_TRUE(c.closed_manifold());
  EXPECT_TRUE(c.oriented());
  EXPECT_EQ(c.euler_characteristic, 1484);  // the uniform surface's
  EXPECT_EQ(c.components, 978);
  EXPECT_GT(st.distance_rounds, 0);
  EXPECT_GT(st.distance_leaves, 0);

  // The level of each vertex's leaf.
  const Octree& tree = *map.tree;
  std::vector<int> level(m.points.size(), -1);
  for (std::size_t i = 0; i < tree.leaf_count(); ++i) {
    const std::int32_t s = map.leaf_slot[i];
    if (s < 0) continue;
    const auto n = map.surfaces[static_cast<std::size_t>(s)].vertices.size();
    for (std::size_t k = 0; k < n; ++k)
      level[static_cast<std::size_t>(map.first_vertex[static_cast<std::size_t>(s)]) + k] =
          tree.leaf_level(i);
  }
  const int voxel = tree.voxel_level();
  auto distance = [&](const Vec3& physical) {
    return distance_to_isosurface(field, 60.0, field.geometry().to_index(physical));
  };
  std::size_t coarse_vertices = 0, coarse_faces = 0, far_coarse = 0, far_voxel = 0;
  double worst_coarse = 0.0;
  for (std::size_t p = 0; p < m.points.size(); ++p) {
    ASSERT_GE(level[p], 0);
    const double d = distance(m.points[p]);
    if (level[p] < voxel) {
      ++coarse_vertices;
      worst_coarse = std::max(worst_coarse, d);
      far_coarse += d > 0.5;
    } else {
      far_voxel += d > 0.5;
    }
  }
  for (const auto& t : m.tris.cells) {
    bool coarse = false;
    for (const std::int32_t p : t) coarse = coarse || level[static_cast<std::size_t>(p)] < voxel;
    const double d = distance((m.points[t[0]] + m.points[t[1]] + m.points[t[2]]) / 3.0);
    if (coarse) {
      ++coarse_faces;
      worst_coarse = std::max(worst_coarse, d);
      far_coarse += d > 0.5;
    } else {
      far_voxel += d > 0.5;
    }
  }
  std::printf("ch2bet: %zu triangles, %zu coarse-leaf vertices, %zu faces with one; worst of those "
              "%.4f; voxel-leaf samples beyond 0.5: %zu; %d rounds split %lld leaves\n",
              m.tris.size(), coarse_vertices, coarse_faces, worst_coarse, far_voxel,
              st.distance_rounds, static_cast<long long>(st.distance_leaves));
  EXPECT_GT(coarse_vertices, 30000u);
  EXPECT_EQ(far_coarse, 0u);
  EXPECT_LE(worst_coarse, 0.5);
  // What is left comes from voxel leaves, as in the uniform surface (17 when this was written:
  // vertices of voxels with two sheets kept at their mass points, and 3 centroids).
  EXPECT_LE(far_voxel, 20u);
  const SurfaceErrorStats e = surface_error(m, field, 60.0);
  EXPECT_LT(e.max, 0.65);  // 0.6458, a vertex of a two-sheet voxel (the uniform surface's worst)
  // 445,078 triangles when this was written (431,168 without the rule), 605,332 uniform.
  EXPECT_LT(m.tris.size(), 450000u);
}

TEST(ContourAdaptiveDistance, ImplicitGyroidWithinHalfAVoxelWithAndWithoutTheCollapse) {
  const ImplicitPtr f = parse_implicit("gyroid");
  ImplicitField field(f, grid_for(*f, 96));
  SurfaceOptions o;
  o.octree.error_tol = 16.0;
  AdaptiveStats st;
  const Mesh m = adaptive_dual_contour(field, o, &st);
  const SurfaceCheck c = check_surface(m);
  EXPECT_TRUE(c.closed_manifold());
  EXPECT_TRUE(c.oriented());
  EXPECT_EQ(c.euler_characteristic, -198);  // the uniform surface's at 96^3
  EXPECT_GT(st.distance_rounds, 0);
  EXPECT_EQ(find_self_intersections(m).pairs, 0u);
  const SurfaceErrorStats e = surface_error(m, field, 0.0);
  EXPECT_LE(e.max, 0.5);  // 0.484 when this was written
  // 39,918 triangles when this was written; 288,444 uniform.
  EXPECT_LT(m.tris.size(), 42000u);
  std::printf("gyroid 96: %zu triangles, error median %.4f max %.4f\n", m.tris.size(), e.median,
              e.max);

  o.collapse_tol = kCliCollapseTol;
  const Mesh k = adaptive_dual_contour(field, o, &st);
  const SurfaceCheck kc = check_surface(k);
  EXPECT_TRUE(kc.closed_manifold());
  EXPECT_TRUE(kc.oriented());
  EXPECT_EQ(kc.euler_characteristic, -198);
  EXPECT_EQ(find_self_intersections(k).pairs, 0u);
  const SurfaceErrorStats ek = surface_error(k, field, 0.0);
  EXPECT_LE(ek.max, 0.5);  // 0.451
  EXPECT_LT(k.tris.size(), 11500u);  // 10,782
  std::printf("gyroid 96 collapsed: %zu triangles, error median %.4f max %.4f\n", k.tris.size(),
              ek.median, ek.max);
}

}  // namespace
}  // namespace octomesh
