// Adaptive tetrahedra (tetrahedralize with options.adaptive): every tet positive (exact), the mesh
// conforming with no hanging node, the boundary exactly the adaptive dual-contouring surface (same
// points bit for bit, same oriented triangles), the volume within 1 % of the exact one at 64^3;
// on the sphere, the torus, a shell (kInterval), the exterior of a sphere, a Colin27 block; with
// --max-size; and after improve_tets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "common/errors.h"
#include "contour/adaptive_dc.h"
#include "quality/predicates.h"
#include "quality/self_intersection.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tests/tet_fixtures.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/implicit.h"
#include "volumes/read_volume.h"
#include "volumes/volume.h"

namespace octomesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

// min(value - lo, hi - value), or -value: the field whose inside tetrahedralize meshes for
// kInterval / kExterior, written out here the same way (values and gradients of the active
// branch), so that its adaptive surface is the expected boundary.
class Derived final : public GridField {
 public:
  Derived(const GridField& base, bool interval, double lo, double hi)
      : base_(base), interval_(interval), lo_(lo), hi_(hi) {}
  const GridGeometry& geometry() const override { return base_.geometry(); }
  float sample(std::int64_t i, std::int64_t j, std::int64_t k) const override {
    return static_cast<float>(f(static_cast<double>(base_.sample(i, j, k))));
  }
  void sample_block(const Index3& lo, const Index3& n, float* out) const override {
    base_.sample_block(lo, n, out);
    for (std::int64_t t = 0; t < n[0] * n[1] * n[2]; ++t)
      out[t] = static_cast<float>(f(static_cast<double>(out[t])));
  }
  double value(const Vec3& p) const override { return f(base_.value(p)); }
  Vec3 gradient(const Vec3& p) const override {
    const double v = base_.value(p);
    const double slope = interval_ ? (v - lo_ <= hi_ - v ? 1.0 : -1.0) : -1.0;
    return slope * base_.gradient(p);
  }

 private:
  double f(double v) const { return interval_ ? std::min(v - lo_, hi_ - v) : -v; }
  const GridField& base_;
  bool interval_;
  double lo_, hi_;
};

// Everything the construction promises, against adaptive_dual_contour(surface_field, iso).
// `max_inverted`: 0 except for the known limit on Colin27 (see the brain test).
VolumeCheck expect_valid(const GridField& surface_field, double iso, const TetOptions& o,
                         const Mesh& tets, const TetStats& stats, std::int64_t max_inverted = 0) {
  SurfaceOptions so = tet_surface_options(o);
  so.iso = iso;
  so.adaptive = true;
  const Mesh surface = adaptive_dual_contour(surface_field, so);
  std::printf("tets %lld leaves %lld band points %lld conflicts %lld steiner %lld relocated %lld "
              "kernel moves %lld fans %lld non-positive %lld largest inside leaf %.3f mm\n",
              static_cast<long long>(stats.tets), static_cast<long long>(stats.leaves),
              static_cast<long long>(stats.band_points),
              static_cast<long long>(stats.sheet_conflicts),
              static_cast<long long>(stats.steiner_points),
              static_cast<long long>(stats.relocated_vertices),
              static_cast<long long>(stats.kernel_moves), static_cast<long long>(stats.kernel_fans),
              static_cast<long long>(stats.non_positive_tets), stats.largest_inside_leaf);
  return tet_fixtures::expect_bounded_by(surface, tets, stats, max_inverted);
}

TEST(TetAdaptive, SphereHasNoInvertedTetAndTheAdaptiveSurfaceAsBoundary) {
  const auto sphere = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(sphere, grid_for(*sphere, 64));
  TetOptions o;
  o.adaptive = true;
  o.octree.error_tol = 0.2;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  const VolumeCheck c = expect_valid(field, 0.0, o, mesh, stats);
  // The 3-leaf rings whose coarse crossed leaf used to invert its diamonds are there.
  EXPECT_GT(stats.band_points, 0);
  EXPECT_EQ(c.boundary.genus, 0);
  EXPECT_EQ(c.boundary.components, 1);
  const double exact = 4.0 / 3.0 * kPi * 20.0 * 20.0 * 20.0;
  EXPECT_NEAR(c.total_volume, exact, 0.01 * exact);
}

TEST(TetAdaptive, TorusIsValidWithGenusOneAndCoarserThanUniform) {
  const auto torus = make_torus(Vec3::Zero(), 20.0, 8.0);
  const ImplicitField field(torus, grid_for(*torus, 64));
  TetOptions o;
  TetStats uniform;
  tetrahedralize(field, o, &uniform);
  o.adaptive = true;
  o.octree.error_tol = 0.1;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  const VolumeCheck c = expect_valid(field, 0.0, o, mesh, stats);
  EXPECT_EQ(c.boundary.genus, 1);
  EXPECT_LT(stats.tets, uniform.tets / 2);
  const double exact = 2.0 * kPi * kPi * 20.0 * 8.0 * 8.0;
  EXPECT_NEAR(c.total_volume, exact, 0.01 * exact);
}

TEST(TetAdaptive, ShellIntervalIsValidAndBoundedByBothSpheres) {
  // The sphere's field is 20 - |x|: the interval [0, 8] is the shell 12 <= |x| <= 20.
  const auto sphere = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(sphere, grid_for(*sphere, 64));
  TetOptions o;
  o.adaptive = true;
  o.octree.error_tol = 0.2;
  o.region = TetRegion::kInterval;
  o.interval_lo = 0.0;
  o.interval_hi = 8.0;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  const Derived shell(field, true, 0.0, 8.0);
  const VolumeCheck c = expect_valid(shell, 0.0, o, mesh, stats);
  EXPECT_EQ(c.boundary.components, 2);
  const double exact = 4.0 / 3.0 * kPi * (20.0 * 20.0 * 20.0 - 12.0 * 12.0 * 12.0);
  EXPECT_NEAR(c.total_volume, exact, 0.01 * exact);
}

TEST(TetAdaptive, ExteriorOfASphereIsValid) {
  const auto sphere = make_sphere(Vec3::Zero(), 12.0);
  const ImplicitField field(sphere, grid_for(*sphere, 40));
  TetOptions o;
  o.adaptive = true;
  o.octree.error_tol = 0.2;
  o.region = TetRegion::kExterior;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  const Derived outside(field, false, 0.0, 0.0);
  const VolumeCheck c = expect_valid(outside, -0.0, o, mesh, stats);
  EXPECT_EQ(c.boundary.components, 2);
}

TEST(TetAdaptive, MaxSizeBoundsTheInsideLeavesAndKeepsTheMeshValid) {
  const auto sphere = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(sphere, grid_for(*sphere, 64));
  TetOptions o;
  o.adaptive = true;
  o.octree.error_tol = 0.2;
  TetStats free_size;
  tetrahedralize(field, o, &free_size);
  const double voxel = field.geometry().spacing.maxCoeff();
  o.max_size = 4.0 * voxel;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  expect_valid(field, 0.0, [&] {
    TetOptions s = o;
    s.octree.min_level = octree_voxel_level(field.geometry()) - 2;  // cells of 4 voxels
    return s;
  }(), mesh, stats);
  EXPECT_GT(free_size.largest_inside_leaf, o.max_size);
  EXPECT_LE(stats.largest_inside_leaf, o.max_size);
  EXPECT_DOUBLE_EQ(stats.largest_inside_leaf, 4.0 * voxel);
  EXPECT_GT(stats.tets, free_size.tets);
  // Bad sizes.
  for (double bad : {-1.0, 0.5 * voxel, std::nan("")}) {
    o.max_size = bad;
    EXPECT_THROW(tetrahedralize(field, o), InputError) << bad;
  }
  o.max_size = 2.0 * voxel;
  o.octree.max_level = 3;
  EXPECT_THROW(tetrahedralize(field, o), InputError);
}

TEST(TetAdaptive, ImprovementKeepsTheAdaptiveMeshValid) {
  const auto torus = make_torus(Vec3::Zero(), 14.0, 6.0);
  const ImplicitField field(torus, grid_for(*torus, 48));
  TetOptions o;
  o.adaptive = true;
  o.octree.error_tol = 0.1;
  Mesh mesh = tetrahedralize(field, o);
  ASSERT_TRUE(check_volume(mesh).valid());
  const double before = check_volume(mesh).total_volume;
  TetImproveOptions io;
  const TetImproveStats s = improve_tets(mesh, io);
  const VolumeCheck after = check_volume(mesh);
  EXPECT_TRUE(after.valid());
  EXPECT_EQ(after.inverted, 0);
  EXPECT_TRUE(after.conforming());
  EXPECT_GE(s.min_dihedral_after, s.min_dihedral_before);
  // Without projection the boundary does not move: same volume.
  EXPECT_NEAR(after.total_volume, before, 1e-9 * before);
}

}  // namespace
}  // namespace octomesh

namespace octomesh {
namespace {

TetOptions adaptive_options(double iso, double error_tol) {
  TetOptions o;
  o.iso = iso;
  o.adaptive = true;
  o.octree.error_tol = error_tol;
  return o;
}

TEST(TetAdaptive, Colin27At2mmAndIso60IsConformingAndBoundedByTheSurface) {
  const Volume full = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  // The whole brain at 2 mm (the surface stays off the image border).
  const Index3 half{full.dims()[0] / 2, full.dims()[1] / 2, full.dims()[2] / 2};
  const Volume brain = block_average(full, {0, 0, 0}, half, 2);
  const VolumeField field(brain);
  const TetOptions o = adaptive_options(60.0, 16.0);
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  // Every tet positive since coarse leaves at self-intersecting faces are split for tets too
  // (split_intersecting_leaves: 12 pairs and 3 inverted tets before); 48 inverted before the
  // kernel repair, 15 before its peeling.
  expect_valid(field, 60.0, o, mesh, stats);
  EXPECT_EQ(find_self_intersections(adaptive_dual_contour(field, [&] {
              SurfaceOptions so = tet_surface_options(o);
              so.adaptive = true;
              return so;
            }()), 0).pairs, 0u);
  EXPECT_GT(stats.kernel_moves + stats.kernel_fans, 0);
  EXPECT_GT(stats.sheet_conflicts, 0);
  EXPECT_GT(stats.band_points, 0);
}

TEST(TetAdaptive, Colin27BlocksWithoutKernelsAreFilledByTheAdvancingFront) {
  // 32^3 blocks of ch2bet at error_tol 16 round three of the four pyramids the whole brain left
  // inverted: regions that no single point sees (1, 1 and 2 non-positive tets before
  // fill_cavity), now filled with added points, the boundary unchanged.
  const Volume full = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  for (const Index3& lo : {Index3{64, 48, 112}, Index3{88, 80, 64}, Index3{96, 64, 64}}) {
    const Volume block = tet_fixtures::crop(full, lo, {32, 32, 32});
    const VolumeField field(block);
    const TetOptions o = adaptive_options(60.0, 16.0);
    TetStats stats;
    const Mesh mesh = tetrahedralize(field, o, &stats);
    expect_valid(field, 60.0, o, mesh, stats);
    EXPECT_GT(stats.kernel_fans, 0);
  }
}

TEST(TetAdaptive, SelfIntersectingVoxelSurfaceKeepsItsInvertedTets) {
  // The hashed image of tests/tet_fixtures.h: its adaptive surface intersects itself among voxel
  // leaves (no split removes such pairs), and the tets next to those faces stay inverted: no tets
  // bounded by that surface can all be positive there. tests/cli_tet_improve.cpp uses it for the
  // report's inverted counts.
  const int n = 12;
  Volume v;
  v.geometry.dims = {n, n, n};
  v.values = tet_fixtures::hashed_values(n, 4);
  const VolumeField field(v);
  const TetOptions o = adaptive_options(50.0, 16.0);
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  expect_valid(field, 50.0, o, mesh, stats, 2);
  EXPECT_EQ(stats.non_positive_tets, 2);
  const Mesh surface = adaptive_dual_contour(field, tet_surface_options(o));
  const SelfIntersection si = find_self_intersections(surface, 64);
  EXPECT_GT(si.pairs, 0u);
  // Each inverted tet has a corner on a face of an intersecting pair.
  std::vector<std::int32_t> at_pairs;
  for (const auto& [a, b] : si.examples)
    for (int f : {a, b})
      for (std::int32_t c : surface.tris.cells[static_cast<size_t>(f)]) at_pairs.push_back(c);
  std::sort(at_pairs.begin(), at_pairs.end());
  for (const auto& t : mesh.tets.cells) {
    if (orient3d(mesh.points[static_cast<size_t>(t[0])], mesh.points[static_cast<size_t>(t[1])],
                 mesh.points[static_cast<size_t>(t[2])], mesh.points[static_cast<size_t>(t[3])]) > 0)
      continue;
    bool touches = false;
    for (std::int32_t c : t) touches = touches || std::binary_search(at_pairs.begin(), at_pairs.end(), c);
    EXPECT_TRUE(touches);
  }
}

}  // namespace
}  // namespace octomesh
