// The quality report: validity decisions, problems, JSON fields and text on meshes with known
// exact answers (Kuhn 2^3 grid, 3^3 hex grid, an open surface, an empty mesh).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "quality/report.h"
#include "tests/test_meshes.h"

namespace octomesh {
namespace {

using test_meshes::kuhn_grid;
using test_meshes::hex_grid;



TEST(QualityReport, KuhnGridIsValidWithExactJson) {
  const QualityReport r = compute_quality_report(kuhn_grid(2));
  EXPECT_TRUE(r.valid);
  EXPECT_TRUE(r.problems.empty());
  EXPECT_EQ(r.tets, 48);
  const nlohmann::json j = nlohmann::json::parse(to_json(r).dump());
  EXPECT_EQ(j["cells"]["tetrahedra"].get<int>(), 48);
  EXPECT_EQ(j["volume"]["boundary_faces"].get<int>(), 48);  // 12 n^2
  EXPECT_EQ(j["volume"]["hanging_nodes"].get<int>(), 0);
  EXPECT_TRUE(j["volume"]["valid"].get<bool>());
  EXPECT_EQ(j["volume"]["boundary"]["genus"].get<int>(), 0);
  EXPECT_NEAR(j["volume"]["total_volume"].get<double>(), 8.0, 1e-13);
  // Every Kuhn tet has minimum dihedral 45 degrees: all 48 in the bin [45, 50).
  const auto& counts = j["tet_min_dihedral_histogram"]["counts"];
  ASSERT_EQ(counts.size(), 36u);
  EXPECT_EQ(counts[9].get<int>(), 48);
  EXPECT_NEAR(j["metrics"]["tetrahedron"]["min_dihedral"]["min"].get<double>(), 45.0, 1e-10);
  EXPECT_NEAR(j["metrics"]["tetrahedron"]["volume"]["mean"].get<double>(), 1.0 / 6.0, 1e-14);
  EXPECT_FALSE(j.contains("surface"));
  EXPECT_FALSE(j.contains("hexes_with_2plus_boundary_faces"));
  EXPECT_FALSE(j["metrics"].contains("hexahedron"));

  const std::string text = to_text(r);
  EXPECT_NE(text.find("valid: yes"), std::string::npos);
  EXPECT_NE(text.find("minimum dihedral angle"), std::string::npos);
  EXPECT_NE(text.find("conforming"), std::string::npos);
  EXPECT_EQ(text.find("problem:"), std::string::npos);
}

TEST(QualityReport, HexGridCountsHexesWithTwoOrMoreBoundaryFaces) {
  // 3^3 grid: 8 corner hexes (3 boundary faces), 12 edge hexes (2), 6 face hexes (1), 1 inside.
  const QualityReport r = compute_quality_report(hex_grid(3));
  EXPECT_TRUE(r.valid);
  EXPECT_EQ(r.hexes_with_2plus_boundary_faces, 20);
  EXPECT_EQ(r.volume.hexes_by_boundary_faces[0], 1);
  EXPECT_EQ(r.volume.hexes_by_boundary_faces[1], 6);
  EXPECT_EQ(r.volume.hexes_by_boundary_faces[2], 12);
  EXPECT_EQ(r.volume.hexes_by_boundary_faces[3], 8);
  const nlohmann::json j = to_json(r);
  EXPECT_EQ(j["hexes_with_2plus_boundary_faces"].get<int>(), 20);
  EXPECT_NEAR(j["metrics"]["hexahedron"]["scaled_jacobian"]["min"].get<double>(), 1.0, 1e-14);
  EXPECT_EQ(j["metrics"]["hexahedron"]["scaled_jacobian"]["histogram"]["counts"][19].get<int>(),
            27);
  EXPECT_NE(to_text(r).find("hexahedra with 2 or more boundary faces: 20"), std::string::npos);
}

TEST(QualityReport, OpenSurfaceAndInvertedCellAreProblems) {
  Mesh open;
  open.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  open.tris.add({0, 2, 1});
  open.tris.add({0, 1, 3});
  open.tris.add({1, 2, 3});
  QualityReport r = compute_quality_report(open);
  EXPECT_FALSE(r.valid);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0], "3 boundary (open) edges");
  EXPECT_NE(to_text(r).find("problem: 3 boundary (open) edges"), std::string::npos);
  EXPECT_EQ(to_json(r)["surface"]["boundary_edges"].get<int>(), 3);

  Mesh inverted = kuhn_grid(1);
  std::swap(inverted.tets.cells[4][1], inverted.tets.cells[4][2]);
  r = compute_quality_report(inverted);
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.volume.inverted, 1);
  ASSERT_GE(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].rfind("1 inverted cells", 0), 0u);

  r = compute_quality_report(Mesh{});
  EXPECT_FALSE(r.valid);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0], "the mesh has no cells");
}

// The closed tetrahedron surface, outward; then inside out; then with a fold that crosses it.
TEST(QualityReport, InsideOutAndSelfIntersectingSurfacesAreNotValid) {
  Mesh tet;
  tet.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  tet.tris.add({0, 2, 1});
  tet.tris.add({0, 1, 3});
  tet.tris.add({1, 2, 3});
  tet.tris.add({0, 3, 2});
  QualityReport r = compute_quality_report(tet);
  EXPECT_TRUE(r.valid);
  EXPECT_EQ(r.self_intersecting_pairs, 0);
  EXPECT_EQ(to_json(r)["surface"]["self_intersecting_pairs"].get<int>(), 0);

  Mesh inside_out = tet;
  for (auto& t : inside_out.tris.cells) std::swap(t[1], t[2]);
  r = compute_quality_report(inside_out);
  EXPECT_FALSE(r.valid);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0], "inside out: the closed surface encloses a non-positive volume");

  // A second, separate closed tetrahedron surface pushed through the first one's face.
  Mesh crossing = tet;
  const std::int32_t o = 4;
  for (const Vec3& p : tet.points) crossing.points.push_back(p + Vec3(0.2, 0.2, -0.5));
  for (auto t : tet.tris.cells) crossing.tris.add({t[0] + o, t[1] + o, t[2] + o});
  r = compute_quality_report(crossing);
  EXPECT_FALSE(r.valid);
  EXPECT_GT(r.self_intersecting_pairs, 0);
  EXPECT_NE(to_text(r).find("self-intersecting face pairs"), std::string::npos);
}

}  // namespace
}  // namespace octomesh
