// find_self_intersections: exact counts on hand-made configurations, zero on closed analytic
// surfaces, the broad phase against all pairs, and independence from the thread count.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>

#include "common/errors.h"
#include "quality/self_intersection.h"
#include "tests/test_meshes.h"

namespace octomesh {
namespace {

using test_meshes::icosphere;

constexpr double kPi = 3.14159265358979323846;

int add_point(Mesh& m, double x, double y, double z) {
  m.points.emplace_back(x, y, z);
  return static_cast<int>(m.points.size()) - 1;
}

// The reference triangle of most cases: (0,0,0), (2,0,0), (0,2,0), points 0, 1, 2.
Mesh base_triangle() {
  Mesh m;
  add_point(m, 0, 0, 0);
  add_point(m, 2, 0, 0);
  add_point(m, 0, 2, 0);
  m.tris.add({0, 1, 2});
  return m;
}

std::size_t count(const Mesh& m) { return find_self_intersections(m).pairs; }

TEST(SelfIntersection, CrossingPairAndSeparatedPair) {
  Mesh m = base_triangle();
  const int a = add_point(m, 0.5, 0.5, -1);
  const int b = add_point(m, 0.5, 0.5, 1);
  const int c = add_point(m, 5, 5, 0.25);
  m.tris.add({a, b, c});
  const SelfIntersection r = find_self_intersections(m);
  EXPECT_EQ(r.pairs, 1u);
  EXPECT_EQ(r.pairs_without_degenerate, 1u);
  EXPECT_EQ(r.degenerate_faces, 0u);
  ASSERT_EQ(r.examples.size(), 1u);
  EXPECT_EQ(r.examples[0], std::make_pair(0, 1));

  Mesh lifted = m;
  for (int p : {a, b, c}) lifted.points[static_cast<size_t>(p)].z() += 2.0;
  EXPECT_EQ(count(lifted), 0u);
}

TEST(SelfIntersection, TouchingAtAVertexByIndexIsNotAnIntersection) {
  Mesh m = base_triangle();
  const int a = add_point(m, -1, -1, 1);
  const int b = add_point(m, -2, 1, 2);
  m.tris.add({0, a, b});
  EXPECT_EQ(count(m), 0u);
}

TEST(SelfIntersection, TouchingAtAVertexByCoordinatesOnlyIs) {
  Mesh m = base_triangle();
  const int twin = add_point(m, 0, 0, 0);  // same coordinates as point 0, another index
  const int a = add_point(m, -1, -1, 1);
  const int b = add_point(m, -2, 1, 2);
  m.tris.add({twin, a, b});
  EXPECT_EQ(count(m), 1u);
}

TEST(SelfIntersection, VertexTouchingAnEdgeOrTheInteriorCounts) {
  for (const Vec3& touch : {Vec3(1, 0, 0), Vec3(0.5, 0.5, 0), Vec3(1, 1, 0)}) {
    Mesh m = base_triangle();
    const int p = add_point(m, touch.x(), touch.y(), touch.z());
    const int a = add_point(m, 1, 1, 2);
    const int b = add_point(m, 3, -1, 1);
    m.tris.add({p, a, b});
    EXPECT_EQ(count(m), 1u) << touch.transpose();
    // Just above the plane (1e-30 is far below any floating-point tolerance): no contact.
    m.points[static_cast<size_t>(p)].z() = 1e-30;
    EXPECT_EQ(count(m), 0u) << touch.transpose();
  }
}

TEST(SelfIntersection, SharedVertexMeetingElsewhere) {
  // Shares point 0 and crosses the reference triangle along a segment from it.
  Mesh m = base_triangle();
  const int a = add_point(m, 1, 1, -1);
  const int b = add_point(m, 1, 1, 1);
  m.tris.add({0, a, b});
  EXPECT_EQ(count(m), 1u);
  // Shares point 0 and its opposite edge passes through the reference triangle.
  Mesh n = base_triangle();
  const int c = add_point(n, 0.5, 0.5, -1);
  const int d = add_point(n, 0.5, 0.5, 1);
  n.tris.add({0, c, d});
  EXPECT_EQ(count(n), 1u);
}

TEST(SelfIntersection, CoplanarPairs) {
  Mesh overlap = base_triangle();
  {
    const int a = add_point(overlap, 0.5, 0.5, 0);
    const int b = add_point(overlap, 3, 0.5, 0);
    const int c = add_point(overlap, 0.5, 3, 0);
    overlap.tris.add({a, b, c});
  }
  EXPECT_EQ(count(overlap), 1u);

  Mesh apart = base_triangle();  // boxes overlap, triangles do not
  {
    const int a = add_point(apart, 2, 2, 0);
    const int b = add_point(apart, 1.5, 0.6, 0);
    const int c = add_point(apart, 0.6, 1.5, 0);
    apart.tris.add({a, b, c});
  }
  EXPECT_EQ(count(apart), 0u);

  Mesh fan_overlap = base_triangle();  // shares point 0, overlaps inside the reference triangle
  {
    const int a = add_point(fan_overlap, 1, 1, 0);
    const int b = add_point(fan_overlap, -1, 1, 0);
    fan_overlap.tris.add({0, a, b});
  }
  EXPECT_EQ(count(fan_overlap), 1u);

  Mesh fan_apart = base_triangle();  // shares point 0, on the other side of the y axis
  {
    const int a = add_point(fan_apart, -1, 1, 0);
    const int b = add_point(fan_apart, -1, -1, 0);
    fan_apart.tris.add({0, a, b});
  }
  EXPECT_EQ(count(fan_apart), 0u);
}

TEST(SelfIntersection, EdgeSharingPairs) {
  // Flat pair on opposite sides of the shared edge 1-2: a planar quad, no intersection.
  Mesh flat = base_triangle();
  flat.tris.add({2, 1, add_point(flat, 2, 2, 0)});
  EXPECT_EQ(count(flat), 0u);
  // Fold-over: the second triangle lies on the same side, in the same plane.
  Mesh fold = base_triangle();
  fold.tris.add({2, 1, add_point(fold, 0.5, 0.5, 0)});
  EXPECT_EQ(count(fold), 1u);
  // Almost folded, but lifted off the plane by 1e-30: only the shared edge in common.
  Mesh near_fold = base_triangle();
  near_fold.tris.add({2, 1, add_point(near_fold, 0.5, 0.5, 1e-30)});
  EXPECT_EQ(count(near_fold), 0u);
  // A dihedral angle: only the shared edge.
  Mesh bent = base_triangle();
  bent.tris.add({2, 1, add_point(bent, 0.5, 0.5, 1)});
  EXPECT_EQ(count(bent), 0u);
}

TEST(SelfIntersection, ZeroAreaTriangles) {
  // A collinear triangle (a segment) piercing the reference triangle.
  Mesh pierce = base_triangle();
  {
    const int a = add_point(pierce, 0.5, 0.5, -1);
    const int b = add_point(pierce, 0.5, 0.5, 1);
    const int c = add_point(pierce, 0.5, 0.5, 3);
    pierce.tris.add({a, b, c});
  }
  EXPECT_EQ(count(pierce), 1u);
  // A collinear triangle lying in the plane across the reference triangle.
  Mesh across = base_triangle();
  {
    const int a = add_point(across, -1, 0.5, 0);
    const int b = add_point(across, 3, 0.5, 0);
    const int c = add_point(across, 1, 0.5, 0);
    across.tris.add({a, b, c});
  }
  EXPECT_EQ(count(across), 1u);
  // A triangle of two coincident points (distinct indices) and a third, piercing.
  Mesh twin = base_triangle();
  {
    const int a = add_point(twin, 0.5, 0.5, -1);
    const int b = add_point(twin, 0.5, 0.5, -1);
    const int c = add_point(twin, 0.6, 0.4, 1);
    twin.tris.add({a, b, c});
  }
  EXPECT_EQ(count(twin), 1u);
  // A zero-area triangle on the shared edge 1-2 (its third point is on that edge) is the edge
  // itself: nothing beyond it.
  Mesh on_edge = base_triangle();
  on_edge.tris.add({2, 1, add_point(on_edge, 1, 1, 0)});
  EXPECT_EQ(count(on_edge), 0u);
  // Two zero-area triangles on the line of their shared edge, both reaching past point 1.
  Mesh collinear = base_triangle();
  {
    const int a = add_point(collinear, 3, -1, 0);
    const int b = add_point(collinear, 4, -2, 0);
    collinear.tris.add({1, 2, a});
    collinear.tris.add({2, 1, b});
  }
  // The two segments overlap past point 1; each meets the reference triangle only in edge 1-2.
  EXPECT_EQ(count(collinear), 1u);
  // A single point (one index three times) inside the reference triangle, and one outside it.
  Mesh dot = base_triangle();
  {
    const int p = add_point(dot, 0.5, 0.5, 0);
    const int q = add_point(dot, 5, 5, 0);
    dot.tris.add({p, p, p});
    dot.tris.add({q, q, q});
  }
  EXPECT_EQ(count(dot), 1u);
  // The zero-area faces are counted, and pairs holding one are told apart.
  const SelfIntersection r = find_self_intersections(dot);
  EXPECT_EQ(r.degenerate_faces, 2u);
  EXPECT_EQ(r.pairs_without_degenerate, 0u);
  Mesh mixed = pierce;  // the piercing segment plus a crossing non-degenerate face
  {
    const int a = add_point(mixed, 1, 0.25, -1);
    const int b = add_point(mixed, 1, 0.25, 1);
    const int c = add_point(mixed, 3, 3, 0.5);
    mixed.tris.add({a, b, c});
  }
  const SelfIntersection rm = find_self_intersections(mixed);
  EXPECT_EQ(rm.pairs, 2u);  // the new face crosses the base triangle, not the segment
  EXPECT_EQ(rm.pairs_without_degenerate, 1u);
  EXPECT_EQ(rm.degenerate_faces, 1u);
}

TEST(SelfIntersection, DuplicateFace) {
  Mesh m = base_triangle();
  m.tris.add({2, 0, 1});
  EXPECT_EQ(count(m), 1u);
  Mesh flat;
  add_point(flat, 0, 0, 0);
  add_point(flat, 1, 1, 1);
  add_point(flat, 2, 2, 2);
  flat.tris.add({0, 1, 2});
  flat.tris.add({1, 2, 0});
  EXPECT_EQ(count(flat), 0u);  // a collinear face is the union of its edges
}

TEST(SelfIntersection, QuadHalvesAreNumberedAfterTriangles) {
  Mesh m;
  // The triangle's points have x - y <= -1: it pierces the quad's 0-2-3 half only.
  const int a = add_point(m, 0.5, 1.5, -1);
  const int b = add_point(m, 0.5, 1.5, 1);
  const int c = add_point(m, -2, 3, 0.5);
  m.tris.add({a, b, c});
  // Quad (0,0,0) (2,0,0) (2,2,0) (0,2,0): half 0-1-2 covers x > y, half 0-2-3 covers x < y.
  const int q0 = add_point(m, 0, 0, 0);
  const int q1 = add_point(m, 2, 0, 0);
  const int q2 = add_point(m, 2, 2, 0);
  const int q3 = add_point(m, 0, 2, 0);
  m.quads.add({q0, q1, q2, q3});
  const SelfIntersection r = find_self_intersections(m);
  EXPECT_EQ(r.pairs, 1u);
  ASSERT_EQ(r.examples.size(), 1u);
  EXPECT_EQ(r.examples[0], std::make_pair(0, 2));
}


// Torus around z: nu x nv quads (u around z, v around the tube), or each split into triangles.
Mesh torus(int nu, int nv, double major, double minor, bool quads) {
  Mesh m;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * kPi * i / nu, w = 2 * kPi * j / nv;
      m.points.emplace_back((major + minor * std::cos(w)) * std::cos(u),
                            (major + minor * std::cos(w)) * std::sin(u), minor * std::sin(w));
    }
  }
  auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if (quads) {
        m.quads.add({a, b, c, d});
      } else {
        m.tris.add({a, b, c});
        m.tris.add({a, c, d});
      }
    }
  }
  return m;
}

TEST(SelfIntersection, ClosedConvexIcosphereHasNone) {
  const Mesh m = icosphere(4, 10.0);
  ASSERT_EQ(m.tris.size(), 5120u);
  EXPECT_EQ(count(m), 0u);
}

TEST(SelfIntersection, AnalyticTorusHasNone) {
  const Mesh tri = torus(96, 48, 20.0, 6.0, false);
  ASSERT_EQ(tri.tris.size(), 2u * 96 * 48);
  EXPECT_EQ(count(tri), 0u);
  const Mesh quad = torus(96, 48, 20.0, 6.0, true);
  EXPECT_EQ(count(quad), 0u);
}

TEST(SelfIntersection, TorusWithOneVertexPushedThroughTheHole) {
  // Point (i = 0, j = 0) sits on the outer equator at x = R + r. Moved to the far side of the
  // torus (x = -(R + r) - 1, outside it), its six fan triangles cross the tube twice.
  Mesh m = torus(64, 32, 20.0, 6.0, false);
  m.points[0] = Vec3(-27.0, 0.0, 0.0);
  const SelfIntersection r = find_self_intersections(m, 1000);
  EXPECT_GT(r.pairs, 0u);
  // Every pair has one of the moved vertex's faces in it (the rest of the torus is intact).
  auto has_vertex_0 = [&](int face) {
    const auto& c = m.tris.cells[static_cast<size_t>(face)];
    return c[0] == 0 || c[1] == 0 || c[2] == 0;
  };
  for (const auto& [f, g] : r.examples)
    EXPECT_TRUE(has_vertex_0(f) || has_vertex_0(g)) << f << " " << g;
  EXPECT_EQ(r.examples.size(), r.pairs);  // fewer than 1000
}

// A random soup with shared indices, coplanar and coincident points: the broad phase must find
// exactly the pairs a test of every pair alone finds.
TEST(SelfIntersection, BroadPhaseMatchesAllPairs) {
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> coord(0, 8);  // small integer grid: many exact degeneracies
  Mesh m;
  for (int i = 0; i < 60; ++i) add_point(m, coord(rng), coord(rng), coord(rng) * 0.25);
  std::uniform_int_distribution<int> pick(0, 59);
  for (int f = 0; f < 150; ++f) m.tris.add({pick(rng), pick(rng), pick(rng)});
  std::size_t expected = 0;
  for (size_t i = 0; i < m.tris.size(); ++i) {
    for (size_t j = i + 1; j < m.tris.size(); ++j) {
      Mesh pair;
      pair.points = m.points;
      pair.tris.add(m.tris.cells[i]);
      pair.tris.add(m.tris.cells[j]);
      expected += count(pair);
    }
  }
  const SelfIntersection all = find_self_intersections(m, 100000);
  EXPECT_EQ(all.pairs, expected);
  EXPECT_GT(expected, 100u);  // the soup is dense: the comparison is not vacuous
  EXPECT_EQ(all.examples.size(), expected);
}

TEST(SelfIntersection, ResultDoesNotDependOnThreadCount) {
  Mesh m = torus(200, 100, 20.0, 6.0, false);
  for (int k = 0; k < 20; ++k) m.points[static_cast<size_t>(k * 997)] *= -1.0;
  SelfIntersection one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = find_self_intersections(m, 8);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = find_self_intersections(m, 8);
  }
  EXPECT_GT(one.pairs, 8u);
  EXPECT_EQ(one.pairs, two.pairs);
  EXPECT_EQ(one.examples, two.examples);
  ASSERT_EQ(one.examples.size(), 8u);
  for (size_t i = 1; i < one.examples.size(); ++i) EXPECT_LT(one.examples[i - 1], one.examples[i]);
}

TEST(SelfIntersection, BadInputThrows) {
  Mesh m = base_triangle();
  m.tris.add({0, 1, 7});
  EXPECT_THROW(find_self_intersections(m), InputError);
  Mesh nan = base_triangle();
  nan.points[1].x() = std::numeric_limits<double>::quiet_NaN();
  nan.tris.add({0, 1, 2});
  EXPECT_THROW(find_self_intersections(nan), InputError);
}

}  // namespace
}  // namespace octomesh
