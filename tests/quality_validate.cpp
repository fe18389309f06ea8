// Validators on meshes built to fail each check (open, non-manifold, flipped, degenerate,
// inverted, concave, hanging nodes) and on meshes that pass (icosahedron, Kuhn cubes, hex grids),
// with exact counts.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "common/errors.h"
#include "quality/validate.h"
#include "tests/test_meshes.h"

namespace octomesh {
namespace {

using test_meshes::kuhn_grid;
using test_meshes::hex_grid;

using Tri = std::array<std::int32_t, 3>;
using Quad = std::array<std::int32_t, 4>;
using Tet = std::array<std::int32_t, 4>;
using Hex = std::array<std::int32_t, 8>;

// The closed, outward surface of the tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1).
Mesh tet_surface() {
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  for (const auto& f : kTetFaces) m.tris.add({f[0], f[1], f[2]});
  return m;
}

// Regular icosahedron with edge 2: vertices (0, +-1, +-phi) and cyclic permutations; faces are
// the triples of mutually adjacent vertices, oriented outward.
Mesh icosahedron() {
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  Mesh m;
  for (int s1 : {-1, 1}) {
    for (int s2 : {-1, 1}) {
      m.points.emplace_back(0, s1, s2 * phi);
      m.points.emplace_back(s1, s2 * phi, 0);
      m.points.emplace_back(s2 * phi, 0, s1);
    }
  }
  auto adjacent = [&](int a, int b) {
    return std::abs((m.points[a] - m.points[b]).norm() - 2) < 1e-9;
  };
  for (int a = 0; a < 12; ++a) {
    for (int b = a + 1; b < 12; ++b) {
      for (int c = b + 1; c < 12; ++c) {
        if (!adjacent(a, b) || !adjacent(b, c) || !adjacent(a, c)) continue;
        const Vec3 n = (m.points[b] - m.points[a]).cross(m.points[c] - m.points[a]);
        if (n.dot(m.points[a]) > 0) {
          m.tris.add({a, b, c});
        } else {
          m.tris.add({a, c, b});
        }
      }
    }
  }
  return m;
}


// Adds the axis-aligned hex [x0, x0+sx] x [y0, y0+sy] x [z0, z0+sz] with new points.
void add_box_hex(Mesh& m, const Vec3& lo, const Vec3& size) {
  const auto base = static_cast<std::int32_t>(m.points.size());
  const double dx[8] = {0, 1, 1, 0, 0, 1, 1, 0}, dy[8] = {0, 0, 1, 1, 0, 0, 1, 1};
  for (int c = 0; c < 8; ++c) {
    m.points.push_back(lo + Vec3(dx[c] * size.x(), dy[c] * size.y(), c < 4 ? 0 : size.z()));
  }
  m.hexes.add({base, base + 1, base + 2, base + 3, base + 4, base + 5, base + 6, base + 7});
}


TEST(QualityValidate, ClosedTetSurfacePasses) {
  const SurfaceCheck s = check_surface(tet_surface());
  EXPECT_EQ(s.vertices, 4);
  EXPECT_EQ(s.edges, 6);
  EXPECT_EQ(s.faces, 4);
  EXPECT_EQ(s.boundary_edges, 0);
  EXPECT_EQ(s.misoriented_edges, 0);
  EXPECT_EQ(s.euler_characteristic, 2);
  EXPECT_EQ(s.genus, 0);
  EXPECT_EQ(s.components, 1);
  EXPECT_TRUE(s.closed_manifold());
  EXPECT_TRUE(s.oriented());
  EXPECT_NEAR(s.enclosed_volume, 1.0 / 6.0, 1e-15);
  EXPECT_NEAR(s.area, 1.5 + std::sqrt(3.0) / 2.0, 1e-14);
}

TEST(QualityValidate, OpenSurfaceHasThreeBoundaryEdges) {
  Mesh m = tet_surface();
  m.tris.cells.pop_back();
  const SurfaceCheck s = check_surface(m);
  EXPECT_EQ(s.boundary_edges, 3);
  EXPECT_EQ(s.edges, 6);
  EXPECT_EQ(s.euler_characteristic, 1);
  EXPECT_EQ(s.genus, -1);
  EXPECT_FALSE(s.closed_manifold());
  EXPECT_TRUE(s.oriented());
}

TEST(QualityValidate, FlippedTriangleGivesThreeMisorientedEdges) {
  Mesh m = tet_surface();
  std::swap(m.tris.cells[2][1], m.tris.cells[2][2]);
  const SurfaceCheck s = check_surface(m);
  EXPECT_EQ(s.misoriented_edges, 3);
  EXPECT_EQ(s.boundary_edges, 0);
  EXPECT_TRUE(s.closed_manifold());
  EXPECT_FALSE(s.oriented());
  EXPECT_EQ(s.genus, -1);
}

TEST(QualityValidate, NonManifoldEdgeAndVertex) {
  // A fin: a third triangle on edge (0, 1) of the closed tet surface.
  Mesh fin = tet_surface();
  fin.points.emplace_back(0.5, -1.0, 0.0);
  fin.tris.add({0, 1, 4});
  const SurfaceCheck s = check_surface(fin);
  EXPECT_EQ(s.nonmanifold_edges, 1);
  EXPECT_EQ(s.boundary_edges, 2);
  EXPECT_FALSE(s.closed_manifold());
  EXPECT_FALSE(s.oriented());

  // Two closed tet surfaces touching at vertex 0 (a bowtie): one non-manifold vertex.
  Mesh bowtie = tet_surface();
  for (int k = 1; k < 4; ++k) bowtie.points.push_back(-bowtie.points[k]);
  for (const auto& f : kTetFaces) {
    auto remap = [](int v) { return v == 0 ? 0 : v + 3; };
    // Reflection through the origin flips orientation: reverse the faces.
    bowtie.tris.add({remap(f[0]), remap(f[2]), remap(f[1])});
  }
  const SurfaceCheck b = check_surface(bowtie);
  EXPECT_EQ(b.nonmanifold_vertices, 1);
  EXPECT_EQ(b.nonmanifold_edges, 0);
  EXPECT_EQ(b.boundary_edges, 0);
  EXPECT_EQ(b.components, 1);
  EXPECT_EQ(b.euler_characteristic, 3);  // 7 - 12 + 8
  EXPECT_TRUE(b.oriented());
  EXPECT_FALSE(b.closed_manifold());
  EXPECT_NEAR(b.enclosed_volume, 2.0 / 6.0, 1e-15);
}

TEST(QualityValidate, DegenerateFacesExactly) {
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(0.1, 0.2, 0.3), Vec3(0.2, 0.4, 0.6),
              Vec3(0.2, 0.4, std::nextafter(0.6, 1.0)), Vec3(1, 0, 0)};
  m.tris.add({0, 1, 2});      // exactly collinear (doubling is exact)
  m.tris.add({0, 1, 3});      // one ulp off the line: not degenerate
  m.tris.add({0, 0, 4});      // repeated id
  m.quads.add({0, 1, 2, 2});  // repeated id
  m.quads.add({0, 1, 3, 4});  // fine
  const SurfaceCheck s = check_surface(m);
  EXPECT_EQ(s.degenerate_faces, 3);
  EXPECT_EQ(s.triangles, 3);
  EXPECT_EQ(s.quads, 2);
}

TEST(QualityValidate, IcosahedronIsAClosedSphere) {
  const Mesh m = icosahedron();
  ASSERT_EQ(m.tris.size(), 20u);
  const SurfaceCheck s = check_surface(m);
  EXPECT_EQ(s.vertices, 12);
  EXPECT_EQ(s.edges, 30);
  EXPECT_EQ(s.euler_characteristic, 2);
  EXPECT_EQ(s.genus, 0);
  EXPECT_TRUE(s.closed_manifold());
  EXPECT_TRUE(s.oriented());
  EXPECT_EQ(s.degenerate_faces, 0);
  // V = 5/12 (3 + sqrt 5) a^3 with a = 2; area = 5 sqrt(3) a^2.
  EXPECT_NEAR(s.enclosed_volume, 5.0 / 12.0 * (3.0 + std::sqrt(5.0)) * 8.0, 1e-12);
  EXPECT_NEAR(s.area, 5.0 * std::sqrt(3.0) * 4.0, 1e-12);
}

TEST(QualityValidate, QuadTorusHasGenusOne) {
  // An n x m grid of quads wrapped on a torus (R = 3, r = 1), outward: V = nm, E = 2nm, F = nm.
  const int n = 24, m = 12;
  Mesh t;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m;
      t.points.emplace_back((3 + std::cos(v)) * std::cos(u), (3 + std::cos(v)) * std::sin(u),
                            std::sin(v));
    }
  }
  auto id = [&](int i, int j) { return static_cast<std::int32_t>((i % n) * m + (j % m)); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j)
      t.quads.add({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
  }
  SurfaceCheck s = check_surface(t);
  EXPECT_EQ(s.vertices, n * m);
  EXPECT_EQ(s.edges, 2 * n * m);
  EXPECT_EQ(s.euler_characteristic, 0);
  EXPECT_EQ(s.genus, 1);
  EXPECT_TRUE(s.closed_manifold());
  EXPECT_TRUE(s.oriented());
  // The polyhedral torus is inscribed in the smooth one (volume 2 pi^2 R r^2 = 59.2).
  EXPECT_GT(s.enclosed_volume, 0.9 * 2 * M_PI * M_PI * 3);
  EXPECT_LT(s.enclosed_volume, 2 * M_PI * M_PI * 3);
  // Flipping every quad flips the sign of the volume and keeps the orientation consistent.
  for (auto& q : t.quads.cells) std::swap(q[1], q[3]);
  const double flipped = check_surface(t).enclosed_volume;
  EXPECT_NEAR(flipped, -s.enclosed_volume, 1e-12);
}

TEST(QualityValidate, KuhnCubeIsValid) {
  const Mesh m = kuhn_grid(1);
  const VolumeCheck v = check_volume(m);
  EXPECT_EQ(v.cells, 6);
  EXPECT_EQ(v.inverted, 0);
  EXPECT_EQ(v.boundary_faces, 12);
  EXPECT_EQ(v.interior_faces, 6);
  EXPECT_EQ(v.overshared_faces, 0);
  EXPECT_EQ(v.hanging_nodes, 0);
  EXPECT_NEAR(v.total_volume, 1.0, 1e-15);
  EXPECT_EQ(v.boundary.vertices, 8);
  EXPECT_EQ(v.boundary.edges, 18);
  EXPECT_EQ(v.boundary.genus, 0);
  EXPECT_NEAR(v.boundary.enclosed_volume, 1.0, 1e-15);
  EXPECT_TRUE(v.conforming());
  EXPECT_TRUE(v.valid());
  // Each Kuhn tet of a single cube touches the boundary with exactly 2 faces.
  EXPECT_EQ(v.tets_by_boundary_faces[2], 6);
}

TEST(QualityValidate, InvertedAndFlatTets) {
  Mesh m = kuhn_grid(1);
  std::swap(m.tets.cells[0][0], m.tets.cells[0][1]);
  VolumeCheck v = check_volume(m);
  EXPECT_EQ(v.inverted, 1);
  EXPECT_EQ(v.degenerate_cells, 0);
  EXPECT_EQ(v.misoriented_faces, 2);  // its two interior faces now match the neighbours' sense
  EXPECT_FALSE(v.valid());

  Mesh flat;
  flat.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.25, 0.25, 0)};
  flat.tets.add({0, 1, 2, 3});
  v = check_volume(flat);
  EXPECT_EQ(v.inverted, 1);
  EXPECT_EQ(v.degenerate_cells, 1);
}

TEST(QualityValidate, TetTJunctionIsAHangingNode) {
  // Tet (a, b, c, d) above face abc; below it, two tets split abc at the midpoint m of ab.
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0, 2, 0),
              Vec3(0, 0, 2), Vec3(1, 0, 0), Vec3(0.5, 0.5, -1)};
  const int a = 0, b = 1, c = 2, d = 3, mid = 4, e = 5;
  m.tets.add({a, b, c, d});
  m.tets.add({a, c, mid, e});
  m.tets.add({mid, c, b, e});
  VolumeCheck v = check_volume(m);
  EXPECT_EQ(v.inverted, 0);
  EXPECT_EQ(v.hanging_nodes, 1);
  EXPECT_EQ(v.boundary_faces, 10);
  EXPECT_EQ(v.interior_faces, 1);
  EXPECT_FALSE(v.conforming());
  EXPECT_NEAR(v.total_volume, 8.0 / 6.0 + 2.0 / 6.0 + 2.0 / 6.0, 1e-14);

  // Splitting the upper tet at the same midpoint makes the mesh conforming.
  m.tets.cells[0] = {a, mid, c, d};
  m.tets.add({mid, b, c, d});
  v = check_volume(m);
  EXPECT_EQ(v.hanging_nodes, 0);
  EXPECT_EQ(v.interior_faces, 4);
  EXPECT_EQ(v.boundary_faces, 8);
  EXPECT_TRUE(v.conforming());
  EXPECT_TRUE(v.valid());
}

TEST(QualityValidate, VertexInsideAFaceIsAHangingNode) {
  // Tet (a, b, c, d) above face abc; below it, three tets fan from the centroid g of abc.
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(3, 0, 0), Vec3(0, 3, 0),
              Vec3(0, 0, 3), Vec3(1, 1, 0), Vec3(1, 1, -1)};
  const int a = 0, b = 1, c = 2, d = 3, g = 4, e = 5;
  m.tets.add({a, b, c, d});
  m.tets.add({a, g, b, e});
  m.tets.add({b, g, c, e});
  m.tets.add({c, g, a, e});
  const VolumeCheck v = check_volume(m);
  EXPECT_EQ(v.inverted, 0);
  EXPECT_EQ(v.hanging_nodes, 1);
  EXPECT_EQ(v.interior_faces, 3);
  EXPECT_EQ(v.boundary_faces, 10);
  EXPECT_NEAR(v.total_volume, 6.0, 1e-14);
  EXPECT_FALSE(v.conforming());
}

TEST(QualityValidate, HexCubeOfEightIsValid) {
  const Mesh m = hex_grid(2);
  const VolumeCheck v = check_volume(m);
  EXPECT_EQ(v.cells, 8);
  EXPECT_EQ(v.inverted, 0);
  EXPECT_EQ(v.boundary_faces, 24);
  EXPECT_EQ(v.interior_faces, 12);
  EXPECT_EQ(v.hanging_nodes, 0);
  EXPECT_NEAR(v.total_volume, 8.0, 1e-14);
  EXPECT_EQ(v.boundary.vertices, 26);
  EXPECT_EQ(v.boundary.edges, 48);
  EXPECT_EQ(v.boundary.euler_characteristic, 2);
  EXPECT_NEAR(v.boundary.enclosed_volume, 8.0, 1e-14);
  EXPECT_NEAR(v.boundary.area, 24.0, 1e-14);
  EXPECT_TRUE(v.valid());
  EXPECT_EQ(v.hexes_by_boundary_faces[3], 8);  // every hex of a 2^3 grid is a corner hex

  const Mesh boundary = boundary_surface(m);
  EXPECT_EQ(boundary.quads.size(), 24u);
  EXPECT_EQ(boundary.points.size(), m.points.size());
  const SurfaceCheck s = check_surface(boundary);
  EXPECT_TRUE(s.closed_manifold());
  EXPECT_TRUE(s.oriented());
}

TEST(QualityValidate, CoarseHexBesideFourFineHexesHasFiveHangingNodes) {
  Mesh m;
  add_box_hex(m, Vec3(-2, 0, 0), Vec3(2, 2, 2));
  // Four unit hexes on x in [0, 1] sharing their vertices with each other (a 1 x 2 x 2 grid), and
  // the four corners of the coarse face x = 0.
  const auto base = static_cast<std::int32_t>(m.points.size());
  auto id = [&](int i, int j, int k) -> std::int32_t {
    if (i == 0 && (j % 2 == 0) && (k % 2 == 0)) {
      // coarse corners 1 (0,0,0), 2 (0,2,0), 6 (0,2,2), 5 (0,0,2)
      if (j == 0 && k == 0) return 1;
      if (j == 2 && k == 0) return 2;
      if (j == 2 && k == 2) return 6;
      return 5;
    }
    return base + (k * 3 + j) * 2 + i;
  };
  for (int k = 0; k <= 2; ++k) {
    for (int j = 0; j <= 2; ++j) {
      for (int i = 0; i <= 1; ++i) m.points.emplace_back(i, j, k);
    }
  }
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 2; ++j) {
      m.hexes.add({id(0, j, k), id(1, j, k), id(1, j + 1, k), id(0, j + 1, k), id(0, j, k + 1),
                   id(1, j, k + 1), id(1, j + 1, k + 1), id(0, j + 1, k + 1)});
    }
  }
  const VolumeCheck v = check_volume(m);
  EXPECT_EQ(v.inverted, 0);
  EXPECT_EQ(v.hanging_nodes, 5);  // 4 edge midpoints and the centre of the coarse face
  EXPECT_EQ(v.interior_faces, 4);
  EXPECT_EQ(v.boundary_faces, 6 + 16);
  EXPECT_FALSE(v.conforming());
  EXPECT_NEAR(v.total_volume, 8.0 + 4.0, 1e-14);
}

TEST(QualityValidate, ConcaveHexCornerIsInverted) {
  Mesh m;
  add_box_hex(m, Vec3(0, 0, 0), Vec3(1, 1, 1));
  add_box_hex(m, Vec3(3, 0, 0), Vec3(1, 1, 1));
  // Vertex 6 of the second hex pulled inside, past the plane of its neighbours 5, 7, 2
  // (x + y + z = 2 relative to the hex): that corner tet is negative.
  m.points[8 + 6] = Vec3(3.6, 0.6, 0.6);
  const VolumeCheck v = check_volume(m);
  EXPECT_EQ(v.inverted, 1);
  EXPECT_EQ(v.degenerate_cells, 0);
  EXPECT_FALSE(v.valid());
  EXPECT_EQ(v.hexes_by_boundary_faces[6], 2);
}

TEST(QualityValidate, MixedTetsAndHexes) {
  Mesh m = kuhn_grid(1);
  add_box_hex(m, Vec3(5, 0, 0), Vec3(1, 2, 3));
  const VolumeCheck v = check_volume(m);
  EXPECT_EQ(v.tets, 6);
  EXPECT_EQ(v.hexes, 1);
  EXPECT_EQ(v.boundary_faces, 12 + 6);
  EXPECT_NEAR(v.total_volume, 1.0 + 6.0, 1e-14);
  EXPECT_EQ(v.boundary.components, 2);
  EXPECT_EQ(v.boundary.euler_characteristic, 4);
  EXPECT_TRUE(v.valid());
}

TEST(QualityValidate, BadIdsThrowInputError) {
  Mesh m = tet_surface();
  m.tris.add({0, 1, 7});
  EXPECT_THROW(check_surface(m), InputError);
  Mesh t = kuhn_grid(1);
  t.tets.cells[3][2] = -1;
  EXPECT_THROW(check_volume(t), InputError);
  EXPECT_THROW(boundary_surface(t), InputError);
}

// Not a timed test: validates a Kuhn grid of 56^3 cubes (1,053,696 tets) and checks the exact
// counts; the time is printed for the record.
TEST(QualityValidate, MillionTetKuhnGridExactCounts) {
  const int n = 56;
  const Mesh m = kuhn_grid(n);
  ASSERT_EQ(m.tets.size(), 6u * n * n * n);
  const auto start = std::chrono::steady_clock::now();
  const VolumeCheck v = check_volume(m);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("check_volume on %zu tets: %.2f s\n", m.tets.size(), seconds);
  const std::int64_t n2 = n * n, n3 = n2 * n;
  EXPECT_EQ(v.cells, 6 * n3);
  EXPECT_EQ(v.inverted, 0);
  EXPECT_EQ(v.boundary_faces, 12 * n2);
  EXPECT_EQ(v.interior_faces, 12 * n3 - 6 * n2);
  EXPECT_EQ(v.overshared_faces, 0);
  EXPECT_EQ(v.misoriented_faces, 0);
  EXPECT_EQ(v.hanging_nodes, 0);
  EXPECT_EQ(v.vertices, (n + 1) * (n + 1) * (n + 1));
  EXPECT_EQ(v.boundary.vertices, 6 * n2 + 2);
  EXPECT_EQ(v.boundary.edges, 18 * n2);
  EXPECT_EQ(v.boundary.euler_characteristic, 2);
  EXPECT_NEAR(v.total_volume, static_cast<double>(n3), 1e-6);
  EXPECT_NEAR(v.boundary.enclosed_volume, static_cast<double>(n3), 1e-6);
  EXPECT_TRUE(v.valid());
}

}  // namespace
}  // namespace octomesh
