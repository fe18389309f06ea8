// The cavity operator and its instances on small meshes built to be accepted or refused.
#include <gtest/gtest.h>

#include <cmath>

#include "quality/adapt/adapt.h"
#include "quality/adapt/adapt_mesh.h"
#include "quality/adapt/cavity.h"
#include "quality/metrics.h"
#include "quality/validate.h"

namespace octomesh {
namespace {

AdaptMesh unit_metric_mesh(const Mesh& m) {
  return make_adapt_mesh(m, MetricField(m.points.size(), Mat3::Identity()), 30.0);
}

// Validity of the current AdaptMesh: conforming, no inverted tet (exact), closed boundary, and the
// boundary map equal to the faces in one tet.
void expect_valid(const AdaptMesh& am, double volume) {
  Mesh m = to_mesh(am, nullptr, false);
  const VolumeCheck vc = check_volume(m);
  EXPECT_EQ(vc.inverted, 0);
  EXPECT_TRUE(vc.valid());
  EXPECT_NEAR(vc.total_volume, volume, 1e-12);
  EXPECT_EQ(static_cast<std::int64_t>(am.boundary_patch.size()), vc.boundary_faces);
}

std::int32_t vertex_at(const AdaptMesh& am, const Vec3& p) {
  for (size_t i = 0; i < am.points.size(); ++i) {
    if (am.vertex_alive[i] && (am.points[i] - p).norm() < 1e-12) return static_cast<int>(i);
  }
  return -1;
}

TEST(AdaptCavity, BuildClassifiesTheCube) {
  const AdaptMesh am = unit_metric_mesh(cube_mesh(2));
  int corners = 0, ridges = 0, surface = 0, interior = 0;
  for (auto k : am.kind) {
    corners += k == VertexKind::kCorner;
    ridges += k == VertexKind::kRidge;
    surface += k == VertexKind::kSurface;
    interior += k == VertexKind::kInterior;
  }
  // 27 vertices: 8 corners, 12 edge midpoints, 6 face centres, 1 centre.
  EXPECT_EQ(corners, 8);
  EXPECT_EQ(ridges, 12);
  EXPECT_EQ(surface, 6);
  EXPECT_EQ(interior, 1);
  EXPECT_EQ(am.boundary_patch.size(), 6u * 8u);
  EXPECT_EQ(am.ridges.size(), 12u * 2u);
  std::vector<int> patches;
  for (const auto& kv : am.boundary_patch) patches.push_back(kv.second);
  std::sort(patches.begin(), patches.end());
  patches.erase(std::unique(patches.begin(), patches.end()), patches.end());
  EXPECT_EQ(patches.size(), 6u);
}

TEST(AdaptCavity, SplitInteriorEdge) {
  AdaptMesh am = unit_metric_mesh(cube_mesh(1));
  // The main diagonal 0-7 is in all 6 tets.
  ASSERT_EQ(edge_shell(am, 0, 7).size(), 6u);
  std::int32_t p = -1;
  ASSERT_EQ(split_edge(am, 0, 7, AcceptCriteria{}, &p), CavityStatus::kOk);
  EXPECT_EQ(p, 8);
  EXPECT_EQ(am.live_tets(), 12);
  EXPECT_EQ(am.kind[p], VertexKind::kInterior);
  EXPECT_NEAR((am.points[p] - Vec3(0.5, 0.5, 0.5)).norm(), 0, 1e-15);
  EXPECT_TRUE(edge_shell(am, 0, 7).empty());
  expect_valid(am, 1.0);
}

TEST(AdaptCavity, SplitRidgeEdgeKeepsTheRidge) {
  AdaptMesh am = unit_metric_mesh(cube_mesh(1));
  ASSERT_TRUE(am.ridges.count(edge_key(0, 1)));
  const size_t faces = am.boundary_patch.size();
  std::int32_t p = -1;
  ASSERT_EQ(split_edge(am, 0, 1, AcceptCriteria{}, &p), CavityStatus::kOk);
  EXPECT_EQ(am.kind[p], VertexKind::kRidge);
  EXPECT_FALSE(am.ridges.count(edge_key(0, 1)));
  EXPECT_TRUE(am.ridges.count(edge_key(0, p)));
  EXPECT_TRUE(am.ridges.count(edge_key(p, 1)));
  EXPECT_EQ(am.ridges.size(), 13u);
  EXPECT_EQ(am.boundary_patch.size(), faces + 2);
  expect_valid(am, 1.0);
}

TEST(AdaptCavity, SplitFaceDiagonalStaysOnTheFace) {
  AdaptMesh am = unit_metric_mesh(cube_mesh(1));
  // 0 = (0,0,0), 3 = (1,1,0): the diagonal of the face z = 0.
  ASSERT_FALSE(am.ridges.count(edge_key(0, 3)));
  ASSERT_TRUE(is_boundary_edge(am, 0, 3));
  std::int32_t p = -1;
  ASSERT_EQ(split_edge(am, 0, 3, AcceptCriteria{}, &p), CavityStatus::kOk);
  EXPECT_EQ(am.kind[p], VertexKind::kSurface);
  EXPECT_EQ(am.points[p].z(), 0.0);
  EXPECT_EQ(vertex_patches(am, p).size(), 1u);
  expect_valid(am, 1.0);
}

// Two tets sharing the face (v0, v1, v2) with apexes above and below.
Mesh bipyramid(double r, double h) {
  Mesh m;
  for (int i = 0; i < 3; ++i) {
    const double t = 2 * M_PI * i / 3;
    m.points.emplace_back(r * std::cos(t), r * std::sin(t), 0);
  }
  m.points.emplace_back(0, 0, h);
  m.points.emplace_back(0, 0, -h);
  m.tets.add({0, 1, 2, 3});
  m.tets.add({0, 2, 1, 4});
  return m;
}

TEST(AdaptCavity, InvertingCollapseIsRefusedAndChangesNothing) {
  // Collapsing the top apex 3 of a bipyramid onto the bottom apex 4 would turn the top tet over.
  AdaptMesh am = unit_metric_mesh(bipyramid(1.0, 0.5));
  const auto tets = am.tets;
  const auto boundary = am.boundary_patch;
  CavityRequest req;
  req.tets = {0};
  req.point = 4;
  req.position = am.points[4];
  req.removed_vertices = {3};
  req.max_corrections = 0;
  CavityPlan plan;
  EXPECT_EQ(plan_cavity(am, req, &plan), CavityStatus::kInvisible);
  // With correction the cavity grows across the offending face to both tets, and then nothing is
  // left to reconnect: still refused.
  req.max_corrections = 4;
  EXPECT_NE(plan_cavity(am, req, &plan), CavityStatus::kOk);
  EXPECT_EQ(am.tets, tets);
  EXPECT_EQ(am.boundary_patch, boundary);

  // The Kuhn cube of 2^3 cells: the star of the centre is convex, so re-inserting any neighbour
  // into it is valid; constraints refuse what would move the boundary.
  AdaptMesh cube = unit_metric_mesh(cube_mesh(2));
  const std::int32_t centre = vertex_at(cube, Vec3(0.5, 0.5, 0.5));
  const std::int32_t corner = vertex_at(cube, Vec3(0, 0, 0));
  const std::int32_t face_centre = vertex_at(cube, Vec3(0.5, 0.5, 0));
  const std::int32_t ridge_mid = vertex_at(cube, Vec3(0.5, 0, 0));
  const auto cube_tets = cube.tets;
  EXPECT_EQ(collapse_edge(cube, corner, centre, AcceptCriteria{}), CavityStatus::kFeature);
  EXPECT_EQ(collapse_edge(cube, face_centre, centre, AcceptCriteria{}), CavityStatus::kFeature);
  EXPECT_EQ(collapse_edge(cube, ridge_mid, face_centre, AcceptCriteria{}), CavityStatus::kFeature);
  // A collapse asked to keep every new edge shorter than 0.5 is refused on the criteria.
  AcceptCriteria short_edges;
  short_edges.max_edge = 0.5;
  EXPECT_EQ(collapse_edge(cube, centre, corner, short_edges), CavityStatus::kQuality);
  EXPECT_EQ(cube.tets, cube_tets);
  // Accepted: the centre onto the corner (its 48 - 6 tets remain... the 6 tets of edge
  // centre-corner go), and the face centre onto the corner (its face fan is re-made from the
  // corner, which stays in the plane z = 0).
  ASSERT_EQ(collapse_edge(cube, centre, corner, AcceptCriteria{}), CavityStatus::kOk);
  EXPECT_EQ(cube.live_tets(), 48 - 6);
  expect_valid(cube, 1.0);
  ASSERT_EQ(collapse_edge(cube, face_centre, corner, AcceptCriteria{}), CavityStatus::kOk);
  expect_valid(cube, 1.0);
  for (const auto& [key, patch] : cube.boundary_patch) {
    // Every boundary face still lies in one face plane of the cube.
    int on_plane = 0;
    for (int axis = 0; axis < 3; ++axis) {
      for (double c : {0.0, 1.0}) {
        bool all = true;
        for (auto v : key) all = all && cube.points[v][axis] == c;
        on_plane += all;
      }
    }
    EXPECT_EQ(on_plane, 1);
  }
}

TEST(AdaptCavity, SplitThenCollapseRestoresTheMesh) {
  AdaptMesh am = unit_metric_mesh(cube_mesh(2));
  const std::int32_t a = vertex_at(am, Vec3(0.5, 0.5, 0.5));
  const std::int32_t b = vertex_at(am, Vec3(1, 1, 1));
  std::int32_t p = -1;
  ASSERT_EQ(split_edge(am, a, b, AcceptCriteria{}, &p), CavityStatus::kOk);
  EXPECT_EQ(am.live_tets(), 48 + 6);
  expect_valid(am, 1.0);
  // The new interior point collapses back onto a: the original 48 tets.
  ASSERT_EQ(collapse_edge(am, p, a, AcceptCriteria{}), CavityStatus::kOk);
  EXPECT_EQ(am.live_tets(), 48);
  EXPECT_FALSE(am.vertex_alive[p]);
  expect_valid(am, 1.0);
  // A ridge midpoint collapses along its ridge (the ridge 0-2 of the x axis comes back).
  const std::int32_t r = vertex_at(am, Vec3(0.5, 0, 0));
  const std::int32_t c0 = vertex_at(am, Vec3(0, 0, 0));
  const std::int32_t c1 = vertex_at(am, Vec3(1, 0, 0));
  EXPECT_EQ(am.kind[r], VertexKind::kRidge);
  // Not across the face onto the face centre:
  EXPECT_EQ(collapse_edge(am, r, vertex_at(am, Vec3(0.5, 0.5, 0)), AcceptCriteria{}),
            CavityStatus::kFeature);
  const CavityStatus s = collapse_edge(am, r, c0, AcceptCriteria{});
  if (s == CavityStatus::kOk) {
    EXPECT_TRUE(am.ridges.count(edge_key(c0, c1)));
    EXPECT_FALSE(am.ridges.count(edge_key(c0, r)));
  } else {
    // Refused only because a rim of the face fan is collinear (the face centre is on a diagonal).
    EXPECT_TRUE(s == CavityStatus::kInvisible || s == CavityStatus::kSurface) << to_string(s);
  }
  expect_valid(am, 1.0);
}

TEST(AdaptCavity, MoveInsideTheBallOnlyAndOnTheSurface) {
  AdaptMesh am = unit_metric_mesh(cube_mesh(2));
  const std::int32_t c = vertex_at(am, Vec3(0.5, 0.5, 0.5));
  const auto tets = am.tets;
  // Outside the cube (its star is the convex region around it, so inside it would be valid).
  EXPECT_EQ(move_vertex(am, c, Vec3(0.5, 0.5, 1.2), Mat3::Identity(), AcceptCriteria{}),
            CavityStatus::kInvisible);
  EXPECT_EQ(am.tets, tets);
  EXPECT_EQ(am.points[c], Vec3(0.5, 0.5, 0.5));
  ASSERT_EQ(move_vertex(am, c, Vec3(0.55, 0.45, 0.52), Mat3::Identity(), AcceptCriteria{}),
            CavityStatus::kOk);
  EXPECT_EQ(am.points[c], Vec3(0.55, 0.45, 0.52));
  expect_valid(am, 1.0);
  // A face centre may slide in its face but not leave it.
  const std::int32_t f = vertex_at(am, Vec3(0.5, 0.5, 0));
  EXPECT_EQ(move_vertex(am, f, Vec3(0.5, 0.5, 0.05), Mat3::Identity(), AcceptCriteria{}),
            CavityStatus::kSurface);
  EXPECT_EQ(move_vertex(am, f, Vec3(0.5, 0.5, -0.05), Mat3::Identity(), AcceptCriteria{}),
            CavityStatus::kSurface);
  ASSERT_EQ(move_vertex(am, f, Vec3(0.6, 0.4, 0), Mat3::Identity(), AcceptCriteria{}),
            CavityStatus::kOk);
  expect_valid(am, 1.0);
  // Ridges and corners do not move.
  EXPECT_EQ(move_vertex(am, vertex_at(am, Vec3(0.5, 0, 0)), Vec3(0.6, 0, 0), Mat3::Identity(),
                        AcceptCriteria{}),
            CavityStatus::kFeature);
}

TEST(AdaptCavity, FaceSwapTwoToThreeAndBack) {
  // Flat bipyramid: the 2 tets are poor, the 3 around the axis are better.
  const Mesh m = bipyramid(1.0, 0.25);
  AdaptMesh am = unit_metric_mesh(m);
  const double old_q = std::min(tet_quality(am, am.tets[0]), tet_quality(am, am.tets[1]));
  double new_q = 1;
  for (int i = 0; i < 3; ++i) {
    new_q = std::min(new_q, tet_quality(am, {i, (i + 1) % 3, 4, 3}));
  }
  ASSERT_GT(new_q, old_q);
  AcceptCriteria improve;
  improve.improve = true;
  // Face of tet 0 opposite vertex 3 is kTetFaces[0] = (0, 2, 1).
  ASSERT_EQ(swap_face(am, 0, 0, improve), CavityStatus::kOk);
  EXPECT_EQ(am.live_tets(), 3);
  EXPECT_EQ(edge_shell(am, 3, 4).size(), 3u);
  double q = 1;
  for (size_t t = 0; t < am.tets.size(); ++t) {
    if (am.tet_alive(static_cast<int>(t))) q = std::min(q, tet_quality(am, am.tets[t]));
  }
  EXPECT_NEAR(q, new_q, 1e-12);
  expect_valid(am, 2 * (std::sqrt(27.0) / 4) * 0.25 / 3);
  // The edge swap of the axis (3 tets -> 2, the fans of its ring) would lower the quality again.
  EXPECT_EQ(swap_edge(am, 3, 4, improve), CavityStatus::kQuality);
  EXPECT_EQ(am.live_tets(), 3);
}

TEST(AdaptCavity, EdgeSwapThreeToTwoInsideAMesh) {
  // A tall bipyramid split into 3 tets around its axis: the 3-2 swap gives the 2 better tets.
  Mesh m;
  for (int i = 0; i < 3; ++i) {
    const double t = 2 * M_PI * i / 3;
    m.points.emplace_back(std::cos(t), std::sin(t), 0);
  }
  m.points.emplace_back(0, 0, 1.2);
  m.points.emplace_back(0, 0, -1.2);
  for (int i = 0; i < 3; ++i) m.tets.add({i, (i + 1) % 3, 3, 4});
  // Make sure every tet is positive in this order.
  for (auto& t : m.tets.cells) {
    if (tet_volume(m.points[t[0]], m.points[t[1]], m.points[t[2]], m.points[t[3]]) < 0) {
      std::swap(t[0], t[1]);
    }
  }
  AdaptMesh am = unit_metric_mesh(m);
  AcceptCriteria improve;
  improve.improve = true;
  double three = 1, two = 1;
  for (int i = 0; i < 3; ++i) three = std::min(three, tet_quality(am, am.tets[i]));
  two = std::min(tet_quality(am, {0, 1, 2, 3}), tet_quality(am, {0, 2, 1, 4}));
  ASSERT_GT(two, three + 1e-3);
  // The axis 3-4 is an inner edge (its three faces are shared): the swap gives the two tets.
  ASSERT_EQ(swap_edge(am, 3, 4, improve), CavityStatus::kOk);
  EXPECT_EQ(am.live_tets(), 2);
  EXPECT_TRUE(edge_shell(am, 3, 4).empty());
  double q = 1;
  for (size_t t = 0; t < am.tets.size(); ++t) {
    if (am.tet_alive(static_cast<int>(t))) q = std::min(q, tet_quality(am, am.tets[t]));
  }
  EXPECT_NEAR(q, two, 1e-12);
  expect_valid(am, 2 * (std::sqrt(27.0) / 4) * 1.2 / 3);
}

}  // namespace
}  // namespace octomesh
