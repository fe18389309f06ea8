// The operators of improve_tets (quality/tet_improve.h), one at a time, on tiny meshes built so
// that each is accepted or refused for a known reason.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/errors.h"
#include "quality/metrics.h"
#include "quality/predicates.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tests/tet_measures.h"

namespace octomesh {
namespace {

using tet_measures::min_dihedral;
using tet_measures::total_volume;

// Only the named operator, working on every tet (no tet reaches 70.5 degrees but the regular one).
TetImproveOptions only(bool swaps, bool contraction, bool smoothing) {
  TetImproveOptions o;
  o.target_dihedral = 70.5;
  o.target_mean_ratio = 1.0;
  o.rounds = 1;
  o.swaps = swaps;
  o.contraction = contraction;
  o.smoothing = smoothing;
  o.optimisation = false;
  return o;
}

void expect_positive(const Mesh& m) {
  for (const auto& t : m.tets.cells)
    EXPECT_GT(orient3d(m.points[static_cast<size_t>(t[0])], m.points[static_cast<size_t>(t[1])],
                       m.points[static_cast<size_t>(t[2])], m.points[static_cast<size_t>(t[3])]),
              0);
}

// Three tets around the edge a = (0, 0, h), b = (0, 0, -h) with the ring r0, r1, r2 on the unit
// circle in z = 0 (tets (a, b, r_i, r_i+1), positive).
Mesh three_around_an_edge(double h) {
  Mesh m;
  m.points = {Vec3(0, 0, h), Vec3(0, 0, -h)};
  for (int i = 0; i < 3; ++i) {
    const double t = -2.0 * M_PI * i / 3.0;  // clockwise seen from a
    m.points.push_back(Vec3(std::cos(t), std::sin(t), 0));
  }
  for (int i = 0; i < 3; ++i) m.tets.add({0, 1, 2 + i, 2 + (i + 1) % 3});
  return m;
}

TEST(QualityTetOps, ThreeTwoSwapRemovesALongEdgeThroughASmallRing) {
  Mesh m = three_around_an_edge(3.0);
  expect_positive(m);
  const double before = min_dihedral(m);
  const TetImproveStats s = improve_tets(m, only(true, false, false));
  EXPECT_EQ(s.edge_removals, 1);
  ASSERT_EQ(m.tets.size(), 2u);
  expect_positive(m);
  EXPECT_GT(min_dihedral(m), before);
  EXPECT_NEAR(total_volume(m), 3.0 * std::sqrt(3.0) / 4.0 * 2.0 * 3.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.min_dihedral_after, min_dihedral(m), 1e-9);
}

TEST(QualityTetOps, ThreeTwoSwapRefusedWhenTheTwoTetsWouldBeWorse) {
  // A short edge through a wide ring: the 3 tets around it are better than the 2 flat ones.
  Mesh m = three_around_an_edge(0.25);
  const Mesh original = m;
  Mesh two = m;
  two.tets.cells = {{2, 3, 4, 1}, {2, 4, 3, 0}};
  expect_positive(two);
  ASSERT_LT(min_dihedral(two), min_dihedral(m));
  const TetImproveStats s = improve_tets(m, only(true, false, false));
  EXPECT_EQ(s.edge_removals, 0);
  EXPECT_EQ(s.face_swaps, 0);
  EXPECT_TRUE(m.tets.cells == original.tets.cells);
}

// Two tets sharing the face (p0, p1, p2) in z = 0, apexes d above and e below.
Mesh two_on_a_face(const Vec3& d, const Vec3& e) {
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0, 2, 0), d, e};
  m.tets.add({0, 1, 2, 3});  // d above the counter-clockwise face
  m.tets.add({0, 2, 1, 4});
  return m;
}

TEST(QualityTetOps, TwoThreeSwapOfTwoFlatTets) {
  Mesh m = two_on_a_face(Vec3(0.6, 0.6, 0.2), Vec3(0.6, 0.6, -0.2));
  expect_positive(m);
  const double before = min_dihedral(m), volume = total_volume(m);
  const TetImproveStats s = improve_tets(m, only(true, false, false));
  EXPECT_EQ(s.face_swaps, 1);
  ASSERT_EQ(m.tets.size(), 3u);
  expect_positive(m);
  for (const auto& t : m.tets.cells) {  // every new tet has the edge d-e
    EXPECT_NE(std::find(t.begin(), t.end(), 3), t.end());
    EXPECT_NE(std::find(t.begin(), t.end(), 4), t.end());
  }
  EXPECT_GT(min_dihedral(m), before);
  EXPECT_NEAR(total_volume(m), volume, 1e-12);
}

TEST(QualityTetOps, TwoThreeSwapRefusedWhenTheUnionIsNotConvex) {
  // d-e misses the shared face: one of the three tets around d-e would be inverted.
  Mesh m = two_on_a_face(Vec3(0.3, 0.3, 0.2), Vec3(3.0, 3.0, -0.2));
  expect_positive(m);
  const Mesh original = m;
  const TetImproveStats s = improve_tets(m, only(true, false, false));
  EXPECT_EQ(s.face_swaps, 0);
  EXPECT_TRUE(m.tets.cells == original.tets.cells);
}

// A regular tet with an interior vertex u (id 4) joined to its 4 faces.
Mesh tet_with_interior_vertex(const Vec3& u) {
  Mesh m;
  m.points = {Vec3(1, 1, 1), Vec3(1, -1, -1), Vec3(-1, 1, -1), Vec3(-1, -1, 1), u};
  if (orient3d(m.points[0], m.points[1], m.points[2], m.points[3]) < 0)
    std::swap(m.points[0], m.points[1]);
  const std::array<std::array<int, 3>, 4> faces = kTetFaces;
  for (const auto& f : faces) m.tets.add({f[0], f[2], f[1], 4});  // inward face + u: positive
  return m;
}

TEST(QualityTetOps, ContractionRemovesAnInteriorVertexNearACorner) {
  Mesh m = tet_with_interior_vertex(Vec3(0.9, 0.9, 0.9));
  const Vec3 corner = m.points[0];
  m.points[4] = 0.95 * corner;
  expect_positive(m);
  const double volume = total_volume(m);
  const TetImproveStats s = improve_tets(m, only(false, true, false));
  EXPECT_EQ(s.contractions, 1);
  ASSERT_EQ(m.tets.size(), 1u);
  ASSERT_EQ(m.points.size(), 4u);  // the contracted vertex is removed from the points
  expect_positive(m);
  EXPECT_NEAR(min_dihedral(m), std::acos(1.0 / 3.0) * 180.0 / M_PI, 1e-9);
  EXPECT_NEAR(total_volume(m), volume, 1e-12);
}

TEST(QualityTetOps, ContractionNeverRemovesABoundaryVertex) {
  // u on the face (0, 1, 2), close to corner 0: its three tets are slivers, but u is on the
  // boundary.
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(0.05, 0.05, 0)};
  m.tets.cells = {{4, 1, 2, 3}, {0, 4, 2, 3}, {0, 1, 4, 3}};
  expect_positive(m);
  const Mesh original = m;
  const TetImproveStats s = improve_tets(m, only(false, true, false));
  EXPECT_EQ(s.contractions, 0);
  EXPECT_TRUE(m.tets.cells == original.tets.cells);
  EXPECT_EQ(m.points.size(), 5u);
}

TEST(QualityTetOps, SmoothingCentresAnInteriorVertex) {
  Mesh m = tet_with_interior_vertex(Vec3(0.5, 0.4, 0.3));
  const double before = min_dihedral(m);
  const TetImproveStats s = improve_tets(m, only(false, false, true));
  EXPECT_GT(s.moves, 0);
  EXPECT_GT(min_dihedral(m), before);
  EXPECT_LT(m.points[4].norm(), Vec3(0.5, 0.4, 0.3).norm());  // towards the centre (origin)
  expect_positive(m);
  EXPECT_EQ(m.tets.size(), 4u);
}

TEST(QualityTetOps, BoundaryVerticesStayWithoutAProjection) {
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(0.05, 0.05, 0)};
  m.tets.cells = {{4, 1, 2, 3}, {0, 4, 2, 3}, {0, 1, 4, 3}};
  const Mesh original = m;
  TetImproveOptions o = only(false, false, true);
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_EQ(s.boundary_moves, 0);
  EXPECT_TRUE(m.points == original.points);
}

TEST(QualityTetOps, BoundaryVertexSlidesOnThePlaneThroughTheProjection) {
  // The same boundary sliver, with a projection onto the plane z = 0: vertex 4 slides in the
  // plane (z stays 0) and the slivers improve; no boundary triangle turns by more than 1 degree
  // (so the apex 3, which the projection would pull down to z = 0, stays).
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(0.05, 0.05, 0)};
  m.tets.cells = {{4, 1, 2, 3}, {0, 4, 2, 3}, {0, 1, 4, 3}};
  const Mesh original = m;
  const double before = min_dihedral(m);
  TetImproveOptions o = only(false, false, true);
  o.max_normal_turn = 1.0;
  o.project = [](const Vec3& p) { return Vec3(p.x(), p.y(), 0.0); };
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_GT(s.boundary_moves, 0);
  EXPECT_EQ(m.points[4].z(), 0.0);
  EXPECT_GT(min_dihedral(m), before);
  expect_positive(m);
  EXPECT_EQ(m.points[3], original.points[3]);
  for (size_t v : {0, 1, 2, 4}) EXPECT_EQ(m.points[v].z(), 0.0) << v;
  const Mesh b0 = boundary_surface(original), b1 = boundary_surface(m);
  ASSERT_TRUE(b0.tris.cells == b1.tris.cells);
  for (size_t f = 0; f < b0.tris.size(); ++f) {
    const auto n = [&](const Mesh& x) {
      const auto& t = b0.tris.cells[f];
      const Vec3& a = x.points[static_cast<size_t>(t[0])];
      return (x.points[static_cast<size_t>(t[1])] - a)
          .cross(x.points[static_cast<size_t>(t[2])] - a)
          .normalized();
    };
    EXPECT_GE(n(original).dot(n(m)), std::cos(1.0 * M_PI / 180.0)) << f;
  }
}

TEST(QualityTetOps, BadOptionsAreInputErrors) {
  Mesh m = three_around_an_edge(0.25);
  TetImproveOptions o;
  o.target_dihedral = 0.0;
  EXPECT_THROW(improve_tets(m, o), InputError);
  o = TetImproveOptions{};
  o.max_ring = 2;
  EXPECT_THROW(improve_tets(m, o), InputError);
  m.tets.cells[0][0] = 99;
  EXPECT_THROW(improve_tets(m), InputError);
}

}  // namespace
}  // namespace octomesh
