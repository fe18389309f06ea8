// octomesh surface --adaptive --quads: the all-quad adaptive surface of a sphere is valid
// (closed, oriented, genus 0, no self-intersection), has no triangle and fewer quads than the
// uniform quad surface, and reports its splits; --quad-tol and --max-cell without --adaptive
// --quads, or out of range, are one-line errors with exit code 2 and no file.
#include <gtest/gtest.h>

#include <filesystem>
#include <utility>
#include <nlohmann/json.hpp>

#include "tests/cli_reports.h"
#include "tests/cli_support.h"

namespace octomesh::testing {
namespace {

TEST(CliSurfaceQuads, AdaptiveSphereIsAllQuadsClosedAndSmaller) {
  const std::string dir = scratch("surface_quads");
  const std::string base = "-q surface --implicit sphere:r=14 --resolution 40 --quads";
  const auto u = run_with_report(base, dir, "u", "vtp");
  const auto a = run_with_report(base + " --adaptive", dir, "a", "vtp");
  ASSERT_FALSE(u.empty() || a.empty());
  EXPECT_TRUE(a["quality"]["valid"].get<bool>()) << a["quality"]["problems"].dump();
  const auto& s = a["quality"]["surface"];
  EXPECT_TRUE(s["closed_manifold"].get<bool>());
  EXPECT_TRUE(s["oriented"].get<bool>());
  EXPECT_EQ(s["genus"].get<int>(), 0);
  EXPECT_EQ(s["components"].get<int>(), 1);
  EXPECT_EQ(s["degenerate_faces"].get<int>(), 0);
  EXPECT_EQ(s["self_intersecting_pairs"].get<int>(), 0);
  EXPECT_EQ(a["counts"]["triangles"].get<long long>(), 0);
  const long long quads = a["counts"]["quads"].get<long long>();
  // Measured: 810 quads (90 coarse quads of 8-voxel cells, each split 3 x 3) against 5,712.
  EXPECT_LT(4 * quads, u["counts"]["quads"].get<long long>());
  const auto& q = a["adaptive_quads"];
  EXPECT_EQ(q["cell_voxels"].get<int>(), 8);
  EXPECT_EQ(q["refinement_levels"].get<int>(), 2);
  EXPECT_EQ(q["split_for_distance"].get<long long>(), q["coarse_quads"].get<long long>());
  EXPECT_EQ(q["leaves_per_level"][1].get<long long>(), quads);
  EXPECT_EQ(q["folded_quads"].get<long long>(), 0);
  EXPECT_EQ(q["pulled_points"].get<long long>(), 0);
  EXPECT_DOUBLE_EQ(a["parameters"]["quad_tol"].get<double>(), 0.25);
}

TEST(CliSurfaceQuads, QuadOptionsNeedAdaptiveQuads) {
  const std::string dir = scratch("surface_quads_bad");
  const std::string base = "-q surface --implicit sphere:r=10 --resolution 24 -o " + dir + "/x.vtp ";
  const std::pair<std::string, std::string> cases[] = {
      {"--quad-tol 0.5", "--quad-tol"},
      {"--quads --max-cell 4", "--max-cell"},
      {"--adaptive --max-cell 4", "--max-cell"},
      {"--adaptive --quads --quad-tol 0", "--quad-tol"},
      {"--adaptive --quads --max-cell 0", "--max-cell"}};
  for (const auto& [extra, what] : cases) {
    expect_one_line_error(run_octomesh(base + extra, dir), what);
    EXPECT_FALSE(std::filesystem::exists(dir + "/x.vtp")) << extra;
  }
}

// On the brain the sign test keeps the voxel level, so the projected quads fold at staircase
// corners (measured: 14,018 of 246,882): the command refuses that surface (exit 1, one line,
// nothing written) instead of writing an invalid one.
TEST(CliSurfaceQuads, FoldingAdaptiveQuadsOnTheBrainAreRefused) {
  const std::string dir = scratch("surface_quads_brain");
  const RunResult r = run_octomesh("-q surface " + std::string(OCTOMESH_MRICRON_DIR) +
                                       "/ch2bet.nii.gz --iso 60 --adaptive --quads -o " + dir +
                                       "/q.vtp",
                                   dir);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_TRUE(contains(r.err, "still fold after refinement")) << r.err;
  EXPECT_TRUE(contains(r.err, "use --quads")) << r.err;
  EXPECT_FALSE(exists(dir + "/q.vtp"));
}

}  // namespace
}  // namespace octomesh::testing
