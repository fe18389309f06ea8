// Adapting a Colin27 brain tet mesh (tetmesh/ on a 4 mm block average of ch2bet, iso 60) to the
// Lp-optimal metric of the 1 mm image intensity's Hessian: every tet stays positive, the boundary
// stays on the input isosurface (the tet mesh's boundary triangles), the corners of the boundary
// (vertices where ridges meet) are kept, and the metric is met.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "quality/adapt/adapt.h"
#include "quality/adapt/hessian.h"
#include "quality/validate.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"
#include "volumes/volume.h"

namespace octomesh {
namespace {

double distance_to_triangles(const Vec3& p, const Mesh& surface) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : surface.tris.cells) {
    const Vec3 a = surface.points[t[0]], b = surface.points[t[1]], c = surface.points[t[2]];
    // Closest point by barycentric clamping over the face and the three edges.
    const Vec3 n = (b - a).cross(c - a);
    const double n2 = n.squaredNorm();
    if (n2 > 0) {
      const Vec3 q = p - n * (n.dot(p - a) / n2);
      const bool in = (b - a).cross(q - a).dot(n) >= 0 && (c - b).cross(q - b).dot(n) >= 0 &&
                      (a - c).cross(q - c).dot(n) >= 0;
      if (in) best = std::min(best, (q - p).norm());
    }
    for (const auto& [u, w] : {std::pair(a, b), std::pair(b, c), std::pair(c, a)}) {
      const Vec3 e = w - u;
      const double t2 = std::clamp((p - u).dot(e) / std::max(e.squaredNorm(), 1e-300), 0.0, 1.0);
      best = std::min(best, (u + t2 * e - p).norm());
    }
  }
  return best;
}

TEST(AdaptBrain, LpMetricOfTheIntensityKeepsBoundaryAndValidity) {
  const Volume full = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  // A 48 x 56 x 48 mm block of the left hemisphere averaged to 4 mm voxels.
  const Volume coarse = block_average(full, {28, 78, 68}, {12, 14, 12}, 4);
  const VolumeField vf(coarse);
  TetOptions to;
  to.iso = 60.0;
  Mesh mesh = tetrahedralize(vf, to);
  ASSERT_FALSE(mesh.tets.empty());
  const VolumeCheck before = check_volume(mesh);
  ASSERT_EQ(before.inverted, 0);
  // The input boundary: the tet mesh's boundary faces (the isosurface).
  Mesh surface;
  surface.points = mesh.points;
  {
    const Mesh with_boundary = [&] {
      AdaptMesh am = make_adapt_mesh(mesh, MetricField(mesh.points.size(), Mat3::Identity()),
                                     tol::kAdaptRidgeAngleDeg);
      return to_mesh(am);
    }();
    surface = with_boundary;
  }
  LpOptions lp;
  lp.complexity = 500;
  lp.norm = 2;
  lp.hmin = 2.0;
  lp.hmax = 16.0;
  const MetricField field = lp_metric(mesh, image_hessian(full, mesh.points, 2), lp);
  EXPECT_NEAR(metric_complexity(mesh, field), 500.0, 500.0 * 1e-9);
  AdaptStats st;
  MetricField out_field;
  const Mesh out = adapt_mesh(mesh, field, AdaptOptions{}, &st, &out_field);
  Mesh tets = out;
  tets.tris = {};
  const VolumeCheck vc = check_volume(tets);
  EXPECT_EQ(vc.inverted, 0);
  // Conforming, and the boundary no worse than the input's (the tet mesh of the block may have
  // non-manifold boundary edges where two sheets of the isosurface touch; see tetrahedralize.h).
  EXPECT_TRUE(vc.conforming());
  EXPECT_EQ(vc.boundary.boundary_edges, 0);
  EXPECT_LE(vc.boundary.nonmanifold_edges, before.boundary.nonmanifold_edges);
  EXPECT_EQ(vc.valid(), before.valid());
  std::printf("input valid %d (non-manifold boundary edges %lld), output valid %d (%lld)\n",
              before.valid() ? 1 : 0, static_cast<long long>(before.boundary.nonmanifold_edges),
              vc.valid() ? 1 : 0, static_cast<long long>(vc.boundary.nonmanifold_edges));
  // The volume inside the isosurface is kept to the change that moving boundary points along
  // the curved input surface makes (its triangles are kept as they are).
  EXPECT_NEAR(vc.total_volume, before.total_volume, 0.01 * before.total_volume);
  EXPECT_EQ(vc.boundary_faces, static_cast<std::int64_t>(out.tris.size()));
  // Every boundary point lies on the input isosurface.
  double worst = 0;
  std::vector<char> on_boundary(out.points.size(), 0);
  for (const auto& t : out.tris.cells) {
    for (auto v : t) on_boundary[v] = 1;
  }
  for (size_t i = 0; i < out.points.size(); ++i) {
    if (on_boundary[i]) worst = std::max(worst, distance_to_triangles(out.points[i], surface));
  }
  EXPECT_LE(worst, 1e-9);
  const MetricMeshStats s = metric_mesh_stats(out, out_field);
  std::printf("brain block: %zu -> %zu tets, %zu -> %zu points, %.1f %% unit edges, lengths "
              "%.3f..%.3f, quality min %.3f mean %.3f, %.1f s\n",
              mesh.tets.size(), out.tets.size(), mesh.points.size(), out.points.size(),
              100 * s.unit_edge_share, s.min_length, s.max_length, s.min_quality,
              s.mean_quality, st.seconds);
  // The adapted mesh follows the metric: fewer points than the 3 mm grid's, most edges near unit.
  EXPECT_LT(out.points.size(), mesh.points.size());
  EXPECT_GE(s.unit_edge_share, 0.5);
}

}  // namespace
}  // namespace octomesh
