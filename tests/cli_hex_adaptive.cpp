// octomesh hex --adaptive: the report of an adaptive sphere says valid, has fewer hexes than
// the uniform mesh of the same grid, and lists the phase times (hexahedralize, pillow,
// smoothing, optimisation); bad --refinements values are one-line errors with exit code 2 and no
// file.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "tests/cli_reports.h"
#include "tests/cli_support.h"

namespace octomesh::testing {
namespace {

TEST(CliHexAdaptive, AdaptiveSphereIsValidWithFewerHexesAndPhaseTimes) {
  const std::string dir = scratch("hex_adaptive");
  const std::string base = "-q hex --implicit sphere:r=14 --resolution 40 --max-cell 1";
  const auto u = run_with_report(base, dir, "u", "vtu");
  const auto a = run_with_report(base + " --adaptive", dir, "a", "vtu");
  ASSERT_FALSE(u.empty() || a.empty());
  for (const auto* j : {&u, &a}) {
    EXPECT_TRUE((*j)["quality"]["valid"].get<bool>()) << (*j)["quality"]["problems"].dump();
    for (const char* phase : {"read", "hexahedralize", "pillow", "improve", "improve_setup",
                              "smoothing", "fitting", "optimisation", "compass_search", "quality",
                              "write"}) {
      ASSERT_TRUE((*j)["timings"].contains(phase)) << phase;
      EXPECT_GE((*j)["timings"][phase].get<double>(), 0.0) << phase;
    }
    EXPECT_LE((*j)["timings"]["smoothing"].get<double>() +
                  (*j)["timings"]["optimisation"].get<double>(),
              (*j)["timings"]["improve"].get<double>());
  }
  EXPECT_TRUE(a["parameters"]["adaptive"].get<bool>());
  EXPECT_EQ(a["parameters"]["refinements"].get<int>(), 3);
  const long long uniform = u["hexahedralize"]["hexes"].get<long long>();
  EXPECT_EQ(a["hexahedralize"]["uniform_hexes"].get<long long>(), uniform);
  EXPECT_LT(a["hexahedralize"]["hexes"].get<long long>(), uniform);
  EXPECT_GT(a["hexahedralize"]["transition_blocks"].get<long long>(), 0);
  EXPECT_EQ(a["hexahedralize"]["leaves_per_level"].size(), 4u);
}

TEST(CliHexAdaptive, OptimiseZeroSkipsOptimisationCompassAndFitting) {
  // --optimise 0 reaches the improver: no condition-number optimisation, no fitting sweep, no
  // compass rounds, no worst-first ascent (the fit options ask for 10 sweeps and 4 rounds).
  const std::string dir = scratch("hex_optimise0");
  const std::string base = "-q hex --implicit sphere:r=10 --resolution 32 --max-cell 1 --adaptive";
  const auto d = run_with_report(base, dir, "d", "vtu");
  const auto z = run_with_report(base + " --optimise 0", dir, "z", "vtu");
  ASSERT_FALSE(d.empty() || z.empty());
  EXPECT_EQ(d["improve"]["fit_iterations"].get<int>(), 10);
  EXPECT_EQ(d["improve"]["maximin_rounds"].get<int>(), 4);
  EXPECT_GT(d["improve"]["optimised_vertices"].get<long long>(), 0);
  EXPECT_EQ(z["parameters"]["optimisation_rounds"].get<int>(), 0);
  EXPECT_EQ(z["improve"]["fit_iterations"].get<int>(), 0);
  EXPECT_EQ(z["improve"]["maximin_rounds"].get<int>(), 0);
  EXPECT_EQ(z["improve"]["raise_below"].get<double>(), 0.0);
  EXPECT_EQ(z["improve"]["fit_sweeps"].get<long long>(), 0);
  EXPECT_EQ(z["improve"]["optimised_vertices"].get<long long>(), 0);
  EXPECT_TRUE(z["quality"]["valid"].get<bool>());
  EXPECT_EQ(z["counts"]["hexes"].get<long long>(), d["counts"]["hexes"].get<long long>());
}

TEST(CliHexAdaptive, BadRefinementsAreOneLineErrors) {
  const std::string dir = scratch("hex_bad_refinements");
  const std::string base = "-q hex --implicit sphere:r=8 --resolution 24 --adaptive -o " + dir + "/h.vtu";
  for (const char* bad : {" --refinements 6", " --refinements -1"}) {
    const RunResult r = run_octomesh(base + bad, dir);
    expect_one_line_error(r, "--refinements");
  }
  EXPECT_FALSE(exists(dir + "/h.vtu"));
}

}  // namespace
}  // namespace octomesh::testing
