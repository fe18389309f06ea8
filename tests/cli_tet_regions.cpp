// octomesh tet --interval / --exterior: the report says valid, and the bad inputs of the tet issue
// (an empty region, LO >= HI, two regions at once) are one-line errors with exit code 2 and no file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "tests/cli_support.h"

namespace octomesh::testing {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(CliTetRegions, IntervalShellReportIsValidWithTheShellVolume) {
  const std::string dir = scratch("tet_interval");
  // sphere:r=12 has the field 12 - |x|: the interval [0, 6] is the shell 6 <= |x| <= 12.
  const RunResult r = run_octomesh("-q tet --implicit sphere:r=12 --resolution 40 --interval 0 6 "
                                   "--no-improve -o " + dir + "/shell.vtu --report " + dir +
                                       "/shell.json",
                                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(dir + "/shell.json"));
  EXPECT_EQ(j["parameters"]["region"], "interval");
  EXPECT_TRUE(j["quality"]["valid"].get<bool>()) << j["quality"]["problems"].dump();
  EXPECT_EQ(j["quality"]["volume"]["inverted"].get<long long>(), 0);
  EXPECT_EQ(j["quality"]["volume"]["boundary"]["components"].get<long long>(), 2);
  const double exact = 4.0 / 3.0 * kPi * (12.0 * 12.0 * 12.0 - 6.0 * 6.0 * 6.0);
  EXPECT_NEAR(j["quality"]["volume"]["total_volume"].get<double>(), exact, 0.02 * exact);
  EXPECT_TRUE(exists(dir + "/shell.vtu"));
}

TEST(CliTetRegions, ExteriorReportIsValid) {
  const std::string dir = scratch("tet_exterior");
  const RunResult r = run_octomesh("-q tet --implicit sphere:r=10 --resolution 24 --exterior "
                                   "--no-improve -o " + dir + "/ext.vtu --report " + dir +
                                       "/ext.json",
                                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(dir + "/ext.json"));
  EXPECT_EQ(j["parameters"]["region"], "exterior");
  EXPECT_TRUE(j["quality"]["valid"].get<bool>()) << j["quality"]["problems"].dump();
  EXPECT_EQ(j["quality"]["volume"]["boundary"]["components"].get<long long>(), 2);
}

TEST(CliTetRegions, BadIntervalsAndEmptyRegionsAreOneLineErrors) {
  const std::string dir = scratch("tet_bad_regions");
  const std::string out = " -o " + dir + "/t.vtu";
  expect_one_line_error(
      run_octomesh("-q tet --implicit sphere:r=10 --resolution 16 --interval 5 5" + out, dir),
      "LO < HI");
  expect_one_line_error(
      run_octomesh("-q tet --implicit sphere:r=10 --resolution 16 --interval 6 2" + out, dir),
      "LO < HI");
  expect_one_line_error(
      run_octomesh("-q tet --implicit sphere:r=10 --resolution 16 --interval 50 60" + out, dir),
      "empty");
  expect_one_line_error(
      run_octomesh("-q tet --implicit sphere:r=10 --resolution 16 --iso 100" + out, dir), "empty");
  expect_one_line_error(
      run_octomesh("-q tet --implicit sphere:r=10 --resolution 16 --exterior --iso -1000" + out,
                   dir),
      "empty");
  expect_one_line_error(
      run_octomesh("-q tet --implicit sphere:r=10 --resolution 16 --exterior --interval 0 5" + out,
                   dir),
      "choose one region");
  EXPECT_FALSE(exists(dir + "/t.vtu"));
}

}  // namespace
}  // namespace octomesh::testing
