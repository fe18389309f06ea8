#include "quality/adapt/sol_io.h"

#include <cmath>
#include <vector>

#include "common/errors.h"
#include "mesh/medit_sol.h"

namespace octomesh {

namespace {

MetricField to_field(const std::string& path, int type, const std::vector<double>& v, size_t n) {
  MetricField field(n);
  for (size_t i = 0; i < n; ++i) {
    if (type == 1) {
      const double h = v[i];
      if (!(h > 0) || !std::isfinite(h)) {
        throw InputError("metric file '" + path + "': size " + std::to_string(h) + " at vertex " +
                         std::to_string(i + 1) + " (sizes must be > 0)");
      }
      field[i] = isotropic_metric(h);
    } else {
      SymTensor6 s;
      for (size_t k = 0; k < 6; ++k) s[k] = v[6 * i + k];
      field[i] = from_sym6(s);
      if (!is_spd(field[i])) {
        throw InputError("metric file '" + path + "': the tensor at vertex " +
                         std::to_string(i + 1) + " is not symmetric positive definite");
      }
    }
  }
  return field;
}

}  // namespace

// The file format itself is mesh/medit_sol.h's; this layer maps its first field to metrics.
// (Medit's lower-triangle order m11 m21 m22 m31 m32 m33 is SymTensor6's m11 m12 m22 m13 m23 m33.)
MetricField read_metric_sol(const std::string& path, size_t vertices) {
  const VertexSolution sol = read_medit_sol(path);
  if (sol.dimension != 3) {
    throw InputError("metric file '" + path + "' is " + std::to_string(sol.dimension) +
                     "-D; a 3-D metric is needed");
  }
  const VertexSolution::Kind kind = sol.fields.front();
  if (kind != VertexSolution::kScalar && kind != VertexSolution::kSymmetricMatrix) {
    throw InputError("metric file '" + path + "': field type " +
                     std::to_string(static_cast<int>(kind)) +
                     " is not a metric (accepted: 1, a size; 3, a symmetric tensor)");
  }
  const size_t n = sol.vertex_count();
  if (vertices > 0 && n != vertices) {
    throw InputError("metric file '" + path + "' has " + std::to_string(n) +
                     " vertices; the mesh has " + std::to_string(vertices));
  }
  // Keep only the first field of each vertex.
  const size_t stride = sol.stride();
  const size_t width = sol.size_of(kind);
  std::vector<double> first(n * width);
  for (size_t i = 0; i < n; ++i) {
    for (size_t k = 0; k < width; ++k) first[i * width + k] = sol.values[i * stride + k];
  }
  return to_field(path, kind == VertexSolution::kScalar ? 1 : 3, first, n);
}

void write_metric_sol(const std::string& path, const MetricField& field, bool isotropic) {
  VertexSolution sol;
  sol.dimension = 3;
  sol.fields = {isotropic ? VertexSolution::kScalar : VertexSolution::kSymmetricMatrix};
  sol.values.reserve(field.size() * (isotropic ? 1 : 6));
  for (size_t i = 0; i < field.size(); ++i) {
    const Mat3& m = field[i];
    if (isotropic) {
      const Mat3 iso = m(0, 0) * Mat3::Identity();
      if ((m - iso).norm() > 1e-12 * std::abs(m(0, 0)) || !(m(0, 0) > 0)) {
        throw InputError("metric file '" + path + "': the metric at vertex " +
                         std::to_string(i + 1) + " is not isotropic (write it as a tensor)");
      }
      sol.values.push_back(1.0 / std::sqrt(m(0, 0)));
    } else {
      for (double x : to_sym6(m)) sol.values.push_back(x);
    }
  }
  write_medit_sol(sol, path);
}

}  // namespace octomesh
