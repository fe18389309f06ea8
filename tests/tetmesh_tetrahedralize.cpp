// tetrahedralize: validity, conformity and the boundary = the dual-contouring surface, on implicit
// shapes (uniform and adaptive) and on the Colin27 brain.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "common/errors.h"
#include "contour/surface.h"
#include "quality/metrics.h"
#include "quality/validate.h"
#include "tests/tet_fixtures.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/implicit.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Everything the construction promises, checked against the surface of contour/surface.h.
VolumeCheck expect_valid_and_matching(const GridField& field, const TetOptions& options,
                                      const Mesh& tets, const TetStats& stats,
                                      bool require_closed = true) {
  const Mesh surface = extract_surface(field, tet_surface_options(options));
  std::printf(
      "tets %lld unresolved %lld (pyr %lld) steiner %lld across %lld relocated %lld "
      "non-positive %lld conflicts %lld cavities %lld rounds %d\n",
      static_cast<long long>(stats.tets), static_cast<long long>(stats.unresolved),
      static_cast<long long>(stats.unresolved_pyramids),
      static_cast<long long>(stats.steiner_points), static_cast<long long>(stats.split_across),
      static_cast<long long>(stats.relocated_vertices),
      static_cast<long long>(stats.non_positive_tets),
      static_cast<long long>(stats.sheet_conflicts), static_cast<long long>(stats.cavities),
      stats.surface_match_rounds);
  EXPECT_EQ(stats.non_positive_tets, 0);
  const VolumeCheck check = tet_fixtures::expect_bounded_by(surface, tets, stats, 0, require_closed);
  // Tet count: two per quad (one per triangle), four per diamond, the bands' tets, plus the fans.
  if (stats.steiner_points == 0 && stats.split_across == 0 && stats.cavities == 0) {
    EXPECT_EQ(stats.tets, stats.boundary_triangles + stats.diamond_ring_points + stats.band_tets);
  }
  return check;
}

TEST(Tetrahedralize, UniformSphereIsValidAndBoundedByTheSurface) {
  const auto sphere = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(sphere, grid_for(*sphere, 64));
  TetOptions o;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  const VolumeCheck c = expect_valid_and_matching(field, o, mesh, stats);
  EXPECT_EQ(c.boundary.genus, 0);
  EXPECT_EQ(c.boundary.components, 1);
  const double exact = 4.0 / 3.0 * kPi * 20.0 * 20.0 * 20.0;
  EXPECT_NEAR(c.total_volume, exact, 0.01 * exact);
  EXPECT_EQ(stats.sheet_conflicts, 0);
}

TEST(Tetrahedralize, AdaptiveSphereIsValidAndBoundedByTheSurface) {
  const auto sphere = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(sphere, grid_for(*sphere, 64));
  TetOptions o;
  o.adaptive = true;
  o.octree.error_tol = 0.2;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  const VolumeCheck c = expect_valid_and_matching(field, o, mesh, stats);
  EXPECT_EQ(c.boundary.genus, 0);
  const double exact = 4.0 / 3.0 * kPi * 20.0 * 20.0 * 20.0;
  EXPECT_NEAR(c.total_volume, exact, 0.01 * exact);
}

// Grid edges with both endpoints inside, counted directly from the samples.
std::int64_t inside_edges(const GridField& field, double iso) {
  const Index3 n = field.geometry().dims;
  std::int64_t count = 0;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        if (field.sample(i, j, k) < iso) continue;
        if (i + 1 < n[0] && field.sample(i + 1, j, k) >= iso) ++count;
        if (j + 1 < n[1] && field.sample(i, j + 1, k) >= iso) ++count;
        if (k + 1 < n[2] && field.sample(i, j, k + 1) >= iso) ++count;
      }
  return count;
}

TEST(Tetrahedralize, UniformTorusHasOneDiamondPerInsideEdgeAndGenusOne) {
  const auto torus = make_torus(Vec3::Zero(), 20.0, 8.0);
  const ImplicitField field(torus, grid_for(*torus, 64));
  TetOptions o;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  const VolumeCheck c = expect_valid_and_matching(field, o, mesh, stats);
  EXPECT_EQ(c.boundary.genus, 1);
  EXPECT_EQ(stats.diamonds, inside_edges(field, 0.0));
  EXPECT_EQ(stats.pyramids * 2, stats.boundary_triangles);
  const double exact = 2.0 * kPi * kPi * 20.0 * 8.0 * 8.0;
  EXPECT_NEAR(c.total_volume, exact, 0.01 * exact);
}

TEST(Tetrahedralize, AdaptiveTorusIsValidAndCoarserThanUniform) {
  const auto torus = make_torus(Vec3::Zero(), 20.0, 8.0);
  const ImplicitField field(torus, grid_for(*torus, 64));
  TetOptions o;
  TetStats uniform;
  tetrahedralize(field, o, &uniform);
  o.adaptive = true;
  o.octree.error_tol = 0.1;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  const VolumeCheck c = expect_valid_and_matching(field, o, mesh, stats);
  EXPECT_EQ(c.boundary.genus, 1);
  EXPECT_LT(stats.tets, uniform.tets / 2);
  const double exact = 2.0 * kPi * kPi * 20.0 * 8.0 * 8.0;
  EXPECT_NEAR(c.total_volume, exact, 0.01 * exact);
}

TEST(Tetrahedralize, Colin27BrainAtIso60IsConformingWithoutInvertedTets) {
  const Volume full = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  // A 70 x 80 x 70 block of the left hemisphere keeps the suite fast; the surface closes at the
  // block's faces.
  const Volume brain = tet_fixtures::crop(full, {20, 70, 60}, {70, 80, 70});
  const VolumeField field(brain);
  TetOptions o;
  o.iso = 60.0;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  std::printf(
      "brain uniform: %lld tets, %lld points, %lld steiner, %lld across, %lld conflicts, %lld "
      "unresolved (%lld pyramids), "
      "%.2f s surface + %.2f s tets\n",
      static_cast<long long>(stats.tets), static_cast<long long>(stats.points),
      static_cast<long long>(stats.steiner_points), static_cast<long long>(stats.split_across),
      static_cast<long long>(stats.sheet_conflicts), static_cast<long long>(stats.unresolved),
      static_cast<long long>(stats.unresolved_pyramids), stats.seconds_surface, stats.seconds_tets);
  std::printf("cavities %lld (unresolved %lld), relocated %lld, non-positive %lld\n",
              static_cast<long long>(stats.cavities),
              static_cast<long long>(stats.unresolved_cavities),
              static_cast<long long>(stats.relocated_vertices),
              static_cast<long long>(stats.non_positive_tets));
  // Cells where one inside component touches two sheets (ambiguous faces) get their own point.
  EXPECT_GT(stats.sheet_conflicts, 0);
  EXPECT_EQ(stats.cavities, 0);
  expect_valid_and_matching(field, o, mesh, stats);
}

TEST(Tetrahedralize, AdaptiveColin27BlockIsValidAtTheCut) {
  // The same block, adaptive at the default error_tol: the surface closes at the cut (outside-
  // layer vertices pressed against the border) and DC vertices sit next to inside samples barely
  // above iso. Before the kernel repair 5 tets stayed inverted here.
  const Volume full = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  const Volume brain = tet_fixtures::crop(full, {20, 70, 60}, {70, 80, 70});
  const VolumeField field(brain);
  TetOptions o;
  o.iso = 60.0;
  o.adaptive = true;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  std::printf("brain block adaptive: %lld tets, kernel moves %lld, fans %lld\n",
              static_cast<long long>(stats.tets), static_cast<long long>(stats.kernel_moves),
              static_cast<long long>(stats.kernel_fans));
  EXPECT_GT(stats.kernel_moves, 0);
  EXPECT_GT(stats.kernel_fans, 0);
  expect_valid_and_matching(field, o, mesh, stats);
}

}  // namespace
}  // namespace octomesh
