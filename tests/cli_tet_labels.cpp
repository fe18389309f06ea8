// tet --labels end to end: multi-material tets with a material id per tet in every volume format,
// the report's per-label volumes (exact for a box of voxels), improvement that keeps them, and
// the bad inputs: a label image with one label only, --labels with --iso.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "mesh/mesh_io.h"
#include "tests/cli_support.h"
#include "tests/label_fixtures.h"

namespace octomesh::testing {
namespace {

std::map<int, size_t> material_counts(const Mesh& m) {
  std::map<int, size_t> out;
  for (std::int32_t x : m.tets.material) ++out[x];
  return out;
}

TEST(CliTetLabels, MaterialsReportAndFormats) {
  const std::string dir = scratch("tet_labels");
  write_two_halves(dir + "/l.nrrd");
  const RunResult r = run_octomesh(
      "tet " + dir + "/l.nrrd --labels -o " + dir + "/t.vtu --report " + dir + "/r.json", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const Mesh m = read_mesh(dir + "/t.vtu");
  ASSERT_FALSE(m.tets.empty());
  ASSERT_EQ(m.tets.material.size(), m.tets.size());
  const std::map<int, size_t> counts = material_counts(m);
  EXPECT_EQ(counts.size(), 3u);
  EXPECT_TRUE(counts.count(2) && counts.count(6) && counts.count(9));
  const auto j = nlohmann::json::parse(slurp(dir + "/r.json"));
  EXPECT_TRUE(j["quality"]["valid"].get<bool>()) << j["quality"]["problems"].dump();
  EXPECT_EQ(j["quality"]["volume"]["inverted"].get<long long>(), 0);
  EXPECT_EQ(j["tetrahedralize"]["non_positive_tets"].get<long long>(), 0);
  EXPECT_EQ(j["counts"]["tets"].get<size_t>(), m.tets.size());
  EXPECT_GE(j["improve"]["min_dihedral_after"].get<double>(),
            j["improve"]["min_dihedral_before"].get<double>());
  // Label 9: a box of 2 x 3 x 3 voxels of 1.5 x 1.5 x 2 mm, cut at its edges and corners by the
  // one-vertex cells: the label surface's exact volume (tests/cli_labels_surface.cpp), kept by
  // the tets and by their improvement.
  const double voxel = 1.5 * 1.5 * 2.0;
  const double box = 2.0 * 3.0 * 3.0 - 0.125 * 4.0 * (1 + 2 + 2) - 8.0 * 5.0 / 48.0;
  ASSERT_EQ(j["labels"].size(), 3u);
  EXPECT_EQ(j["labels"][2]["label"], 9);
  EXPECT_NEAR(j["labels"][2]["volume_mm3"].get<double>(), box * voxel, 1e-9);
  EXPECT_DOUBLE_EQ(j["labels"][2]["voxel_volume_mm3"].get<double>(), 18 * voxel);
  // The same mesh, with its materials, in the other volume formats.
  for (const char* ext : {".msh", ".mesh", ".inp", ".exo"}) {
    SCOPED_TRACE(ext);
    const RunResult w = run_octomesh("tet " + dir + "/l.nrrd --labels --quiet -o " + dir + "/t" + ext, dir);
    ASSERT_EQ(w.code, 0) << w.err;
    const Mesh x = read_mesh(dir + "/t" + ext);
    EXPECT_EQ(x.tets.size(), m.tets.size());
    EXPECT_EQ(material_counts(x), counts);
  }
}

TEST(CliTetLabels, SelectedLabelsWithoutImprovement) {
  const std::string dir = scratch("tet_labels_selected");
  write_two_halves(dir + "/l.nrrd");
  const RunResult r = run_octomesh("tet " + dir + "/l.nrrd --labels=9,6 --no-improve -o " + dir +
                                       "/t.vtu --report " + dir + "/r.json --quiet",
                                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const Mesh m = read_mesh(dir + "/t.vtu");
  std::set<int> materials(m.tets.material.begin(), m.tets.material.end());
  EXPECT_EQ(materials, (std::set<int>{6, 9}));
  const auto j = nlohmann::json::parse(slurp(dir + "/r.json"));
  EXPECT_FALSE(j.contains("improve"));
  EXPECT_TRUE(j["quality"]["valid"].get<bool>());
}

TEST(CliTetLabels, OneLabelOnlyIsAnInputError) {
  const std::string dir = scratch("tet_labels_one");
  std::vector<std::uint8_t> v(216, 0);
  for (int k = 1; k < 5; ++k)
    for (int j = 1; j < 5; ++j)
      for (int i = 1; i < 5; ++i) v[static_cast<size_t>(i + 6 * (j + 6 * k))] = 4;
  write_nrrd<std::uint8_t>(dir + "/one.nrrd", "uint8", {6, 6, 6}, v);
  const RunResult r = run_octomesh("tet " + dir + "/one.nrrd --labels -o " + dir + "/t.vtu", dir);
  expect_one_line_error(r, "one label only");
  EXPECT_FALSE(exists(dir + "/t.vtu"));
  // Only background: an error too.
  std::vector<std::uint8_t> zero(216, 0);
  write_nrrd<std::uint8_t>(dir + "/zero.nrrd", "uint8", {6, 6, 6}, zero);
  const RunResult z = run_octomesh("tet " + dir + "/zero.nrrd --labels -o " + dir + "/t.vtu", dir);
  EXPECT_EQ(z.code, 2) << z.err;
  EXPECT_FALSE(exists(dir + "/t.vtu"));
}

TEST(CliTetLabels, LabelsWithIsoIsAnInputError) {
  const std::string dir = scratch("tet_labels_iso");
  write_two_halves(dir + "/l.nrrd");
  const RunResult r =
      run_octomesh("tet " + dir + "/l.nrrd --labels --iso 3 -o " + dir + "/t.vtu", dir);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "tet --labels takes neither")) << r.err;
  const RunResult m =
      run_octomesh("tet " + dir + "/l.nrrd --labels=2,7 -o " + dir + "/t.vtu", dir);
  EXPECT_EQ(m.code, 2) << m.err;
  EXPECT_TRUE(contains(m.err, "its labels are 2 6 9")) << m.err;
}

}  // namespace
}  // namespace octomesh::testing
