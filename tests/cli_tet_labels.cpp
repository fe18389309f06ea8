// tet --labels end to end: multi-material tets with a material id per tet in every volume format,
// the report's per-label volumes (exact for a box of voxels), improvement with fixed interfaces
// that keeps them, the default improvement that slides the interfaces (volumes within 0.5 %), and
// the bad inputs: a label image with one label only, --labels with --iso, --fixed-interfaces
// without --labels.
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
  const RunResult r = run_octomesh("tet " + dir + "/l.nrrd --labels --fixed-interfaces -o " + dir +
                                       "/t.vtu --report " + dir + "/r.json",
                                   dir);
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
    const RunResult w = run_octomesh(
        "tet " + dir + "/l.nrrd --labels --fixed-interfaces --quiet -o " + dir + "/t" + ext, dir);
    ASSERT_EQ(w.code, 0) << w.err;
    const Mesh x = read_mesh(dir + "/t" + ext);
    EXPECT_EQ(x.tets.size(), m.tets.size());
    EXPECT_EQ(material_counts(x), counts);
  }
}

TEST(CliTetLabels, DefaultImprovementSlidesTheInterfaces) {
  // By default the interface and boundary vertices move along the label surface: some do, the
  // mesh stays valid, each label's volume stays within 0.5 % of the fixed-interface run's (which
  // is the tets' volume before improvement, the box's exact one for label 9), and the minimum
  // dihedral angle is no lower than with fixed interfaces unless both runs end with no tet under
  // the options' target (15 degrees, tetmesh/label_tets.h): improvement stops there, and here
  // both do (15.11 and 15.24 degrees).
  const std::string dir = scratch("tet_labels_moving");
  write_two_halves(dir + "/l.nrrd");
  const auto run = [&](const std::string& extra, const std::string& name) {
    const RunResult r =
        run_octomesh("tet " + dir + "/l.nrrd --labels --quiet " + extra + " -o " + dir + "/" +
                         name + ".vtu --report " + dir + "/" + name + ".json",
                     dir);
    EXPECT_EQ(r.code, 0) << r.err;
    return nlohmann::json::parse(slurp(dir + "/" + name + ".json"));
  };
  const auto moving = run("", "moving");
  const auto fixed = run("--fixed-interfaces", "fixed");
  EXPECT_TRUE(moving["parameters"]["move_interfaces"].get<bool>());
  EXPECT_FALSE(fixed["parameters"]["move_interfaces"].get<bool>());
  EXPECT_TRUE(moving["quality"]["valid"].get<bool>()) << moving["quality"]["problems"].dump();
  EXPECT_EQ(moving["quality"]["volume"]["inverted"].get<long long>(), 0);
  EXPECT_GT(moving["improve"]["boundary_moves"].get<long long>(), 0);
  EXPECT_EQ(fixed["improve"]["boundary_moves"].get<long long>(), 0);
  EXPECT_LE(moving["improve"]["bad_after"].get<long long>(),
            fixed["improve"]["bad_after"].get<long long>());
  EXPECT_GE(moving["improve"]["min_dihedral_after"].get<double>(),
            std::min(fixed["improve"]["min_dihedral_after"].get<double>(), 15.0));
  ASSERT_EQ(moving["labels"].size(), 3u);
  ASSERT_EQ(fixed["labels"].size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(moving["labels"][i]["label"], fixed["labels"][i]["label"]);
    const double v = moving["labels"][i]["volume_mm3"].get<double>();
    const double before = fixed["labels"][i]["volume_mm3"].get<double>();
    EXPECT_NEAR(v, before, 0.005 * before) << "label " << moving["labels"][i]["label"];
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
  const RunResult f =
      run_octomesh("tet " + dir + "/l.nrrd --iso 3 --fixed-interfaces -o " + dir + "/t.vtu", dir);
  expect_one_line_error(f, "--fixed-interfaces is for tet --labels only");
  EXPECT_FALSE(exists(dir + "/t.vtu"));
}

}  // namespace
}  // namespace octomesh::testing
