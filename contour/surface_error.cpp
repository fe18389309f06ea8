#include "contour/surface_error.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/errors.h"

namespace octomesh {
namespace {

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

}  // namespace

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
      const Vec3 p = grid.to_index(at[i]);
      const double gap = std::fabs(field.value(p) - iso);
      const double slope = field.gradient(p).norm();
      if (slope > 0.0) {
        error[i] = gap / slope;
      } else {
        flat[i] = 1;
        error[i] = gap == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
      }
    }
  });
  SurfaceErrorStats s;
  s.samples = at.size();
  s.zero_gradient = static_cast<std::size_t>(std::count(flat.begin(), flat.end(), 1));
  s.max = *std::max_element(error.begin(), error.end());
  const auto mid = error.begin() + static_cast<std::ptrdiff_t>((error.size() - 1) / 2);
  std::nth_element(error.begin(), mid, error.end());
  s.median = *mid;
  return s;
}

}  // namespace octomesh
