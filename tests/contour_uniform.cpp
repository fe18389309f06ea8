// Uniform dual contouring: topology (closed, oriented 2-manifolds with the right Euler
// characteristic), counts checked against an independent count of sign-change edges, geometry
// (enclosed volume, distance to sharp-featured exact surfaces), robustness on random volumes, and
// independence of the thread count.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <random>
#include <vector>

#include "common/errors.h"
#include "common/tolerances.h"
#include "contour/surface.h"
#include "contour/uniform_dc.h"
#include "quality/self_intersection.h"
#include "quality/validate.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

// Sign-change edges of the grid counted directly from the samples, including the edges from a
// border sample that is inside to the virtual outside layer (one per border face it lies on).
std::int64_t count_sign_change_edges(const GridField& field, double iso) {
  const Index3 n = field.geometry().dims;
  std::vector<float> s(static_cast<size_t>(n[0] * n[1] * n[2]));
  field.sample_block({0, 0, 0}, n, s.data());
  auto in = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return s[static_cast<size_t>(i + n[0] * (j + n[1] * k))] >= iso;
  };
  std::int64_t count = 0;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const bool v = in(i, j, k);
        if (i + 1 < n[0] && v != in(i + 1, j, k)) ++count;
        if (j + 1 < n[1] && v != in(i, j + 1, k)) ++count;
        if (k + 1 < n[2] && v != in(i, j, k + 1)) ++count;
        if (v) {
          count +=
              (i == 0) + (i == n[0] - 1) + (j == 0) + (j == n[1] - 1) + (k == 0) + (k == n[2] - 1);
        }
      }
  return count;
}

// Every property a uniform DC triangle surface must have; returns the check for further tests.
SurfaceCheck expect_valid_surface(const GridField& field, double iso, const Mesh& mesh,
                                  const SurfaceStats& stats, bool self_intersection = true) {
  const SurfaceCheck c = check_surface(mesh);
  EXPECT_TRUE(c.closed_manifold()) << "boundary " << c.boundary_edges << " nonmanifold edges "
                                   << c.nonmanifold_edges << " vertices " << c.nonmanifold_vertices;
  EXPECT_TRUE(c.oriented()) << c.misoriented_edges << " misoriented edges";
  EXPECT_EQ(c.degenerate_faces, 0);
  EXPECT_EQ(c.unreferenced_vertices, 0);
  EXPECT_GT(c.enclosed_volume, 0.0);
  const std::int64_t edges = count_sign_change_edges(field, iso);
  EXPECT_EQ(stats.crossings, edges);
  EXPECT_EQ(static_cast<std::int64_t>(mesh.tris.size() + 2 * mesh.quads.size()), 2 * edges);
  // Closed triangle mesh: 3 F = 2 E.
  if (mesh.quads.empty()) {
    EXPECT_EQ(3 * c.faces, 2 * c.edges);
  }
  if (self_intersection) {
    const SelfIntersection si = find_self_intersections(mesh);
    EXPECT_EQ(si.pairs, 0u) << "first pair " << (si.examples.empty() ? -1 : si.examples[0].first)
                            << ", " << (si.examples.empty() ? -1 : si.examples[0].second);
  }
  return c;
}

struct Shape {
  const char* name;
  ImplicitPtr f;
  int euler;
};

std::vector<Shape> closed_shapes() {
  return {{"sphere", make_sphere(Vec3(0.3, -0.2, 0.1), 20.0), 2},
          {"torus", make_torus(Vec3(0.2, 0.1, -0.3), 20.0, 8.0), 0},
          {"double torus", make_double_torus(Vec3(0.1, 0.2, 0.3), 12.0, 5.0), -2}};
}

TEST(UniformDc, ClosedShapesHaveTheirEulerCharacteristic) {
  for (const Shape& s : closed_shapes()) {
    for (int res : {32, 64, 96}) {
      SCOPED_TRACE(std::string(s.name) + " at " + std::to_string(res));
      ImplicitField field(s.f, grid_for(*s.f, res));
      SurfaceOptions opt;
      SurfaceStats stats;
      const Mesh mesh = extract_surface(field, opt, &stats);
      const SurfaceCheck c = expect_valid_surface(field, 0.0, mesh, stats, res <= 64);
      EXPECT_EQ(c.components, 1);
      EXPECT_EQ(c.euler_characteristic, s.euler);
      EXPECT_EQ(stats.vertices, c.vertices);
    }
  }
}

TEST(UniformDc, GyroidTopologyIsResolutionIndependent) {
  // The gyroid labyrinth clipped to a box of 2 periods. Its boundary's Euler characteristic is
  // 2 chi(solid), an even number fixed by the shape; the voxel-level surface must find the same
  // number at every resolution that resolves the channels (period >= 17 voxels here).
  const ImplicitPtr g = make_gyroid(Vec3(0.1, 0.2, 0.3), Vec3(20, 20, 20), 20.0, 0.0);
  std::int64_t euler[3];
  const int res[3] = {40, 56, 72};
  for (int r = 0; r < 3; ++r) {
    SCOPED_TRACE("gyroid at " + std::to_string(res[r]));
    ImplicitField field(g, grid_for(*g, res[r]));
    SurfaceStats stats;
    const Mesh mesh = extract_surface(field, SurfaceOptions{}, &stats);
    const SurfaceCheck c = expect_valid_surface(field, 0.0, mesh, stats, res[r] <= 40);
    euler[r] = c.euler_characteristic;
    std::cout << "gyroid at " << res[r] << ": chi " << euler[r] << ", genus " << c.genus
              << ", components " << c.components << "\n";
    EXPECT_EQ(euler[r] % 2, 0);
    EXPECT_NEAR(c.enclosed_volume, g->exact_volume(), 0.02 * g->exact_volume());
  }
  EXPECT_EQ(euler[0], euler[1]);
  EXPECT_EQ(euler[1], euler[2]);
}

TEST(UniformDc, SphereVolumeWithinHalfAPercent) {
  const double r = 20.0;
  const ImplicitPtr f = make_sphere(Vec3(0.3, -0.2, 0.1), r);
  ImplicitField field(f, grid_for(*f, 64));
  SurfaceStats stats;
  const Mesh mesh = extract_surface(field, SurfaceOptions{}, &stats);
  const SurfaceCheck c = check_surface(mesh);
  const double exact = 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_LT(std::fabs(c.enclosed_volume - exact), 0.005 * exact);
  // Every vertex close to the sphere: QEF of exact tangent planes, within 0.05 voxel.
  const double h = field.geometry().spacing.x();
  double worst = 0.0;
  for (const Vec3& p : mesh.points)
    worst = std::max(worst, std::fabs((p - Vec3(0.3, -0.2, 0.1)).norm() - r));
  EXPECT_LT(worst / h, 0.05);
}

// Exact distance from p to the surface of a shape whose value() is an exact signed distance.
double max_vertex_distance_in_voxels(const Mesh& mesh, const ImplicitFunction& f, double h) {
  double worst = 0.0;
  for (const Vec3& p : mesh.points) worst = std::max(worst, std::fabs(f.value(p)));
  return worst / h;
}

TEST(UniformDc, SharpFeaturesOfBoxAndCylinderAreReproduced) {
  // Grids with 1 mm voxels whose planes miss the shapes' faces, edges and corners.
  GridGeometry grid;
  grid.dims = {36, 34, 38};
  grid.origin = Vec3(-17.37, -16.21, -18.43);
  const ImplicitPtr box = make_box(Vec3(0.4, -0.3, 0.2), Vec3(11.3, 9.6, 13.7));
  const ImplicitPtr cyl = make_cylinder(Vec3(-0.2, 0.35, 0.15), 12.3, 14.1);
  for (const ImplicitPtr& f : {box, cyl}) {
    ImplicitField field(f, grid);
    SurfaceStats stats;
    const Mesh mesh = extract_surface(field, SurfaceOptions{}, &stats);
    const SurfaceCheck c = expect_valid_surface(field, 0.0, mesh, stats);
    EXPECT_EQ(c.euler_characteristic, 2);
    EXPECT_LT(max_vertex_distance_in_voxels(mesh, *f, 1.0), 0.05);
    EXPECT_NEAR(c.enclosed_volume, f->exact_volume(), 0.003 * f->exact_volume());
  }
  // The box's 8 corners are vertices of the mesh (QEF rank 3), to 1e-6 mm.
  ImplicitField field(box, grid);
  const Mesh mesh = extract_surface(field, SurfaceOptions{});
  for (int b = 0; b < 8; ++b) {
    const Vec3 corner(0.4 + ((b & 1) ? 11.3 : -11.3), -0.3 + ((b & 2) ? 9.6 : -9.6),
                      0.2 + ((b & 4) ? 13.7 : -13.7));
    double nearest = 1e300;
    for (const Vec3& p : mesh.points) nearest = std::min(nearest, (p - corner).norm());
    EXPECT_LT(nearest, 1e-6) << "corner " << b;
  }
}

// A volume of samples (1 mm, origin 0) wrapped with its field.
struct SampledVolume {
  Volume volume;
  explicit SampledVolume(const Index3& dims) {
    volume.geometry.dims = dims;
    volume.values.resize(static_cast<size_t>(dims[0] * dims[1] * dims[2]));
  }
};

TEST(UniformDc, RandomVolumesGiveClosedManifoldsWithoutSelfIntersection) {
  std::mt19937 rng(2026);
  int ambiguous_total = 0, multi_total = 0, flipped_total = 0;
  for (int trial = 0; trial < 15; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Index3 dims{8 + trial % 5, 9 + trial % 3, 7 + trial % 4};
    SampledVolume v(dims);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const int kind = trial % 3;  // 0 white noise, 1 thresholded (binary), 2 smoothed noise
    for (float& x : v.volume.values) x = u(rng);
    if (kind == 1)
      for (float& x : v.volume.values) x = x < 0.5f ? 0.0f : 1.0f;
    if (kind == 2) {
      std::vector<float> s = v.volume.values;
      auto at = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
        i = std::clamp<std::int64_t>(i, 0, dims[0] - 1);
        j = std::clamp<std::int64_t>(j, 0, dims[1] - 1);
        k = std::clamp<std::int64_t>(k, 0, dims[2] - 1);
        return s[static_cast<size_t>(i + dims[0] * (j + dims[1] * k))];
      };
      for (std::int64_t k = 0; k < dims[2]; ++k)
        for (std::int64_t j = 0; j < dims[1]; ++j)
          for (std::int64_t i = 0; i < dims[0]; ++i)
            v.volume.values[static_cast<size_t>(i + dims[0] * (j + dims[1] * k))] =
                (at(i - 1, j, k) + at(i + 1, j, k) + at(i, j - 1, k) + at(i, j + 1, k) +
                 at(i, j, k - 1) + at(i, j, k + 1) + 2 * at(i, j, k)) /
                8.0f;
    }
    SurfaceOptions opt;
    opt.iso = kind == 1 ? 0.5 : std::uniform_real_distribution<double>(0.3, 0.7)(rng);
    VolumeField field(v.volume);
    SurfaceStats stats;
    const Mesh mesh = extract_surface(field, opt, &stats);
    expect_valid_surface(field, opt.iso, mesh, stats);
    ambiguous_total += static_cast<int>(stats.ambiguous_faces);
    multi_total += static_cast<int>(stats.multi_sheet_cells);
    flipped_total += static_cast<int>(stats.flipped_faces);
  }
  // The random volumes do exercise the hard cases.
  EXPECT_GT(ambiguous_total, 100);
  EXPECT_GT(multi_total, 50);
  EXPECT_GT(flipped_total, 0);
}

TEST(UniformDc, QuadsAreOnePerSignChangeEdge) {
  const ImplicitPtr f = make_torus(Vec3(0.2, 0.1, -0.3), 20.0, 8.0);
  ImplicitField field(f, grid_for(*f, 40));
  SurfaceOptions opt;
  opt.quads = true;
  SurfaceStats stats;
  const Mesh mesh = extract_surface(field, opt, &stats);
  EXPECT_TRUE(mesh.tris.empty());
  const SurfaceCheck c = expect_valid_surface(field, 0.0, mesh, stats);
  EXPECT_EQ(c.euler_characteristic, 0);
  EXPECT_EQ(4 * c.faces, 2 * c.edges);
}

TEST(UniformDc, ResultDoesNotDependOnTheThreadCount) {
  const ImplicitPtr f = make_double_torus(Vec3(0.1, 0.2, 0.3), 12.0, 5.0);
  ImplicitField field(f, grid_for(*f, 80));
  Mesh one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = extract_surface(field, SurfaceOptions{});
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = extract_surface(field, SurfaceOptions{});
  }
  ASSERT_EQ(one.points.size(), two.points.size());
  ASSERT_EQ(one.tris.size(), two.tris.size());
  EXPECT_TRUE(one.points == two.points);
  EXPECT_TRUE(one.tris.cells == two.tris.cells);
  // Stored data too: white noise on 41 x 37 x 45 samples (many blocks, many ambiguous faces).
  SampledVolume v({41, 37, 45});
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (float& x : v.volume.values) x = u(rng);
  VolumeField noise(v.volume);
  SurfaceOptions opt;
  opt.iso = 0.47;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = extract_surface(noise, opt);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = extract_surface(noise, opt);
  }
  EXPECT_GT(one.tris.size(), 100000u);
  EXPECT_TRUE(one.points == two.points);
  EXPECT_TRUE(one.tris.cells == two.tris.cells);
}

TEST(UniformDc, WholeImageInsideGivesTheImageBox) {
  // Every sample inside: the surface is the box just outside the image, 2 (nx-1)(ny-1)... the
  // crossings are the 2 (ny nz + nx nz + nx ny) border edges to the outside layer.
  Volume v;
  v.geometry.dims = {5, 4, 3};
  v.values.assign(60, 1.0f);
  VolumeField field(v);
  SurfaceStats stats;
  const Mesh mesh = extract_surface(field, SurfaceOptions{}, &stats);
  EXPECT_EQ(stats.crossings, 2 * (4 * 3 + 5 * 3 + 5 * 4));
  const SurfaceCheck c = expect_valid_surface(field, 0.0, mesh, stats);
  EXPECT_EQ(c.euler_characteristic, 2);
  const double m = tol::kDcCellMargin;
  EXPECT_NEAR(c.enclosed_volume, (4 + 2 * m) * (3 + 2 * m) * (2 + 2 * m), 1e-9);
}

TEST(UniformDc, BadInputAndEmptyResultThrow) {
  Volume v;
  v.geometry.dims = {4, 4, 4};
  v.values.assign(64, 0.0f);
  VolumeField field(v);
  SurfaceOptions opt;
  opt.iso = 1.0;
  EXPECT_THROW(extract_surface(field, opt), MeshingError);
  opt.iso = std::nan("");
  EXPECT_THROW(extract_surface(field, opt), InputError);
  Volume flat;
  flat.geometry.dims = {4, 4, 1};
  flat.values.assign(16, 1.0f);
  VolumeField flat_field(flat);
  EXPECT_THROW(extract_surface(flat_field, SurfaceOptions{}), InputError);
}

TEST(UniformDc, BetterDiagonalAvoidsSliversAndFolds) {
  // A thin quad: diagonal a-c gives a sliver (c almost on a-b's line), b-d does not.
  const Vec3 a(0, 0, 0), b(1, 0, 0), c(2, 0.01, 0), d(0.5, 1, 0);
  EXPECT_EQ(better_diagonal(a, b, c, d), 1);
  EXPECT_EQ(better_diagonal(b, c, d, a), 0);
  // A planar quad with a reflex corner at r: the q-s split has the larger minimum angle (about
  // 39 against 6 degrees) but its triangle q-r-s is flipped over; p-r is chosen.
  const Vec3 p(0, 0, 0), q(1, 0, 0), r(0.1, 0.1, 0), s(0, 1, 0);
  EXPECT_EQ(better_diagonal(p, q, r, s), 0);
  EXPECT_EQ(better_diagonal(q, r, s, p), 1);
}

TEST(UniformDc, BrainAtIso60IsAClosedManifoldWithoutDegenerateOrIntersectingTriangles) {
  // Colin27 brain-extracted T1 (181 x 217 x 181, 1 mm) at iso 60: Flying Edges gives 16,186
  // zero-area triangles and 103,805 intersecting pairs here (ANCHORS.md); DC must give none.
  const Volume v = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  VolumeField field(v);
  SurfaceOptions opt;
  opt.iso = 60.0;
  SurfaceStats stats;
  const Mesh mesh = extract_surface(field, opt, &stats);
  std::cout << "ch2bet: " << mesh.tris.size() << " triangles, " << mesh.points.size()
            << " vertices, " << stats.seconds_total << " s; multi-sheet cells "
            << stats.multi_sheet_cells << ", ambiguous faces " << stats.ambiguous_faces
            << " (flipped " << stats.flipped_faces << "), mass-point vertices "
            << stats.mass_point_vertices << ", reverted " << stats.reverted_vertices << "; s "
            << stats.seconds_vertices << " " << stats.seconds_faces << " " << stats.seconds_assembly
            << "\n";
  const SurfaceCheck c = expect_valid_surface(field, opt.iso, mesh, stats);
  EXPECT_EQ(c.euler_characteristic, 2 * c.components - 2 * c.genus);
  // The brain is one large component (plus possibly a few specks of bright voxels).
  EXPECT_GT(c.enclosed_volume, 1.0e6);  // mm^3: an adult brain is about 1.2 litres
  EXPECT_LT(c.enclosed_volume, 1.8e6);
}

TEST(UniformDc, AdaptiveOptionDispatchesToTheAdaptiveContourer) {
  const ImplicitPtr f = make_sphere(Vec3(0.3, -0.2, 0.1), 20.0);
  ImplicitField field(f, grid_for(*f, 48));
  SurfaceOptions opt;
  opt.adaptive = true;
  SurfaceStats stats;
  const Mesh adaptive = extract_surface(field, opt, &stats);
  EXPECT_TRUE(stats.adaptive);
  EXPECT_EQ(stats.vertices, static_cast<std::int64_t>(adaptive.points.size()));
  const SurfaceCheck c = check_surface(adaptive);
  EXPECT_TRUE(c.closed_manifold());
  EXPECT_EQ(c.euler_characteristic, 2);
  // Coarser than the voxel level: fewer faces than the uniform surface.
  const Mesh uniform = extract_surface(field, SurfaceOptions{});
  EXPECT_LT(adaptive.tris.size() + adaptive.quads.size(), uniform.tris.size());
}

TEST(UniformDc, SurfaceClosesAtTheImageBorder) {
  // A sphere of radius 14 mm centred on the grid's x = 0 face: only the half x >= 0 is in the
  // image, so the surface is a hemisphere closed by a flat disc just outside the border (at
  // x = -kDcCellMargin voxels). Enclosed volume 2/3 pi r^3 (+ the margin's slab), genus 0.
  GridGeometry grid;
  grid.dims = {20, 36, 36};
  grid.origin = Vec3(0.0, -17.5, -17.5);
  const double r = 14.0;
  const ImplicitPtr f = make_sphere(Vec3(0.0, 0.13, -0.21), r);
  ImplicitField field(f, grid);
  SurfaceStats stats;
  const Mesh mesh = extract_surface(field, SurfaceOptions{}, &stats);
  const SurfaceCheck c = expect_valid_surface(field, 0.0, mesh, stats);
  EXPECT_EQ(c.euler_characteristic, 2);
  EXPECT_EQ(c.components, 1);
  const double half = 2.0 / 3.0 * M_PI * r * r * r;
  EXPECT_NEAR(c.enclosed_volume, half, 0.005 * half);
  double min_x = 1e300;
  for (const Vec3& p : mesh.points) min_x = std::min(min_x, p.x());
  EXPECT_NEAR(min_x, -tol::kDcCellMargin, 1e-12);
}

}  // namespace
}  // namespace octomesh
