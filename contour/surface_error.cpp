#include "contour/surface_error.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/errors.h"

namespace octomesh {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kBisections = 32;  // a step of 1/8 voxel down to 3e-11 voxel

// Marks the points faces use; throws on an index outside the point array.
std::vector<char> used_points(const Mesh& mesh) {
  std::vector<char> used(mesh.points.size(), 0);
  const auto n = static_cast<std::int64_t>(mesh.points.size());
  auto mark = [&](const auto& cells, const char* kind) {
    for (std::size_t c = 0; c < cells.size(); ++c) {
      for (const std::int32_t v : cells[c]) {
        if (v < 0 || v >= n) {
          throw InputError(std::string("surface error: ") + kind + " " + std::to_string(c) +
                           " refers to point " + std::to_string(v) + ", outside [0, " +
                           std::to_string(n) + ")");
        }
        used[static_cast<std::size_t>(v)] = 1;
      }
    }
  };
  mark(mesh.tris.cells, "triangle");
  mark(mesh.quads.cells, "quad");
  return used;
}

// The physical positions where the error is sampled: used points, then face centroids.
std::vector<Vec3> sample_positions(const Mesh& mesh) {
  const std::vector<char> used = used_points(mesh);
  std::vector<Vec3> at;
  at.reserve(mesh.points.size() + mesh.tris.size() + mesh.quads.size());
  for (std::size_t i = 0; i < mesh.points.size(); ++i) {
    if (used[i]) at.push_back(mesh.points[i]);
  }
  for (const auto& t : mesh.tris.cells) {
    at.push_back((mesh.points[t[0]] + mesh.points[t[1]] + mesh.points[t[2]]) / 3.0);
  }
  for (const auto& q : mesh.quads.cells) {
    at.push_back((mesh.points[q[0]] + mesh.points[q[1]] + mesh.points[q[2]] + mesh.points[q[3]]) /
                 4.0);
  }
  return at;
}

// The field minus iso, -infinity (outside) beyond half a voxel past the grid.
class Signed {
 public:
  Signed(const GridField& f, double iso) : f_(f), iso_(iso) {
    for (int a = 0; a < 3; ++a)
      hi_[a] = static_cast<double>(f.geometry().dims[static_cast<std::size_t>(a)]) - 0.5;
  }
  double operator()(const Vec3& p) const {
    for (int a = 0; a < 3; ++a)
      if (!(p[a] >= -0.5 && p[a] <= hi_[a])) return -kInf;
    return f_.value(p) - iso_;
  }

 private:
  const GridField& f_;
  double iso_;
  Vec3 hi_;
};

// The distance along unit direction u from p to the first sign change (p's side: `in`), if it is
// below `limit`; otherwise `limit`. The line is marched in steps, the last one ending at `end`
// (a point known to be across, such as a grid vertex of the other sign), then bisected.
double first_crossing(const Signed& g, const Vec3& p, const Vec3& u, bool in, double limit,
                      double end = kInf) {
  double lo = 0.0;
  while (lo < limit) {
    const double t = std::min(lo + kSurfaceErrorStep, end);
    if ((g(p + t * u) >= 0.0) != in) {
      double hi = t;
      for (int k = 0; k < kBisections; ++k) {
        const double mid = 0.5 * (lo + hi);
        if ((g(p + mid * u) >= 0.0) == in) {
          lo = mid;
        } else {
          hi = mid;
        }
      }
      return std::min(limit, 0.5 * (lo + hi));
    }
    if (t >= end) break;
    lo = t;
  }
  return limit;
}

const std::array<Vec3, 13>& lattice_directions() {
  static const std::array<Vec3, 13> dirs = [] {
    std::array<Vec3, 13> d;
    int n = 0;
    for (int z = -1; z <= 1; ++z)
      for (int y = -1; y <= 1; ++y)
        for (int x = -1; x <= 1; ++x) {
          // One of each opposite pair: the first nonzero coordinate positive.
          const int first = x != 0 ? x : y != 0 ? y : z;
          if (first <= 0) continue;
          d[static_cast<std::size_t>(n++)] =
              Vec3(double(x), double(y), double(z)).normalized();
        }
    return d;
  }();
  return dirs;
}

}  // namespace

double distance_to_isosurface(const GridField& field, double iso, const Vec3& p,
                              bool* zero_gradient) {
  const Signed g(field, iso);
  const double v = g(p);
  const bool in = v >= 0.0;
  const Vec3 grad = field.gradient(p);
  const double slope = grad.norm();
  if (zero_gradient != nullptr) *zero_gradient = !(slope > 0.0);
  if (v == 0.0) return 0.0;
  double best = kSurfaceErrorSearchRadius;
  if (slope > 0.0 && std::isfinite(slope)) {
    const Vec3 u = grad / slope;
    best = first_crossing(g, p, in ? -u : u, in, best);  // down the slope first
    best = first_crossing(g, p, in ? u : -u, in, best);
  }
  if (best > 2.0 * kSurfaceErrorStep) {
    for (const Vec3& u : lattice_directions()) {
      best = first_crossing(g, p, u, in, best);
      best = first_crossing(g, p, -u, in, best);
    }
    // The segments to the 4 x 4 x 4 grid vertices around p that lie on the other side: each
    // holds a crossing, even where the surface is a single point (a sample equal to iso amid
    // lower ones) or a blob that no line through p meets.
    const Index3 dims = field.geometry().dims;
    const std::int64_t b[3] = {static_cast<std::int64_t>(std::floor(p[0])),
                               static_cast<std::int64_t>(std::floor(p[1])),
                               static_cast<std::int64_t>(std::floor(p[2]))};
    for (std::int64_t k = b[2] - 1; k <= b[2] + 2; ++k)
      for (std::int64_t j = b[1] - 1; j <= b[1] + 2; ++j)
        for (std::int64_t i = b[0] - 1; i <= b[0] + 2; ++i) {
          if (i < 0 || j < 0 || k < 0 || i >= dims[0] || j >= dims[1] || k >= dims[2]) continue;
          const Vec3 q(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k));
          const double len = (q - p).norm();
          if (!(len < best) || (g(q) >= 0.0) == in) continue;
          best = first_crossing(g, p, (q - p) / len, in, best, len);
        }
  }
  return best < kSurfaceErrorSearchRadius ? best : kInf;
}

SurfaceErrorStats surface_error(const Mesh& mesh, const GridField& field, double iso) {
  if (!mesh.has_surface_cells()) {
    throw InputError("surface error: the mesh has no triangle or quad to measure");
  }
  const std::vector<Vec3> at = sample_positions(mesh);
  const GridGeometry& grid = field.geometry();
  std::vector<double> error(at.size());
  std::vector<char> flat(at.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, at.size(), 1024), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      bool zero = false;
      error[i] = distance_to_isosurface(field, iso, grid.to_index(at[i]), &zero);
      flat[i] = zero ? 1 : 0;
    }
  });
  SurfaceErrorStats s;
  s.samples = at.size();
  s.zero_gradient = static_cast<std::size_t>(std::count(flat.begin(), flat.end(), 1));
  s.beyond_search = static_cast<std::size_t>(
      std::count_if(error.begin(), error.end(), [](double e) { return std::isinf(e); }));
  s.max = *std::max_element(error.begin(), error.end());
  const auto mid = error.begin() + static_cast<std::ptrdiff_t>((error.size() - 1) / 2);
  std::nth_element(error.begin(), mid, error.end());
  s.median = *mid;
  return s;
}

}  // namespace octomesh
