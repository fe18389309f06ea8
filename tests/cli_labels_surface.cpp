// surface --labels end to end: the file keeps material / other_material, the report's per-region
// checks match the file, --labels=LIST selects labels, and a label the image lacks is an error
// that names the labels it holds; `--labels 9,6` (with a space) means --labels=9,6.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <set>

#include "mesh/mesh_io.h"
#include "tests/cli_support.h"
#include "tests/label_fixtures.h"

namespace octomesh::testing {
namespace {

TEST(CliLabelsSurface, TagsAndReport) {
  const std::string dir = scratch("labels_surface");
  write_two_halves(dir + "/l.nrrd");
  const RunResult r = run_octomesh("surface " + dir + "/l.nrrd --labels -o " + dir +
                                       "/s.vtp --report " + dir + "/r.json",
                                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const Mesh m = read_mesh(dir + "/s.vtp");
  ASSERT_EQ(m.tris.material.size(), m.tris.size());
  ASSERT_EQ(m.tris.other_material.size(), m.tris.size());
  std::set<std::pair<int, int>> pairs;
  for (size_t t = 0; t < m.tris.size(); ++t)
    pairs.emplace(m.tris.material[t], m.tris.other_material[t]);
  const std::set<std::pair<int, int>> expected = {{2, -1}, {6, -1}, {2, 6}, {2, 9}};
  EXPECT_EQ(pairs, expected);
  const auto j = nlohmann::json::parse(slurp(dir + "/r.json"));
  EXPECT_TRUE(j["valid"].get<bool>());
  EXPECT_EQ(j["counts"]["triangles"].get<size_t>(), m.tris.size());
  ASSERT_EQ(j["regions"].size(), 3u);
  for (const auto& region : j["regions"]) {
    EXPECT_TRUE(region["closed_manifold"].get<bool>());
    EXPECT_TRUE(region["oriented"].get<bool>());
    EXPECT_EQ(region["degenerate"].get<int>(), 0);
  }
  // Label 2 encloses label 9: two boundary spheres; labels 6 and 9: one each.
  EXPECT_EQ(j["regions"][0]["label"], 2);
  EXPECT_EQ(j["regions"][0]["euler_characteristic"], 4);
  EXPECT_EQ(j["regions"][1]["euler_characteristic"], 2);
  EXPECT_EQ(j["regions"][2]["euler_characteristic"], 2);
  // Label 9: 2 x 3 x 3 voxels of 1.5 x 1.5 x 2 mm, a box with exact chamfer volume.
  const double voxel = 1.5 * 1.5 * 2.0;
  const double box = 2.0 * 3.0 * 3.0 - 0.125 * 4.0 * (1 + 2 + 2) - 8.0 * 5.0 / 48.0;
  EXPECT_NEAR(j["regions"][2]["volume_mm3"].get<double>(), box * voxel, 1e-9);
  EXPECT_DOUBLE_EQ(j["regions"][2]["voxel_volume_mm3"].get<double>(), 18 * voxel);
}

TEST(CliLabelsSurface, SelectedLabels) {
  const std::string dir = scratch("labels_selected");
  write_two_halves(dir + "/l.nrrd");
  const RunResult r =
      run_octomesh("surface " + dir + "/l.nrrd --labels=9,6 -o " + dir + "/s.mesh --quiet", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const Mesh m = read_mesh(dir + "/s.mesh");
  ASSERT_FALSE(m.tris.empty());
  std::set<int> materials(m.tris.material.begin(), m.tris.material.end());
  EXPECT_EQ(materials, (std::set<int>{6, 9}));

  // The list may also follow --labels after a space, before or after the input.
  for (const std::string& args : {"surface " + dir + "/l.nrrd --labels 9,6 -o " + dir + "/t.mesh",
                                 "surface --labels 9,6 " + dir + "/l.nrrd -o " + dir + "/t.mesh"}) {
    const RunResult spaced = run_octomesh(args + " --quiet", dir);
    ASSERT_EQ(spaced.code, 0) << args << ": " << spaced.err;
    const Mesh t = read_mesh(dir + "/t.mesh");
    EXPECT_EQ(t.tris.size(), m.tris.size()) << args;
    EXPECT_EQ(std::set<int>(t.tris.material.begin(), t.tris.material.end()), materials) << args;
  }
}

TEST(CliLabelsSurface, MissingLabelNamesTheLabelsThatExist) {
  const std::string dir = scratch("labels_missing");
  write_two_halves(dir + "/l.nrrd");
  const RunResult r =
      run_octomesh("surface " + dir + "/l.nrrd --labels=2,7 -o " + dir + "/s.vtp", dir);
  expect_one_line_error(r, "label 7 does not exist");
  EXPECT_TRUE(contains(r.err, "its labels are 2 6 9")) << r.err;
  EXPECT_FALSE(exists(dir + "/s.vtp"));

  const RunResult bad =
      run_octomesh("surface " + dir + "/l.nrrd --labels=2,x -o " + dir + "/s.vtp", dir);
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_TRUE(contains(bad.err, "'x' is not an integer label")) << bad.err;
}

}  // namespace
}  // namespace octomesh::testing
