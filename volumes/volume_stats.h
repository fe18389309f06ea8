// Summary statistics of a Volume: what `octomesh info` prints.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "volumes/volume.h"

namespace octomesh {

/// The percentile levels of VolumeInfo::percentiles, in percent.
inline constexpr std::array<double, 7> kVolumePercentileLevels = {1, 5, 25, 50, 75, 95, 99};

struct LabelCount {
  std::int32_t label = 0;
  std::int64_t voxels = 0;
};

struct VolumeInfo {
  GridGeometry geometry;                  // dims, spacing (mm), origin (mm), direction
  std::string pixel_type;                 // Volume::pixel_type of the source ("uint8", ...)
  bool labels = false;                    // the samples are int32 labels
  std::int64_t voxel_count = 0;           // dims[0] * dims[1] * dims[2]
  std::pair<Vec3, Vec3> physical_bounds;  // axis-aligned box of the grid's 8 corner samples, mm
  double min = 0, max = 0, mean = 0;
  /// Exact order statistics at kVolumePercentileLevels: with the samples sorted, x_0 <= ... <=
  /// x_{n-1}, the level p gives x at rank h = (n - 1) p / 100, interpolated linearly between
  /// x_floor(h) and x_ceil(h) (the "linear" definition of NumPy and R's type 7).
  std::array<double, 7> percentiles{};
  /// Label volumes only: every label present with its voxel count, ascending by label.
  std::vector<LabelCount> label_counts;
};

/// Computes the summary of `volume` (values or labels).
/// Throws InputError when the volume holds no samples, its sample count does not match dims, or
/// a value is NaN or infinite (read_volume never returns such values).
VolumeInfo compute_volume_info(const Volume& volume);

}  // namespace octomesh
