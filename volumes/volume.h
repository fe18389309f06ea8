// Volume: a regular grid of samples with its placement in physical space.
//
// Index space: sample (i, j, k) sits at index coordinates (i, j, k); flat index
// i + nx * (j + ny * k). Physical space (ITK's LPS frame, millimetres):
//   x_phys = origin + direction * diag(spacing) * x_index.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace octomesh {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Index3 = std::array<std::int64_t, 3>;

/// Placement of a regular grid: dims (samples per axis), spacing (mm), origin (mm, physical
/// position of sample (0,0,0)), direction (columns are the physical directions of the i, j, k
/// axes).
///
/// The inverse of `direction` is cached: set_direction() sets both. Writing `direction` directly
/// stays correct (to_index and gradient_to_physical notice that the cache belongs to another
/// matrix and invert per call), only slower; the readers and every maker of oblique grids in
/// the library use set_direction().
struct GridGeometry {
  Index3 dims{0, 0, 0};
  Vec3 spacing{1.0, 1.0, 1.0};
  Vec3 origin{0.0, 0.0, 0.0};
  Mat3 direction = Mat3::Identity();

  /// direction = d, and its inverse cached.
  void set_direction(const Mat3& d);
  /// direction^-1 (the cached one while it belongs to `direction`).
  Mat3 inverse_direction() const;

  std::int64_t sample_count() const { return dims[0] * dims[1] * dims[2]; }
  std::int64_t flat_index(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i + dims[0] * (j + dims[1] * k);
  }
  /// index coordinates -> physical coordinates (mm).
  Vec3 to_physical(const Vec3& index) const;
  /// physical coordinates (mm) -> index coordinates.
  Vec3 to_index(const Vec3& physical) const;
  /// A gradient taken in index space (per voxel) -> the physical gradient (per mm).
  Vec3 gradient_to_physical(const Vec3& index_gradient) const;

 private:
  Mat3 inverse_ = Mat3::Identity();     // inverse_of_^-1
  Mat3 inverse_of_ = Mat3::Identity();  // the direction inverse_ was computed from
};

/// Dense samples: either float values or int32 labels (exactly one of the two is non-empty).
struct Volume {
  GridGeometry geometry;
  std::vector<float> values;         // size = geometry.sample_count(), or empty
  std::vector<std::int32_t> labels;  // size = geometry.sample_count(), or empty
  /// The pixel type of the source: "uint8", "int16", "float32", ... as stored in the file the
  /// readers read; "implicit" for sampled implicit functions; empty when unknown.
  std::string pixel_type;

  bool is_labels() const { return !labels.empty(); }
  const Index3& dims() const { return geometry.dims; }
  float at(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return values[static_cast<size_t>(geometry.flat_index(i, j, k))];
  }
};

/// Trilinear interpolation of `values` at index coordinates `p`, clamped to the grid.
/// \pre !volume.values.empty()
double trilinear(const Volume& volume, const Vec3& p);

/// Gradient (per voxel, index space) of the trilinear interpolant at index coordinates `p`.
/// Inside a cell this is the exact derivative of the interpolant; clamped at the border.
Vec3 trilinear_gradient(const Volume& volume, const Vec3& p);

/// The same in physical coordinates: value at a physical point, gradient per mm.
double trilinear_physical(const Volume& volume, const Vec3& x);
Vec3 trilinear_gradient_physical(const Volume& volume, const Vec3& x);

/// The n^3 samples of `volume` from index `lo`, padded with one sample of the volume's minimum on
/// every side (samples outside the volume get the minimum too), so that a solid `value >= iso`
/// cut by the block is closed by a real isosurface there. Same spacing and direction; the origin
/// moves to sample lo - (1, 1, 1). Used by benchmarks and tests on blocks of Colin27.
/// \pre !volume.values.empty(), n > 0
Volume crop_padded(const Volume& volume, const Index3& lo, std::int64_t n);

/// The averages of `factor`^3 blocks of samples of `volume`, n[a] blocks along axis a from index
/// `lo`: a coarser image of the same region (spacing times `factor`, same direction; sample
/// (0, 0, 0) at the centre of the first block). Used to make coarse inputs from Colin27.
/// \pre factor >= 1, n > 0, lo >= 0 and lo + factor * n <= dims on every axis
Volume block_average(const Volume& volume, const Index3& lo, const Index3& n, int factor);

}  // namespace octomesh
