// Every bad input of the tracker's foundation issue: one clear line on stderr, exit code 2,
// and no output file left behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "tests/cli_support.h"

namespace octomesh::testing {
namespace {

const std::string kBrain = std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz";

// The error message is one line that starts with "octomesh: error:".
TEST(CliBadInput, NoSubcommandIsUsageError) {
  const std::string dir = scratch("no_subcommand");
  const RunResult r = run_octomesh("", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(contains(r.err + r.out, "subcommand")) << r.err;
}

TEST(CliBadInput, MissingFile) {
  const std::string dir = scratch("missing");
  const RunResult r = run_octomesh("surface " + dir + "/nope.nii.gz --iso 1 -o " + dir + "/s.vtp", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, dir + "/nope.nii.gz")) << r.err;
  EXPECT_TRUE(outputs_in(dir).empty());
}

TEST(CliBadInput, TruncatedImage) {
  const std::string dir = scratch("truncated");
  const std::string full = slurp(kBrain);
  ASSERT_GT(full.size(), 100000u);
  {
    std::ofstream f(dir + "/cut.nii.gz", std::ios::binary);
    f.write(full.data(), 60000);
  }
  const RunResult r = run_octomesh("surface " + dir + "/cut.nii.gz --iso 60 -o " + dir + "/s.vtp", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, "cut.nii.gz")) << r.err;
  EXPECT_FALSE(exists(dir + "/s.vtp"));
  EXPECT_EQ(outputs_in(dir).size(), 1u);  // only the input we made
}

TEST(CliBadInput, VectorPixelsAreUnsupported) {
  const std::string dir = scratch("rgb");
  write_nrrd<std::uint8_t>(dir + "/rgb.nrrd", "uint8", {3, 4, 4, 4},
                           std::vector<std::uint8_t>(3 * 64, 7),
                           "kinds: RGB-color domain domain domain\n");
  const RunResult r = run_octomesh("info " + dir + "/rgb.nrrd", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, "rgb.nrrd")) << r.err;
  EXPECT_TRUE(contains(r.err, "pixel")) << r.err;
}

TEST(CliBadInput, TwoDimensionalImage) {
  const std::string dir = scratch("flat");
  write_nrrd<float>(dir + "/flat.nrrd", "float", {8, 8}, std::vector<float>(64, 1.0f));
  const RunResult r = run_octomesh("info " + dir + "/flat.nrrd", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, "2-D")) << r.err;
}

TEST(CliBadInput, NanVoxelsNeedNanAs) {
  const std::string dir = scratch("nan");
  std::vector<float> v(512);
  for (size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>(i % 8);
  v[100] = std::numeric_limits<float>::quiet_NaN();
  v[200] = std::numeric_limits<float>::infinity();
  write_nrrd(dir + "/nan.nrrd", "float", {8, 8, 8}, v);
  const RunResult bad = run_octomesh("surface " + dir + "/nan.nrrd --iso 3.5 -o " + dir + "/s.vtp", dir);
  expect_one_line_error(bad);
  EXPECT_TRUE(contains(bad.err, "NaN")) << bad.err;
  EXPECT_TRUE(contains(bad.err, "--nan-as")) << bad.err;
  EXPECT_FALSE(exists(dir + "/s.vtp"));
  const RunResult ok = run_octomesh("info " + dir + "/nan.nrrd --nan-as 0", dir);
  EXPECT_EQ(ok.code, 0) << ok.err;
}

TEST(CliBadInput, IsovalueOutsideTheDataRange) {
  const std::string dir = scratch("iso_range");
  write_ramp(dir + "/ramp.nrrd", 8);
  const RunResult r = run_octomesh("surface " + dir + "/ramp.nrrd --iso 100 -o " + dir + "/s.vtp", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, "[0, 7]")) << r.err;
  EXPECT_FALSE(exists(dir + "/s.vtp"));
}

TEST(CliBadInput, EmptyLabelSet) {
  const std::string dir = scratch("no_labels");
  write_nrrd<std::uint8_t>(dir + "/zeros.nrrd", "uint8", {6, 6, 6}, std::vector<std::uint8_t>(216, 0));
  const RunResult r = run_octomesh("surface " + dir + "/zeros.nrrd --labels -o " + dir + "/s.vtp", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, "no label")) << r.err;
}

TEST(CliBadInput, OutputFolderMissing) {
  const std::string dir = scratch("no_folder");
  write_ramp(dir + "/ramp.nrrd", 8);
  const RunResult r =
      run_octomesh("surface " + dir + "/ramp.nrrd --iso 3.5 -o " + dir + "/absent/s.vtp", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, "does not exist")) << r.err;
  EXPECT_FALSE(exists(dir + "/absent"));
}

TEST(CliBadInput, OutputFolderNotWritable) {
  // /sys refuses new files even to root, which a chmod'ed folder would not.
  const std::string dir = scratch("not_writable");
  write_ramp(dir + "/ramp.nrrd", 8);
  const RunResult r = run_octomesh("surface " + dir + "/ramp.nrrd --iso 3.5 -o /sys/s.vtp", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, "not writable")) << r.err;
}

TEST(CliBadInput, UnknownOutputExtension) {
  const std::string dir = scratch("bad_ext_out");
  write_ramp(dir + "/ramp.nrrd", 8);
  const RunResult r = run_octomesh("surface " + dir + "/ramp.nrrd --iso 3.5 -o " + dir + "/s.xyz", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, ".xyz")) << r.err;
  EXPECT_TRUE(contains(r.err, ".vtp")) << r.err;  // the message lists the known ones
  EXPECT_EQ(outputs_in(dir).size(), 1u);
}

TEST(CliBadInput, UnknownInputExtension) {
  const std::string dir = scratch("bad_ext_in");
  { std::ofstream(dir + "/image.abc") << "not an image"; }
  const RunResult r = run_octomesh("info " + dir + "/image.abc", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, "image.abc")) << r.err;
  EXPECT_TRUE(contains(r.err, ".nii.gz")) << r.err;
}

TEST(CliBadInput, UnknownMeshExtensionForConvert) {
  const std::string dir = scratch("convert_ext");
  { std::ofstream(dir + "/m.qqq") << "x"; }
  const RunResult r = run_octomesh("convert " + dir + "/m.qqq " + dir + "/m.vtu", dir);
  expect_one_line_error(r);
  EXPECT_TRUE(contains(r.err, "m.qqq")) << r.err;
  EXPECT_FALSE(exists(dir + "/m.vtu"));
}

TEST(CliBadInput, EmptySurfaceIsAMeshingFailure) {
  // A valid input whose isovalue crosses nothing: exit code 1, no file.
  const std::string dir = scratch("empty_surface");
  const RunResult r =
      run_octomesh("surface --implicit sphere --resolution 16 --iso 1000 -o " + dir + "/s.vtp", dir);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_TRUE(contains(r.err, "meshing failed")) << r.err;
  EXPECT_TRUE(contains(r.err, "1000")) << r.err;
  EXPECT_FALSE(exists(dir + "/s.vtp"));
}

}  // namespace
}  // namespace octomesh::testing
