#include "volumes/volume.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

namespace octomesh {

Vec3 GridGeometry::to_physical(const Vec3& index) const {
  return origin + direction * spacing.cwiseProduct(index);
}

void GridGeometry::set_direction(const Mat3& d) {
  direction = d;
  inverse_of_ = d;
  inverse_ = d.inverse();
}

Mat3 GridGeometry::inverse_direction() const {
  return direction == inverse_of_ ? inverse_ : Mat3(direction.inverse());
}

Vec3 GridGeometry::to_index(const Vec3& physical) const {
  return (inverse_direction() * (physical - origin)).cwiseQuotient(spacing);
}

Vec3 GridGeometry::gradient_to_physical(const Vec3& g) const {
  // f(x_phys) = f_index(S^-1 D^-1 (x - o)), so grad_phys = D^-T S^-1 grad_index.
  return inverse_direction().transpose() * g.cwiseQuotient(spacing);
}

namespace {

// Cell (i0, j0, k0) holding p and the local coordinates in [0, 1]^3, with p clamped to the grid.
struct CellLocation {
  std::int64_t i0, j0, k0;
  double u, v, w;
};

CellLocation locate(const GridGeometry& g, const Vec3& p) {
  CellLocation c{};
  std::int64_t* base[3] = {&c.i0, &c.j0, &c.k0};
  double* frac[3] = {&c.u, &c.v, &c.w};
  for (int a = 0; a < 3; ++a) {
    const std::int64_t n = g.dims[static_cast<size_t>(a)];
    const double x = std::clamp(p[a], 0.0, static_cast<double>(n - 1));
    std::int64_t i = static_cast<std::int64_t>(std::floor(x));
    if (i >= n - 1) i = std::max<std::int64_t>(n - 2, 0);
    *base[a] = i;
    *frac[a] = n > 1 ? x - static_cast<double>(i) : 0.0;
  }
  return c;
}

// The eight corner samples of the cell at (i0, j0, k0); corner bit 0 = +i, bit 1 = +j, bit 2 = +k.
std::array<double, 8> corners(const Volume& v, const CellLocation& c) {
  const auto& d = v.geometry.dims;
  std::array<double, 8> f{};
  for (int b = 0; b < 8; ++b) {
    const std::int64_t i = std::min(c.i0 + (b & 1), d[0] - 1);
    const std::int64_t j = std::min(c.j0 + ((b >> 1) & 1), d[1] - 1);
    const std::int64_t k = std::min(c.k0 + ((b >> 2) & 1), d[2] - 1);
    f[static_cast<size_t>(b)] = v.at(i, j, k);
  }
  return f;
}

}  // namespace

double trilinear(const Volume& volume, const Vec3& p) {
  const CellLocation c = locate(volume.geometry, p);
  const auto f = corners(volume, c);
  const double x00 = f[0] + c.u * (f[1] - f[0]);
  const double x10 = f[2] + c.u * (f[3] - f[2]);
  const double x01 = f[4] + c.u * (f[5] - f[4]);
  const double x11 = f[6] + c.u * (f[7] - f[6]);
  const double y0 = x00 + c.v * (x10 - x00);
  const double y1 = x01 + c.v * (x11 - x01);
  return y0 + c.w * (y1 - y0);
}

Vec3 trilinear_gradient(const Volume& volume, const Vec3& p) {
  const CellLocation c = locate(volume.geometry, p);
  const auto f = corners(volume, c);
  const double u = c.u, v = c.v, w = c.w;
  const double gx = (1 - v) * (1 - w) * (f[1] - f[0]) + v * (1 - w) * (f[3] - f[2]) +
                    (1 - v) * w * (f[5] - f[4]) + v * w * (f[7] - f[6]);
  const double gy = (1 - u) * (1 - w) * (f[2] - f[0]) + u * (1 - w) * (f[3] - f[1]) +
                    (1 - u) * w * (f[6] - f[4]) + u * w * (f[7] - f[5]);
  const double gz = (1 - u) * (1 - v) * (f[4] - f[0]) + u * (1 - v) * (f[5] - f[1]) +
                    (1 - u) * v * (f[6] - f[2]) + u * v * (f[7] - f[3]);
  return Vec3(gx, gy, gz);
}

double trilinear_physical(const Volume& volume, const Vec3& x) {
  return trilinear(volume, volume.geometry.to_index(x));
}

Vec3 trilinear_gradient_physical(const Volume& volume, const Vec3& x) {
  return volume.geometry.gradient_to_physical(
      trilinear_gradient(volume, volume.geometry.to_index(x)));
}

Volume crop_padded(const Volume& v, const Index3& lo, std::int64_t n) {
  float lowest = std::numeric_limits<float>::infinity();
  for (float x : v.values) lowest = std::min(lowest, x);
  Volume out;
  out.geometry = v.geometry;
  out.geometry.dims = {n + 2, n + 2, n + 2};
  out.geometry.origin = v.geometry.to_physical(Vec3(static_cast<double>(lo[0] - 1),
                                                    static_cast<double>(lo[1] - 1),
                                                    static_cast<double>(lo[2] - 1)));
  out.values.assign(static_cast<size_t>(out.geometry.sample_count()), lowest);
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i) {
        const std::int64_t a = lo[0] + i, b = lo[1] + j, c = lo[2] + k;
        if (a < 0 || b < 0 || c < 0 || a >= v.geometry.dims[0] || b >= v.geometry.dims[1] ||
            c >= v.geometry.dims[2])
          continue;
        out.values[static_cast<size_t>(out.geometry.flat_index(i + 1, j + 1, k + 1))] =
            v.values[static_cast<size_t>(v.geometry.flat_index(a, b, c))];
      }
  return out;
}

Volume block_average(const Volume& v, const Index3& lo, const Index3& n, int f) {
  Volume out;
  out.geometry = v.geometry;
  out.geometry.dims = n;
  out.geometry.spacing = v.geometry.spacing * f;
  const double half = 0.5 * (f - 1);
  out.geometry.origin = v.geometry.to_physical(Vec3(static_cast<double>(lo[0]) + half,
                                                    static_cast<double>(lo[1]) + half,
                                                    static_cast<double>(lo[2]) + half));
  out.values.resize(static_cast<size_t>(out.geometry.sample_count()));
  size_t at = 0;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        double s = 0;
        for (int c = 0; c < f; ++c)
          for (int b = 0; b < f; ++b)
            for (int a = 0; a < f; ++a)
              s += v.at(lo[0] + f * i + a, lo[1] + f * j + b, lo[2] + f * k + c);
        out.values[at++] = static_cast<float>(s / (f * f * f));
      }
  return out;
}

}  // namespace octomesh
