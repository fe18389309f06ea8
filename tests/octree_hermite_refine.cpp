// Hermite crossings of computed fields: how many function evaluations the refinement takes on
// smooth fields, and how close to the surface its roots are.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>

#include "common/tolerances.h"
#include "octree/hermite.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

// A computed field that counts its value() calls (what the refinement evaluates).
class CountingField final : public GridField {
 public:
  explicit CountingField(const GridField& inner) : inner_(inner) {}
  const GridGeometry& geometry() const override { return inner_.geometry(); }
  float sample(std::int64_t i, std::int64_t j, std::int64_t k) const override {
    return inner_.sample(i, j, k);
  }
  double value(const Vec3& p) const override {
    ++calls;
    return inner_.value(p);
  }
  Vec3 gradient(const Vec3& p) const override { return inner_.gradient(p); }
  mutable std::int64_t calls = 0;

 private:
  const GridField& inner_;
};

struct RefineStats {
  std::int64_t crossings = 0, evaluations = 0, most = 0;
  double worst_distance = 0.0;  // |f - iso| / |grad f| at the crossing, voxels
};

// Every sign-change edge of the field's grid refined once.
RefineStats refine_all(const GridField& exact) {
  CountingField field(exact);
  RefineStats st;
  const Index3 n = exact.geometry().dims;
  for (int axis = 0; axis < 3; ++axis)
    for (std::int64_t k = 0; k < n[2]; ++k)
      for (std::int64_t j = 0; j < n[1]; ++j)
        for (std::int64_t i = 0; i + (axis == 0) < n[0]; ++i) {
          if (j + (axis == 1) >= n[1] || k + (axis == 2) >= n[2]) continue;
          Index3 v{i, j, k}, w{i, j, k};
          ++w[static_cast<size_t>(axis)];
          const double f0 = exact.sample(v[0], v[1], v[2]), f1 = exact.sample(w[0], w[1], w[2]);
          if (is_inside(f0, 0.0) == is_inside(f1, 0.0)) continue;
          const std::int64_t before = field.calls;
          const double t = edge_crossing_parameter(field, v, axis, f0, f1, 0.0);
          st.most = std::max(st.most, field.calls - before);
          st.evaluations += field.calls - before;
          ++st.crossings;
          Vec3 p(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k));
          p[axis] += t;
          const double d = std::fabs(exact.value(p)) / exact.gradient(p).norm();
          st.worst_distance = std::max(st.worst_distance, d);
        }
  return st;
}

TEST(HermiteRefine, GyroidCrossingsTakeAboutThreeEvaluationsAndLandOnTheSurface) {
  // The bench's gyroid at 64^3 (60,420 crossings): 3.23 evaluations a crossing (the old
  // bracket-width rule took 9.2 here), every root within 1e-9 voxel of the surface (first
  // order; the old rule left 6.1e-6 on edges that the surface almost touches a second time).
  const ImplicitPtr f = parse_implicit("gyroid");
  const ImplicitField field(f, grid_for(*f, 64));
  const RefineStats st = refine_all(field);
  EXPECT_GT(st.crossings, 50000);
  EXPECT_LE(st.most, 2 * tol::kHermiteRefineSteps);
  EXPECT_LE(static_cast<double>(st.evaluations), 3.3 * static_cast<double>(st.crossings));
  EXPECT_LT(st.worst_distance, 1e-9);
}

TEST(HermiteRefine, SphereCrossingsTakeAtMostFourEvaluationsAndLandOnTheSurface) {
  // A sphere of radius 5.3 voxels (strong curvature per voxel): still within 1e-9 voxel.
  const ImplicitPtr f = parse_implicit("sphere:r=5.3");
  const ImplicitField field(f, grid_for(*f, 16));
  const RefineStats st = refine_all(field);
  EXPECT_GT(st.crossings, 100);
  EXPECT_LE(st.most, 4);
  EXPECT_LT(st.worst_distance, 1e-9);
}

TEST(HermiteRefine, CylinderCapEdgesFindTheCapPlane) {
  // z edges through the cap rim of a cylinder: outside, f = hz - z (slope 1); inside, f is
  // min(radial distance, cap distance), flat at the small radial distance over most of the
  // edge, so secants through two inside points go nowhere. The bisection safeguard still finds
  // the cap plane z = 14.25 to 1e-12 mm on 949 of the 950 edges, and within 1.04e-4 on edge
  // (26, 8, 32), where the sloped part inside is 0.002 voxel long; the bracket-width rule left
  // 0.0038 and 0.0039 voxel on edges (26, 8, 4) and (26, 8, 32).
  GridGeometry grid;
  grid.dims = {36, 34, 38};
  grid.origin = Vec3(-17.37, -16.21, -18.43);
  const ImplicitPtr cyl = make_cylinder(Vec3(-0.2, 0.35, 0.15), 12.3, 14.1);
  const ImplicitField field(cyl, grid);
  int edges = 0, rim_edges = 0, inexact = 0;
  double worst = 0.0;
  for (std::int64_t j = 0; j < 34; ++j)
    for (std::int64_t i = 0; i < 36; ++i)
      for (const std::int64_t k : {std::int64_t{4}, std::int64_t{32}}) {
        const Index3 v{i, j, k};
        const double f0 = field.sample(i, j, k), f1 = field.sample(i, j, k + 1);
        if (is_inside(f0, 0.0) == is_inside(f1, 0.0)) continue;
        const double t = edge_crossing_parameter(field, v, 2, f0, f1, 0.0);
        const double z = grid.origin[2] + static_cast<double>(k) + t;
        const double off = std::fabs(std::fabs(z - 0.15) - 14.1);
        worst = std::max(worst, off);
        inexact += off > 1e-12;
        ++edges;
        rim_edges += std::min(std::fabs(f0), std::fabs(f1)) < 0.05;
      }
  EXPECT_EQ(edges, 950);
  EXPECT_GE(rim_edges, 4);
  EXPECT_LE(inexact, 1);
  EXPECT_LT(worst, 1e-3);
}

}  // namespace
}  // namespace octomesh
