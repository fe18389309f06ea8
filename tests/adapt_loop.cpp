// The unit-mesh loop on the UGAWG linear case, coarsened so that it runs in a test: sizes three
// times those of the benchmark (M / 9), from a 4^3 Kuhn cube, 3 cycles of (evaluate the metric at
// the vertices, adapt).
#include <gtest/gtest.h>

#include <cmath>

#include "quality/adapt/adapt.h"
#include "quality/adapt/metric.h"
#include "quality/validate.h"

namespace octomesh {
namespace {

Mat3 coarse_linear(const Vec3& x) { return ugawg_linear(x) / 9.0; }

Mesh tets_only(Mesh m) {
  m.tris = {};
  return m;
}

TEST(AdaptLoop, LinearCaseReachesTheUnitBand) {
  Mesh mesh = cube_mesh(4);
  AdaptOptions opt;
  MetricMeshStats s;
  for (int cycle = 0; cycle < 3; ++cycle) {
    const MetricField field = evaluate_metric(mesh, coarse_linear);
    AdaptStats st;
    mesh = adapt_mesh(mesh, field, opt, &st);
    const VolumeCheck vc = check_volume(tets_only(mesh));
    EXPECT_EQ(vc.inverted, 0) << "cycle " << cycle;
    EXPECT_TRUE(vc.valid()) << "cycle " << cycle;
    EXPECT_NEAR(vc.total_volume, 1.0, 1e-9) << "cycle " << cycle;
    // The boundary triangles written with the mesh lie in the faces of the cube (to the rounding
    // of the projection onto the input triangles), one face each.
    std::int64_t off_surface = 0;
    for (const auto& t : mesh.tris.cells) {
      int planes = 0;
      for (int axis = 0; axis < 3; ++axis) {
        for (double c : {0.0, 1.0}) {
          bool all = true;
          for (auto v : t) all = all && std::abs(mesh.points[v][axis] - c) <= 1e-12;
          planes += all;
        }
      }
      off_surface += planes != 1;
    }
    EXPECT_EQ(off_surface, 0) << "cycle " << cycle;
    EXPECT_EQ(static_cast<std::int64_t>(mesh.tris.size()), vc.boundary_faces);
    s = metric_mesh_stats(mesh, evaluate_metric(mesh, coarse_linear));
    std::printf(
        "cycle %d: %lld tets, unit %.2f %%, lengths %.3f..%.3f, quality min %.3f mean %.3f, "
        "%.2f s\n",
        cycle + 1, static_cast<long long>(s.tets), 100 * s.unit_edge_share, s.min_length,
        s.max_length, s.min_quality, s.mean_quality, st.seconds);
  }
  // The corners of the cube are still there.
  int corners = 0;
  for (const auto& p : mesh.points) {
    corners +=
        (p.x() == 0 || p.x() == 1) && (p.y() == 0 || p.y() == 1) && (p.z() == 0 || p.z() == 1);
  }
  EXPECT_EQ(corners, 8);
  // Reached here: lengths 0.601..1.412, 96.66 % unit edges, min quality 0.544, mean 0.853: every
  // edge inside the band [0.3, 3], and inside [0.5, 1.5].
  EXPECT_GE(s.min_length, 0.5);
  EXPECT_LE(s.max_length, 1.5);
  EXPECT_GE(s.unit_edge_share, 0.96);
  EXPECT_GE(s.min_quality, 0.5);
  EXPECT_GE(s.mean_quality, 0.84);
}

}  // namespace
}  // namespace octomesh
