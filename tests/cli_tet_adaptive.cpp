// octomesh tet --adaptive: the report of the adaptive sphere says valid (no inverted tet,
// conforming) before and after improvement; --max-size bounds the inside leaves, and its bad
// values are one-line errors with exit code 2 and no file.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "tests/cli_support.h"

namespace octomesh::testing {
namespace {

TEST(CliTetAdaptive, AdaptiveSphereWithMaxSizeIsValidAfterImprovement) {
  const std::string dir = scratch("tet_adaptive");
  const std::string base = "-q tet --implicit sphere:r=12 --resolution 32 --adaptive --error-tol 0.2";
  ASSERT_EQ(run_octomesh(base + " --no-improve -o " + dir + "/a.vtu --report " + dir + "/a.json", dir)
                .code,
            0);
  const RunResult r = run_octomesh(
      base + " --max-size 3 -o " + dir + "/m.vtu --report " + dir + "/m.json", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto a = nlohmann::json::parse(slurp(dir + "/a.json"));
  const auto m = nlohmann::json::parse(slurp(dir + "/m.json"));
  for (const auto* j : {&a, &m}) {
    EXPECT_TRUE((*j)["quality"]["valid"].get<bool>()) << (*j)["quality"]["problems"].dump();
    EXPECT_EQ((*j)["quality"]["volume"]["inverted"].get<long long>(), 0);
    EXPECT_EQ((*j)["tetrahedralize"]["non_positive_tets"].get<long long>(), 0);
    EXPECT_TRUE((*j)["quality"]["volume"]["conforming"].get<bool>());
  }
  EXPECT_DOUBLE_EQ(m["parameters"]["max_size"].get<double>(), 3.0);
  EXPECT_GT(a["tetrahedralize"]["largest_inside_leaf"].get<double>(), 3.0);
  EXPECT_LE(m["tetrahedralize"]["largest_inside_leaf"].get<double>(), 3.0);
  EXPECT_GT(m["tetrahedralize"]["tets"].get<long long>(), a["tetrahedralize"]["tets"].get<long long>());
  EXPECT_GE(m["improve"]["min_dihedral_after"].get<double>(),
            m["improve"]["min_dihedral_before"].get<double>());
}

TEST(CliTetAdaptive, BadMaxSizesAreOneLineErrors) {
  const std::string dir = scratch("tet_bad_max_size");
  const std::string base = "-q tet --implicit sphere:r=12 --resolution 32 --adaptive -o " + dir + "/t.vtu";
  expect_one_line_error(run_octomesh(base + " --max-size 0", dir), "--max-size: need a positive size");
  expect_one_line_error(run_octomesh(base + " --max-size -2", dir), "--max-size: need a positive size");
  expect_one_line_error(run_octomesh(base + " --max-size nan", dir), "--max-size");
  expect_one_line_error(run_octomesh(base + " --max-size 0.1", dir), "smaller than a voxel");
  expect_one_line_error(run_octomesh(base + " --max-size 1 --max-level 2", dir), "beyond --max-level");
  EXPECT_FALSE(exists(dir + "/t.vtu"));
}

}  // namespace
}  // namespace octomesh::testing
