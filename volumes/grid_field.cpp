#include "volumes/grid_field.h"

#include "common/errors.h"

namespace octomesh {

void GridField::sample_block(const Index3& lo, const Index3& n, float* out) const {
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) *out++ = sample(lo[0] + i, lo[1] + j, lo[2] + k);
}

VolumeField::VolumeField(const Volume& volume) : volume_(volume) {
  if (volume.values.empty()) {
    throw InputError("a scalar field needs float samples; this volume holds labels");
  }
}

double VolumeField::value(const Vec3& p) const { return trilinear(volume_, p); }
Vec3 VolumeField::gradient(const Vec3& p) const { return trilinear_gradient(volume_, p); }

ImplicitField::ImplicitField(ImplicitPtr f, const GridGeometry& grid)
    : f_(std::move(f)), grid_(grid) {}

float ImplicitField::sample(std::int64_t i, std::int64_t j, std::int64_t k) const {
  return static_cast<float>(f_->value(grid_.to_physical(
      Vec3(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)))));
}

void ImplicitField::sample_block(const Index3& lo, const Index3& n, float* out) const {
  f_->sample_box(grid_, lo, n, out);
}

double ImplicitField::value(const Vec3& p) const { return f_->value(grid_.to_physical(p)); }

Vec3 ImplicitField::gradient(const Vec3& p) const {
  // grad_index = S D^T grad_phys (the chain rule of x_phys = o + D S x_index).
  return grid_.spacing.cwiseProduct(grid_.direction.transpose() *
                                    f_->gradient(grid_.to_physical(p)));
}

}  // namespace octomesh
