// GridField: what the octree reads. Samples on a regular grid, either stored (a Volume) or
// computed on demand (an implicit function), so an octree over a 4096^3 implicit grid touches
// only the samples near the surface. All coordinates here are index coordinates (voxels).
#pragma once

#include <memory>

#include "volumes/implicit.h"
#include "volumes/volume.h"

namespace octomesh {

class GridField {
 public:
  virtual ~GridField() = default;
  virtual const GridGeometry& geometry() const = 0;
  /// Sample at grid vertex (i, j, k). \pre 0 <= i < dims[0] (and likewise j, k).
  virtual float sample(std::int64_t i, std::int64_t j, std::int64_t k) const = 0;
  /// Samples of the box [lo, lo + n) into out, i fastest (out has n0 * n1 * n2 floats).
  virtual void sample_block(const Index3& lo, const Index3& n, float* out) const;
  /// Continuous value at index coordinates: trilinear for stored data, exact for implicit ones.
  virtual double value(const Vec3& p) const = 0;
  /// Gradient per voxel at index coordinates: of the trilinear interpolant for stored data,
  /// exact for implicit ones.
  virtual Vec3 gradient(const Vec3& p) const = 0;
  /// The stored samples when there are any (nullptr for computed fields): for fast paths.
  virtual const float* dense() const { return nullptr; }
};

/// A field over a Volume's float values. The volume must outlive the field.
class VolumeField final : public GridField {
 public:
  explicit VolumeField(const Volume& volume);
  const GridGeometry& geometry() const override { return volume_.geometry; }
  float sample(std::int64_t i, std::int64_t j, std::int64_t k) const override {
    return volume_.at(i, j, k);
  }
  double value(const Vec3& p) const override;
  Vec3 gradient(const Vec3& p) const override;
  const float* dense() const override { return volume_.values.data(); }

 private:
  const Volume& volume_;
};

/// A field that evaluates an implicit function at the vertices of `grid` when asked.
class ImplicitField final : public GridField {
 public:
  ImplicitField(ImplicitPtr f, const GridGeometry& grid);
  const GridGeometry& geometry() const override { return grid_; }
  float sample(std::int64_t i, std::int64_t j, std::int64_t k) const override;
  /// The function's sample_box (per-axis tables for separable shapes): the same values as
  /// sample(), faster.
  void sample_block(const Index3& lo, const Index3& n, float* out) const override;
  double value(const Vec3& p) const override;
  Vec3 gradient(const Vec3& p) const override;
  const ImplicitFunction& function() const { return *f_; }

 private:
  ImplicitPtr f_;
  GridGeometry grid_;
};

}  // namespace octomesh
