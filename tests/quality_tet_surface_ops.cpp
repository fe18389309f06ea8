// The sliver and surface operators of improve_tets (quality/tet_improve.h): the worst-angle
// ascent, fitting boundary vertices onto the surface, cap and corner removal, each accepted or refused
// for a known reason on a tiny mesh.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "quality/metrics.h"
#include "quality/predicates.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tests/tet_measures.h"

namespace octomesh {
namespace {

using tet_measures::min_dihedral;
using tet_measures::non_positive;

// Only the operator under test: every tet is worked on (target 70.5 degrees).
TetImproveOptions none() {
  TetImproveOptions o;
  o.target_dihedral = 70.5;
  o.target_mean_ratio = 1.0;
  o.rounds = 1;
  o.swaps = false;
  o.contraction = false;
  o.smoothing = false;
  o.optimisation = false;
  return o;
}

// Adds the tet (a, b, c, d), or (b, a, c, d) when that one is the positive order.
void add_positive(Mesh& m, std::int32_t a, std::int32_t b, std::int32_t c, std::int32_t d) {
  if (orient3d(m.points[static_cast<size_t>(a)], m.points[static_cast<size_t>(b)],
               m.points[static_cast<size_t>(c)], m.points[static_cast<size_t>(d)]) < 0)
    std::swap(a, b);
  m.tets.add({a, b, c, d});
}

// A regular tet with an interior vertex u (id 4) joined to its 4 faces.
Mesh tet_with_interior_vertex(const Vec3& u) {
  Mesh m;
  m.points = {Vec3(1, 1, 1), Vec3(1, -1, -1), Vec3(-1, 1, -1), Vec3(-1, -1, 1), u};
  for (const auto& f : kTetFaces) add_positive(m, f[0], f[1], f[2], 4);
  return m;
}

TEST(QualityTetSurfaceOps, AscentTakesAnInteriorVertexToTheBestPlace) {
  // By symmetry the best place for u is the centre (the origin): the ascent must reach its
  // minimum dihedral angle (to 0.2 degrees) from a sliver position close to a face.
  const double best = min_dihedral(tet_with_interior_vertex(Vec3::Zero()));
  Mesh m = tet_with_interior_vertex(Vec3(0.3, 0.25, -0.28));
  const Mesh outer = m;
  const double before = min_dihedral(m);
  ASSERT_LT(before, 10.0);
  TetImproveOptions o = none();
  o.optimisation = true;
  o.rounds = 3;
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_GT(s.optimised, 0);
  EXPECT_EQ(s.optimised, s.moves);
  EXPECT_EQ(non_positive(m), 0);
  EXPECT_GE(min_dihedral(m), best - 0.2);
  EXPECT_LE(min_dihedral(m), best + 1e-9);
  EXPECT_LT(m.points[4].norm(), 0.05);
  for (size_t v = 0; v < 4; ++v) EXPECT_EQ(m.points[v], outer.points[v]) << v;
}

// The corner tet (0, 1, 2, 3) with vertex 4 in (or near) its base face z = 0, fanned: three tets
// sharing the apex 3; every vertex is on the boundary.
Mesh base_fan(const Vec3& u) {
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), u};
  m.tets.cells = {{4, 1, 2, 3}, {0, 4, 2, 3}, {0, 1, 4, 3}};
  m.point_tags.assign(5, kTagBoundary);
  return m;
}

Vec3 onto_plane(const Vec3& p) { return Vec3(p.x(), p.y(), 0.0); }

TEST(QualityTetSurfaceOps, AscentOfBoundaryVerticesStaysOnTheSurface) {
  // The base vertices 0, 1, 2, 4 slide in the plane z = 0 (the projection); the apex 3, which
  // the projection would pull down, stays (normals may turn by 1 degree only).
  Mesh m = base_fan(Vec3(0.05, 0.05, 0));
  const double before = min_dihedral(m);
  TetImproveOptions o = none();
  o.optimisation = true;
  o.project = onto_plane;
  o.max_normal_turn = 1.0;
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_GT(s.boundary_moves, 0);
  EXPECT_EQ(s.optimised, s.boundary_moves);
  for (size_t v : {0, 1, 2, 4}) EXPECT_EQ(m.points[v].z(), 0.0) << v;
  EXPECT_EQ(m.points[3], Vec3(0, 0, 1));
  EXPECT_GT(min_dihedral(m), before + 1.0);
  EXPECT_EQ(non_positive(m), 0);
  // Without a projection nothing moves.
  Mesh fixed = base_fan(Vec3(0.05, 0.05, 0));
  const Mesh original = fixed;
  o.project = nullptr;
  EXPECT_EQ(improve_tets(fixed, o).boundary_moves, 0);
  EXPECT_TRUE(fixed.points == original.points);
}

// base_fan with the corners fixed (kTagFeature: only vertex 4 can be fitted) and, apart, a
// sliver tet (ids 5..8, not on the boundary) that holds the mesh minimum.
Mesh base_fan_and_sliver(const Vec3& u) {
  Mesh m = base_fan(u);
  for (size_t v = 0; v < 4; ++v) m.point_tags[v] |= kTagFeature;
  for (const Vec3& p : {Vec3(5, 0, 0), Vec3(6, 0, 0), Vec3(5.5, 1, 0.01), Vec3(5.5, 0.5, -0.01)}) {
    m.points.push_back(p);
    m.point_tags.push_back(0);
  }
  add_positive(m, 5, 6, 7, 8);
  return m;
}

TEST(QualityTetSurfaceOps, FittingMovesABoundaryVertexOntoTheSurface) {
  // Vertex 4 is 0.05 below the plane z = 0 that the projection models.
  Mesh m = base_fan_and_sliver(Vec3(0.3, 0.3, -0.05));
  ASSERT_EQ(non_positive(m), 0);
  const double sliver = min_dihedral(m);
  ASSERT_LT(sliver, 5.0);
  TetImproveOptions o = none();
  o.project = onto_plane;
  o.fit_distance = 0.01;
  o.fit_min_dihedral = 0.0;
  o.fit_min_mean_ratio = 0.0;
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_EQ(s.far_before, 1);
  EXPECT_EQ(s.fits, 1);
  EXPECT_EQ(s.far_after, 0);
  EXPECT_EQ(m.points[4], Vec3(0.3, 0.3, 0.0));
  EXPECT_EQ(non_positive(m), 0);
  EXPECT_GE(min_dihedral(m), sliver);
  // Not farther than fit_distance: not a candidate.
  Mesh near = base_fan_and_sliver(Vec3(0.3, 0.3, -0.005));
  const TetImproveStats sn = improve_tets(near, o);
  EXPECT_EQ(sn.far_before, 0);
  EXPECT_EQ(near.points[4].z(), -0.005);
}

TEST(QualityTetSurfaceOps, FittingThatWouldInvertOrGoUnderTheFloorIsRefused) {
  // The surface modelled at z = 1.5, above the apex: the fit would invert all three tets.
  Mesh m = base_fan_and_sliver(Vec3(0.3, 0.3, -0.05));
  TetImproveOptions o = none();
  o.project = [](const Vec3& p) { return Vec3(p.x(), p.y(), 1.5); };
  o.fit_distance = 0.01;
  o.fit_min_dihedral = 0.0;
  o.fit_min_mean_ratio = 0.0;
  o.max_normal_turn = 89.9;
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_EQ(s.far_before, 1);
  EXPECT_EQ(s.fits, 0);
  EXPECT_EQ(s.fits_refused, 1);
  EXPECT_EQ(m.points[4], Vec3(0.3, 0.3, -0.05));
  EXPECT_EQ(non_positive(m), 0);
  // Onto z = 0 with a floor above the star's quality there: accepted only when the star does
  // not get worse.
  Mesh at = base_fan(Vec3(0.3, 0.3, 0.0)), here = base_fan(Vec3(0.3, 0.3, -0.05));
  const double q_at = min_dihedral(at), q_here = min_dihedral(here);
  ASSERT_GT(std::abs(q_at - q_here), 1e-6);
  Mesh f = base_fan_and_sliver(Vec3(0.3, 0.3, -0.05));
  o.project = onto_plane;
  o.fit_min_dihedral = q_at + 1.0;
  const TetImproveStats sf = improve_tets(f, o);
  EXPECT_EQ(sf.fits, q_at > q_here ? 1 : 0) << q_here << " -> " << q_at;
  EXPECT_EQ(f.points[4].z(), q_at > q_here ? 0.0 : -0.05);
  // With the floor at 0 (under both) it is accepted either way.
  Mesh g = base_fan_and_sliver(Vec3(0.3, 0.3, -0.05));
  o.fit_min_dihedral = 0.0;
  const TetImproveStats sg = improve_tets(g, o);
  EXPECT_EQ(sg.fits, 1) << sg.far_before << " " << sg.fits_refused << " " << q_here << " " << q_at;
}

// A flat cap (a, b, c, d) = (0, 1, 2, 3) on the edge a-b of the surface: boundary faces a-b-c and
// a-b-d on top (z = 0 at a, b and `lift` at c, d), glued below to the tets (a, c, d, e) and
// (b, c, d, e) with e = (0.5, 0, -1).
Mesh cap_on_an_edge(double lift) {
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, 1, lift), Vec3(0.5, -1, lift),
              Vec3(0.5, 0, -1)};
  add_positive(m, 0, 1, 2, 3);
  add_positive(m, 0, 2, 3, 4);
  add_positive(m, 1, 2, 3, 4);
  m.point_tags.assign(5, kTagBoundary);
  return m;
}

TEST(QualityTetSurfaceOps, CapRemovalOpensTheTwoLowerFacesWithinTheTolerance) {
  Mesh m = cap_on_an_edge(-0.05);
  ASSERT_EQ(non_positive(m), 0);
  ASSERT_TRUE(check_volume(m).valid());
  const double before = min_dihedral(m);
  TetImproveOptions o = none();
  o.project = onto_plane;
  o.surface_tolerance = 0.1;
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_EQ(s.caps_removed, 1);
  ASSERT_EQ(m.tets.size(), 2u);
  EXPECT_EQ(non_positive(m), 0);
  const VolumeCheck c = check_volume(m);
  EXPECT_TRUE(c.valid());
  EXPECT_TRUE(c.boundary.closed_manifold());
  EXPECT_GT(min_dihedral(m), before);
  // Tolerance under the cap's thickness (0.05 between a-b and c-d): refused.
  Mesh tight = cap_on_an_edge(-0.05);
  o.surface_tolerance = 0.01;
  EXPECT_EQ(improve_tets(tight, o).caps_removed, 0);
  EXPECT_EQ(tight.tets.size(), 3u);
  // Off by default.
  Mesh off = cap_on_an_edge(-0.05);
  TetImproveOptions d = none();
  d.project = onto_plane;
  EXPECT_EQ(improve_tets(off, d).caps_removed, 0);
  EXPECT_EQ(off.tets.size(), 3u);
}

// A flat corner d (id 3) lifted `lift` above the triangle a-b-c (z = 0) of the tet (a, b, c, e)
// below it: the tet (a, b, c, d) has three boundary faces and d is in no other tet.
Mesh corner_on_a_face(double lift) {
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, 0.9, 0), Vec3(0.5, 0.3, lift),
              Vec3(0.5, 0.3, -0.8)};
  add_positive(m, 0, 1, 2, 3);
  add_positive(m, 0, 1, 2, 4);
  m.point_tags.assign(5, kTagBoundary);
  return m;
}

TEST(QualityTetSurfaceOps, CornerRemovalTakesAFlatTetWithThreeBoundaryFacesAndItsApex) {
  Mesh m = corner_on_a_face(0.05);
  ASSERT_EQ(non_positive(m), 0);
  const VolumeCheck c0 = check_volume(m);
  ASSERT_TRUE(c0.valid());
  ASSERT_EQ(c0.tets_by_boundary_faces[3], 2);
  const double before = min_dihedral(m);
  ASSERT_LT(before, 10.0);
  TetImproveOptions o = none();
  o.project = onto_plane;
  o.surface_tolerance = 0.1;
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_EQ(s.corners_removed, 1);
  EXPECT_EQ(s.caps_removed, 0);
  ASSERT_EQ(m.tets.size(), 1u);
  ASSERT_EQ(m.points.size(), 4u);  // the apex is gone, the ids compacted
  EXPECT_EQ(s.point_map, (std::vector<std::int32_t>{0, 1, 2, -1, 3}));
  EXPECT_EQ(m.points[3], Vec3(0.5, 0.3, -0.8));
  EXPECT_EQ(non_positive(m), 0);
  const VolumeCheck c = check_volume(m);
  EXPECT_TRUE(c.valid());
  EXPECT_TRUE(c.boundary.closed_manifold());
  EXPECT_EQ(c.boundary.components, c0.boundary.components);
  EXPECT_EQ(c.boundary.euler_characteristic, c0.boundary.euler_characteristic);
  EXPECT_GT(min_dihedral(m), before);
  // The apex farther from a-b-c than the tolerance: refused.
  Mesh high = corner_on_a_face(0.05);
  o.surface_tolerance = 0.04;
  EXPECT_EQ(improve_tets(high, o).corners_removed, 0);
  EXPECT_EQ(high.tets.size(), 2u);
  // The apex beyond the edge b-c, barely above the plane: its face on b-c faces down, so the
  // surface would fold there; refused within a tolerance above its distance (0.28; under e's
  // 0.8, so that the tet below stays too).
  Mesh fold = corner_on_a_face(0.02);
  fold.points[3] = Vec3(1.1, 0.4, 0.02);
  ASSERT_EQ(non_positive(fold), 0);
  o.surface_tolerance = 0.5;
  EXPECT_EQ(improve_tets(fold, o).corners_removed, 0);
  EXPECT_EQ(fold.tets.size(), 2u);
  // Off by default.
  Mesh off = corner_on_a_face(0.05);
  TetImproveOptions d = none();
  d.project = onto_plane;
  EXPECT_EQ(improve_tets(off, d).corners_removed, 0);
  EXPECT_EQ(off.tets.size(), 2u);
}

TEST(QualityTetSurfaceOps, NewTetsFlatOnTheSurfaceAreRefused) {
  // The corner tet with an interior vertex u near corner 0: contracting u into 0 leaves the
  // corner tet alone, four boundary vertices. Allowed when its minimum dihedral angle reaches
  // min_flat_dihedral, refused when it does not.
  Mesh m;
  m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(0.03, 0.03, 0.03)};
  for (const auto& f : kTetFaces) add_positive(m, f[0], f[1], f[2], 4);
  Mesh corner;
  corner.points = {m.points[0], m.points[1], m.points[2], m.points[3]};
  add_positive(corner, 0, 1, 2, 3);
  const double flat = min_dihedral(corner);
  TetImproveOptions o = none();
  o.contraction = true;
  o.min_flat_dihedral = flat - 0.5;
  Mesh allowed = m;
  EXPECT_EQ(improve_tets(allowed, o).contractions, 1);
  EXPECT_EQ(allowed.tets.size(), 1u);
  o.min_flat_dihedral = flat + 0.5;
  Mesh refused = m;
  EXPECT_EQ(improve_tets(refused, o).contractions, 0);
  EXPECT_EQ(refused.tets.size(), 4u);
}

TEST(QualityTetSurfaceOps, BoundaryEdgeContractionWithinTheTolerance) {
  // Vertex 4 on the base face, 0.014 from corner 0: a needle boundary triangle. Contracted into
  // a neighbour along the boundary edge when the tolerance allows it; the corner tet is left.
  TetImproveOptions o = none();
  o.contraction = true;
  o.project = onto_plane;
  o.surface_tolerance = 0.05;
  Mesh m = base_fan(Vec3(0.01, 0.01, 0));
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_EQ(s.contractions, 1);
  EXPECT_EQ(s.boundary_contractions, 1);
  ASSERT_EQ(m.tets.size(), 1u);
  ASSERT_EQ(m.points.size(), 4u);
  EXPECT_EQ(non_positive(m), 0);
  EXPECT_TRUE(check_volume(m).valid());
  // Either end is kept (0 or 4): the tet left is the corner tet, up to that 0.014 shift.
  ASSERT_EQ(s.point_map.size(), 5u);
  EXPECT_EQ((s.point_map[0] < 0) + (s.point_map[4] < 0), 1);
  for (size_t v = 1; v < 4; ++v) EXPECT_GE(s.point_map[v], 0) << v;
  EXPECT_GT(min_dihedral(m), 53.0);
  // The edge is longer than the tolerance: refused.
  o.surface_tolerance = 0.01;
  Mesh tight = base_fan(Vec3(0.01, 0.01, 0));
  EXPECT_EQ(improve_tets(tight, o).contractions, 0);
  EXPECT_EQ(tight.tets.size(), 3u);
  // Vertex 4 off the plane (the fan is not flat): the contraction would turn the boundary
  // triangles that change by more than max_normal_turn (2.5 degrees into 1-2, 0.8 into the
  // side faces).
  o.surface_tolerance = 0.05;
  o.max_normal_turn = 0.5;
  Mesh bent = base_fan(Vec3(0.01, 0.01, -0.03));
  ASSERT_EQ(non_positive(bent), 0);
  EXPECT_EQ(improve_tets(bent, o).contractions, 0);
  EXPECT_EQ(bent.tets.size(), 3u);
}

}  // namespace
}  // namespace octomesh
