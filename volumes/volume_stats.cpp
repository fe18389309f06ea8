#include "volumes/volume_stats.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "common/errors.h"

namespace octomesh {

namespace {

struct MinMaxSum {
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  double sum = 0.0;
};

template <typename T>
MinMaxSum min_max_sum(const std::vector<T>& data) {
  // Deterministic: the split into ranges and the order of the joins do not depend on the thread
  // count, so the sum (and the mean `info` prints) is the same with 1 thread or 64.
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, data.size(), std::size_t(1) << 16), MinMaxSum{},
      [&](const tbb::blocked_range<std::size_t>& r, MinMaxSum acc) {
        for (std::size_t s = r.begin(); s != r.end(); ++s) {
          const double v = static_cast<double>(data[s]);
          acc.min = std::min(acc.min, v);
          acc.max = std::max(acc.max, v);
          acc.sum += v;
        }
        return acc;
      },
      [](MinMaxSum a, const MinMaxSum& b) {
        a.min = std::min(a.min, b.min);
        a.max = std::max(a.max, b.max);
        a.sum += b.sum;
        return a;
      });
}

// Exact percentiles by selection: the ranks needed (floor and ceil of every h) are selected in
// ascending order, each nth_element working on what lies above the previous rank.
template <typename T>
std::array<double, 7> percentiles_of(const std::vector<T>& data) {
  std::vector<T> work(data);
  const std::size_t n = work.size();
  std::array<double, 7> h{};
  std::vector<std::size_t> ranks;
  for (std::size_t p = 0; p < h.size(); ++p) {
    h[p] = static_cast<double>(n - 1) * kVolumePercentileLevels[p] / 100.0;
    ranks.push_back(static_cast<std::size_t>(std::floor(h[p])));
    ranks.push_back(static_cast<std::size_t>(std::ceil(h[p])));
  }
  std::sort(ranks.begin(), ranks.end());
  ranks.erase(std::unique(ranks.begin(), ranks.end()), ranks.end());
  std::map<std::size_t, double> at_rank;
  auto lo = work.begin();
  for (std::size_t r : ranks) {
    const auto nth = work.begin() + static_cast<std::ptrdiff_t>(r);
    std::nth_element(lo, nth, work.end());
    at_rank[r] = static_cast<double>(*nth);
    lo = nth + 1;
  }
  std::array<double, 7> out{};
  for (std::size_t p = 0; p < h.size(); ++p) {
    const double a = at_rank[static_cast<std::size_t>(std::floor(h[p]))];
    const double b = at_rank[static_cast<std::size_t>(std::ceil(h[p]))];
    out[p] = a + (h[p] - std::floor(h[p])) * (b - a);
  }
  return out;
}

std::vector<LabelCount> count_labels(const std::vector<std::int32_t>& labels) {
  std::map<std::int32_t, std::int64_t> counts;
  // Label images hold long runs of one label: count runs, not voxels, in the map.
  std::size_t s = 0;
  while (s < labels.size()) {
    std::size_t e = s + 1;
    while (e < labels.size() && labels[e] == labels[s]) ++e;
    counts[labels[s]] += static_cast<std::int64_t>(e - s);
    s = e;
  }
  std::vector<LabelCount> out;
  for (const auto& [label, voxels] : counts) out.push_back({label, voxels});
  return out;
}

std::pair<Vec3, Vec3> corner_box(const GridGeometry& g) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (int c = 0; c < 8; ++c) {
    const Vec3 index(c & 1 ? double(g.dims[0] - 1) : 0.0, c & 2 ? double(g.dims[1] - 1) : 0.0,
                     c & 4 ? double(g.dims[2] - 1) : 0.0);
    const Vec3 x = g.to_physical(index);
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  return {lo, hi};
}

}  // namespace

VolumeInfo compute_volume_info(const Volume& volume) {
  const std::int64_t n = volume.geometry.sample_count();
  const std::size_t held = volume.is_labels() ? volume.labels.size() : volume.values.size();
  if (n <= 0 || static_cast<std::int64_t>(held) != n) {
    const auto& d = volume.geometry.dims;
    throw InputError("volume info: the volume holds " + std::to_string(held) +
                     " samples for dims " + std::to_string(d[0]) + " x " + std::to_string(d[1]) +
                     " x " + std::to_string(d[2]) +
                     "; a non-empty volume with matching dims "
                     "is needed");
  }
  VolumeInfo info;
  info.geometry = volume.geometry;
  info.pixel_type = volume.pixel_type;
  info.labels = volume.is_labels();
  info.voxel_count = n;
  info.physical_bounds = corner_box(volume.geometry);
  const MinMaxSum m = info.labels ? min_max_sum(volume.labels) : min_max_sum(volume.values);
  info.min = m.min;
  info.max = m.max;
  info.mean = m.sum / static_cast<double>(n);
  if (!std::isfinite(m.sum)) {
    throw InputError(
        "volume info: the volume holds NaN or infinite values (replace them first, "
        "e.g. with --nan-as VALUE when reading)");
  }
  info.percentiles = info.labels ? percentiles_of(volume.labels) : percentiles_of(volume.values);
  if (info.labels) info.label_counts = count_labels(volume.labels);
  return info;
}

}  // namespace octomesh
