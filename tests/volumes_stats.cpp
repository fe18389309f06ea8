// compute_volume_info: exact percentiles on analytic data and against a full sort, label counts,
// bounds of an oblique grid, and the Colin27 images.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>

#include "common/errors.h"
#include "volumes/read_volume.h"
#include "volumes/volume_stats.h"

namespace octomesh {
namespace {

// The reference definition, by a full sort: x at rank (n - 1) p / 100, linear between ranks.
template <typename T>
std::array<double, 7> sorted_percentiles(std::vector<T> v) {
  std::sort(v.begin(), v.end());
  std::array<double, 7> out{};
  for (size_t p = 0; p < 7; ++p) {
    const double h = double(v.size() - 1) * kVolumePercentileLevels[p] / 100.0;
    const auto r = static_cast<size_t>(h);
    const double next = r + 1 < v.size() ? double(v[r + 1]) : double(v[r]);
    out[p] = double(v[r]) + (h - double(r)) * (next - double(v[r]));
  }
  return out;
}

TEST(VolumesStats, PermutationOfRanks) {
  Volume v;
  v.geometry.dims = {10, 10, 10};
  v.values.resize(1000);
  std::iota(v.values.begin(), v.values.end(), 0.0f);
  std::shuffle(v.values.begin(), v.values.end(), std::mt19937(7));
  v.pixel_type = "float32";
  const VolumeInfo info = compute_volume_info(v);
  EXPECT_EQ(info.voxel_count, 1000);
  EXPECT_EQ(info.min, 0.0);
  EXPECT_EQ(info.max, 999.0);
  EXPECT_DOUBLE_EQ(info.mean, 499.5);
  // Sample r holds r, so the percentile at level p is the rank h = 999 p / 100 itself.
  const double want[7] = {9.99, 49.95, 249.75, 499.5, 749.25, 949.05, 989.01};
  for (size_t p = 0; p < 7; ++p) EXPECT_NEAR(info.percentiles[p], want[p], 1e-9) << p;
  EXPECT_EQ(info.pixel_type, "float32");
  EXPECT_FALSE(info.labels);
  EXPECT_TRUE(info.label_counts.empty());
}

TEST(VolumesStats, RandomValuesMatchFullSort) {
  Volume v;
  v.geometry.dims = {31, 17, 13};
  std::mt19937 rng(3);
  std::normal_distribution<float> normal(100.0f, 30.0f);
  for (int s = 0; s < 31 * 17 * 13; ++s) {
    v.values.push_back(std::round(normal(rng) * 4) / 4);  // with many ties
  }
  const VolumeInfo info = compute_volume_info(v);
  const auto want = sorted_percentiles(v.values);
  for (size_t p = 0; p < 7; ++p) EXPECT_EQ(info.percentiles[p], want[p]) << p;
  EXPECT_EQ(info.min, *std::min_element(v.values.begin(), v.values.end()));
  EXPECT_EQ(info.max, *std::max_element(v.values.begin(), v.values.end()));
  double sum = 0;
  for (float x : v.values) sum += x;
  EXPECT_NEAR(info.mean, sum / double(v.values.size()), 1e-12 * std::abs(sum));
}

// The mean is a floating-point sum: it must not depend on how many threads add it up.
TEST(VolumesStats, MeanDoesNotDependOnTheThreadCount) {
  Volume v;
  v.geometry.dims = {128, 128, 80};
  std::mt19937 rng(11);
  std::lognormal_distribution<float> spread(0.0f, 4.0f);  // magnitudes over many decades
  for (int s = 0; s < 128 * 128 * 80; ++s) v.values.push_back(s % 2 ? spread(rng) : -spread(rng));
  std::vector<double> means;
  for (int threads : {1, 2, 3, 8}) {
    tbb::task_arena arena(threads);
    arena.execute([&] { means.push_back(compute_volume_info(v).mean); });
  }
  for (size_t t = 1; t < means.size(); ++t) EXPECT_EQ(means[t], means[0]) << t;
}

TEST(VolumesStats, LabelCountsAndObliqueBounds) {
  Volume v;
  v.geometry.dims = {4, 3, 2};
  v.geometry.spacing = Vec3(1, 2, 3);
  v.geometry.origin = Vec3(10, 20, 30);
  v.geometry.direction << 0, -1, 0, 1, 0, 0, 0, 0, 1;  // i along +y, j along -x
  v.labels = {5, 5, 5, 0, 0, 7, 7, 7, 7, 7, -2, 5, 5, 5, 5, 0, 0, 0, 0, 0, 0, 0, 9, 9};
  v.pixel_type = "int16";
  const VolumeInfo info = compute_volume_info(v);
  ASSERT_TRUE(info.labels);
  ASSERT_EQ(info.label_counts.size(), 5u);
  const std::pair<int, std::int64_t> want[] = {{-2, 1}, {0, 9}, {5, 7}, {7, 5}, {9, 2}};
  for (size_t l = 0; l < 5; ++l) {
    EXPECT_EQ(info.label_counts[l].label, want[l].first);
    EXPECT_EQ(info.label_counts[l].voxels, want[l].second);
  }
  EXPECT_EQ(info.min, -2.0);
  EXPECT_EQ(info.max, 9.0);
  EXPECT_NEAR(info.mean, (-2.0 + 35 + 35 + 18) / 24.0, 1e-15);
  // Index extents 3, 2, 1 voxels: +y by 3 mm, -x by 4 mm, +z by 3 mm.
  EXPECT_EQ(info.physical_bounds.first, Vec3(6, 20, 30));
  EXPECT_EQ(info.physical_bounds.second, Vec3(10, 23, 33));
  EXPECT_EQ(info.geometry.dims, v.geometry.dims);
  EXPECT_EQ(info.geometry.direction, v.geometry.direction);
  EXPECT_EQ(info.pixel_type, "int16");
}

TEST(VolumesStats, RejectsEmptyAndNonFinite) {
  Volume empty;
  try {
    compute_volume_info(empty);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(),
                 "volume info: the volume holds 0 samples for dims 0 x 0 x 0; a non-empty volume "
                 "with matching dims is needed");
  }
  Volume nan;
  nan.geometry.dims = {2, 2, 2};
  nan.values.assign(8, 1.0f);
  nan.values[3] = std::nanf("");
  EXPECT_THROW(compute_volume_info(nan), InputError);
}

TEST(VolumesStats, Colin27Ch2betAndAal) {
  const Volume t1 = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  const VolumeInfo info = compute_volume_info(t1);
  EXPECT_EQ(info.pixel_type, "uint8");
  EXPECT_EQ(info.voxel_count, 181 * 217 * 181);
  const auto want = sorted_percentiles(t1.values);
  for (size_t p = 0; p < 7; ++p) EXPECT_EQ(info.percentiles[p], want[p]) << p;
  EXPECT_EQ(info.min, *std::min_element(t1.values.begin(), t1.values.end()));
  EXPECT_EQ(info.max, *std::max_element(t1.values.begin(), t1.values.end()));
  // LPS box of the 1 mm grid: x in [90 - 180, 90], y in [125 - 216, 125], z in [-71, 109].
  EXPECT_EQ(info.physical_bounds.first, Vec3(-90, -91, -71));
  EXPECT_EQ(info.physical_bounds.second, Vec3(90, 125, 109));

  const Volume aal = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/aal.nii.gz", {true, {}});
  const VolumeInfo labels = compute_volume_info(aal);
  ASSERT_EQ(labels.label_counts.size(), 117u);  // 0 and 1..116 (see volumes_io.cpp)
  std::map<std::int32_t, std::int64_t> loop;
  for (auto l : aal.labels) ++loop[l];
  for (const auto& c : labels.label_counts) EXPECT_EQ(c.voxels, loop[c.label]) << c.label;
  EXPECT_EQ(labels.label_counts[0].voxels, 5629168);
  EXPECT_EQ(labels.label_counts[109].voxels, 404);
}

}  // namespace
}  // namespace octomesh
