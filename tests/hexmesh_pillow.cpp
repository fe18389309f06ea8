// quality/pillow and quality/hex_improve on hand-made hex meshes with exact expectations.
#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"
#include "quality/hex_improve.h"
#include "quality/metrics.h"
#include "quality/pillow.h"
#include "quality/validate.h"

namespace octomesh {
namespace {

// An nx x ny x nz block of unit hexes; point (i, j, k) has id i + (nx+1) (j + (ny+1) k).
Mesh grid_mesh(int nx, int ny, int nz) {
  Mesh m;
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) m.points.emplace_back(i, j, k);
  auto id = [&](int i, int j, int k) { return i + (nx + 1) * (j + (ny + 1) * k); };
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        m.hexes.add({id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k),
                     id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1),
                     id(i, j + 1, k + 1)});
  return m;
}

std::array<Vec3, 8> corners(const Mesh& m, size_t c) {
  std::array<Vec3, 8> p;
  for (int i = 0; i < 8; ++i) p[i] = m.points[static_cast<size_t>(m.hexes.cells[c][i])];
  return p;
}

TEST(HexScaledJacobian, CubeAndShearedHex) {
  const Mesh cube = grid_mesh(1, 1, 1);
  EXPECT_DOUBLE_EQ(hex_scaled_jacobian9(corners(cube, 0)), 1.0);
  EXPECT_DOUBLE_EQ(hex_condition(corners(cube, 0)), 1.0);
  // Top face shifted by (1, 0, 0): every corner and the centre have columns e1, e2, e1 + e3.
  std::array<Vec3, 8> p = corners(cube, 0);
  for (int i = 4; i < 8; ++i) p[i].x() += 1.0;
  EXPECT_NEAR(hex_scaled_jacobian9(p), 1.0 / std::sqrt(2.0), 1e-15);
  // Inverted: the top face below the bottom.
  for (int i = 4; i < 8; ++i) p[i].z() = -1.0;
  EXPECT_LT(hex_scaled_jacobian9(p), 0.0);
}

TEST(Pillow, UnitCubeGetsSixLayerHexes) {
  const Mesh cube = grid_mesh(1, 1, 1);
  PillowStats st;
  const Mesh m = pillow(cube, PillowOptions{}, nullptr, &st);
  EXPECT_EQ(m.hexes.size(), 7u);
  EXPECT_EQ(m.points.size(), 16u);
  EXPECT_EQ(st.new_hexes, 6);
  EXPECT_EQ(st.new_points, 8);
  EXPECT_EQ(st.boundary_faces, 6);
  EXPECT_EQ(st.reduced_depth, 0);
  const VolumeCheck vc = check_volume(m);
  EXPECT_TRUE(vc.valid());
  EXPECT_EQ(vc.boundary_faces, 6);
  EXPECT_EQ(vc.hexes_by_boundary_faces[0], 1);
  EXPECT_EQ(vc.hexes_by_boundary_faces[1], 6);
  EXPECT_NEAR(vc.total_volume, 1.0, 1e-14);
  // No edge leaves the surface layer: the copies go 0.4 of the way to the cube's centre.
  EXPECT_NEAR(hex_volume(corners(m, 0)), 0.6 * 0.6 * 0.6, 1e-14);
  for (size_t v = 0; v < 8; ++v) EXPECT_EQ(m.point_tags[v], kTagBoundary);
}

TEST(Pillow, TwoMaterialsGetALayerEachSideOfTheInterface) {
  Mesh two = grid_mesh(2, 1, 1);
  two.hexes.material = {0, 1};
  PillowStats st;
  const Mesh m = pillow(two, PillowOptions{}, nullptr, &st);
  EXPECT_EQ(m.hexes.size(), 14u);   // 2 + 6 + 6
  EXPECT_EQ(m.points.size(), 28u);  // 12 + 8 + 8
  EXPECT_EQ(st.interface_faces, 2);
  EXPECT_EQ(st.boundary_faces, 10);
  const VolumeCheck vc = check_volume(m);
  EXPECT_TRUE(vc.valid());
  EXPECT_EQ(vc.boundary_faces, 10);
  EXPECT_EQ(vc.hexes_by_boundary_faces[0], 4);  // 2 cores + 2 interface layer hexes
  EXPECT_EQ(vc.hexes_by_boundary_faces[1], 10);
  EXPECT_NEAR(vc.total_volume, 2.0, 1e-14);
  int interface = 0;
  for (auto t : m.point_tags) interface += (t & kTagInterface) != 0;
  EXPECT_EQ(interface, 4);

  PillowOptions one;
  one.materials = false;
  const Mesh n = pillow(two, one, nullptr);
  EXPECT_EQ(n.hexes.size(), 12u);
  EXPECT_EQ(n.points.size(), 24u);
  EXPECT_TRUE(check_volume(n).valid());
}

TEST(Pillow, RejectsInvalidInputAndOptions) {
  Mesh cube = grid_mesh(1, 1, 1);
  PillowOptions bad;
  bad.depth = 1.0;
  EXPECT_THROW(pillow(cube, bad, nullptr), InputError);
  for (int i = 4; i < 8; ++i) cube.points[static_cast<size_t>(cube.hexes.cells[0][i])].z() = -1;
  EXPECT_THROW(pillow(cube, PillowOptions{}, nullptr), InputError);
}

TEST(HexImprove, JitteredGridIsRestoredAndItsBoxKept) {
  Mesh m = grid_mesh(4, 4, 4);
  // Move the 27 interior points by a fixed pattern of up to 0.3.
  for (size_t v = 0; v < m.points.size(); ++v) {
    Vec3& p = m.points[v];
    if (p.minCoeff() == 0.0 || p.maxCoeff() == 4.0) continue;
    p += 0.3 * Vec3(std::sin(1.7 * static_cast<double>(v)), std::cos(2.3 * static_cast<double>(v)),
                    std::sin(0.9 * static_cast<double>(v) + 1.0));
  }
  const Mesh before = m;
  HexImproveStats st;
  improve_hexes(m, HexImproveOptions{}, nullptr, &st);
  const VolumeCheck vc = check_volume(m);
  EXPECT_TRUE(vc.valid());
  EXPECT_NEAR(vc.total_volume, 64.0, 1e-9);
  EXPECT_LT(st.min_scaled_jacobian_before, 0.8);
  EXPECT_GT(st.min_scaled_jacobian_after, 0.95);
  EXPECT_GT(st.mean_scaled_jacobian_after, 0.99);
  EXPECT_EQ(st.boundary_vertices, 98);  // 5^3 - 3^3
  // Boundary points stay on their faces of the box: a coordinate at 0 or 4 keeps its value.
  for (size_t v = 0; v < m.points.size(); ++v) {
    for (int a = 0; a < 3; ++a) {
      if (before.points[v][a] == 0.0 || before.points[v][a] == 4.0) {
        EXPECT_NEAR(m.points[v][a], before.points[v][a], 1e-12);
      }
    }
  }
  HexImproveOptions bad;
  bad.relaxation = 0.0;
  EXPECT_THROW(improve_hexes(m, bad, nullptr), InputError);
}

}  // namespace
}  // namespace octomesh
