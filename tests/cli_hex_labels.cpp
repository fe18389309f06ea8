// hex --labels end to end: a hex per labelled voxel with its label as material, conforming
// between labels, the report's per-label volumes (exact for boxes of voxels before any
// smoothing moves the boundary), phase times; --labels with --iso or --adaptive is refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>

#include "mesh/mesh_io.h"
#include "tests/cli_support.h"

namespace octomesh::testing {
namespace {

// 12^3 voxels of 1.5 x 1.5 x 2 mm: label 2 in x < 6, label 6 in x >= 6, inside a background
// border; a block of label 9 (2 x 3 x 3 voxels) inside label 2.
void write_labels(const std::string& path) {
  std::vector<std::uint8_t> v(12 * 12 * 12, 0);
  for (int k = 1; k < 11; ++k)
    for (int j = 1; j < 11; ++j)
      for (int i = 1; i < 11; ++i) {
        std::uint8_t l = i < 6 ? 2 : 6;
        if (i >= 2 && i <= 3 && j >= 3 && j <= 5 && k >= 3 && k <= 5) l = 9;
        v[static_cast<size_t>(i + 12 * (j + 12 * k))] = l;
      }
  write_nrrd<std::uint8_t>(path, "uint8", {12, 12, 12}, v, "spacings: 1.5 1.5 2\n");
}

TEST(CliHexLabels, MaterialsVolumesAndValidity) {
  const std::string dir = scratch("hex_labels");
  write_labels(dir + "/l.nrrd");
  const RunResult r = run_octomesh("-q hex " + dir + "/l.nrrd --labels --no-pillow --smooth 0 --optimise 0 -o " +
                                       dir + "/h.vtu --report " + dir + "/h.json",
                                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(dir + "/h.json"));
  EXPECT_TRUE(j["quality"]["valid"].get<bool>()) << j["quality"]["problems"].dump();
  EXPECT_EQ(j["counts"]["labels"].get<int>(), 3);
  EXPECT_EQ(j["counts"]["hexes"].get<long long>(), 1000);
  const std::map<int, double> voxels = {{2, (5 * 10 * 10 - 18) * 4.5}, {6, 5 * 10 * 10 * 4.5}, {9, 18 * 4.5}};
  for (const auto& e : j["labels"]) {
    const int l = e["label"].get<int>();
    EXPECT_NEAR(e["volume_mm3"].get<double>(), voxels.at(l), 1e-9) << l;
    EXPECT_NEAR(e["voxel_volume_mm3"].get<double>(), voxels.at(l), 1e-9) << l;
  }
  for (const char* phase : {"hexahedralize", "improve", "smoothing", "optimisation", "quality"})
    EXPECT_TRUE(j["timings"].contains(phase)) << phase;
  const Mesh m = read_mesh(dir + "/h.vtu");
  std::map<int, size_t> per;
  for (std::int32_t x : m.hexes.material) ++per[x];
  EXPECT_EQ(per[2], 482u);
  EXPECT_EQ(per[6], 500u);
  EXPECT_EQ(per[9], 18u);

  // Pillowed along the interfaces and smoothed: still valid, every label kept.
  const RunResult p = run_octomesh("-q hex " + dir + "/l.nrrd --labels=2,9 -o " + dir +
                                       "/p.vtu --report " + dir + "/p.json",
                                   dir);
  ASSERT_EQ(p.code, 0) << p.err;
  const auto pj = nlohmann::json::parse(slurp(dir + "/p.json"));
  EXPECT_TRUE(pj["quality"]["valid"].get<bool>()) << pj["quality"]["problems"].dump();
  EXPECT_TRUE(pj["pillow"]["along_interfaces"].get<bool>());
  EXPECT_GT(pj["pillow"]["interface_faces"].get<long long>(), 0);
  EXPECT_EQ(pj["counts"]["labels"].get<int>(), 2);
  EXPECT_TRUE(pj["timings"].contains("pillow"));
}

TEST(CliHexLabels, LabelsWithIsoOrAdaptiveAreRefused) {
  const std::string dir = scratch("hex_labels_bad");
  write_labels(dir + "/l.nrrd");
  for (const char* bad : {" --iso 1", " --adaptive", " --exterior"}) {
    const RunResult r =
        run_octomesh("-q hex " + dir + "/l.nrrd --labels -o " + dir + "/h.vtu" + bad, dir);
    expect_one_line_error(r, "--labels");
  }
  EXPECT_FALSE(exists(dir + "/h.vtu"));
}

}  // namespace
}  // namespace octomesh::testing
