#include "quality/adapt/metric.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

#include "common/errors.h"
#include "common/tolerances.h"

namespace octomesh {

namespace {

// Eigen-decomposition of a symmetric 3x3 matrix; the closed-form solver is accurate enough for
// metrics whose eigenvalues span up to ~1e8 only when well scaled, so the iterative one is used.
Eigen::SelfAdjointEigenSolver<Mat3> eig(const Mat3& m) {
  return Eigen::SelfAdjointEigenSolver<Mat3>(m, Eigen::ComputeEigenvectors);
}

Mat3 rebuild(const Mat3& v, const Eigen::Vector3d& d) { return v * d.asDiagonal() * v.transpose(); }

Mat3 polar_metric(const Vec3& x, bool variable_theta) {
  const double r = std::sqrt(x.x() * x.x() + x.y() * x.y());
  const double t = std::atan2(x.y(), x.x());
  const double hr = 0.001 + 2.0 * (0.1 - 0.001) * std::abs(r - 0.5);
  double ht = 0.1;
  if (variable_theta) {
    const double d = std::min(10.0 * std::abs(r - 0.5), 1.0);
    ht = 0.1 * d + 0.025 * (1.0 - d);
  }
  const double hz = 0.1;
  Mat3 axes;
  axes << std::cos(t), -std::sin(t), 0.0, std::sin(t), std::cos(t), 0.0, 0.0, 0.0, 1.0;
  return metric_from_sizes(axes, Eigen::Vector3d(hr, ht, hz));
}

}  // namespace

SymTensor6 to_sym6(const Mat3& m) { return {m(0, 0), m(0, 1), m(1, 1), m(0, 2), m(1, 2), m(2, 2)}; }

Mat3 from_sym6(const SymTensor6& s) {
  Mat3 m;
  m << s[0], s[1], s[3], s[1], s[2], s[4], s[3], s[4], s[5];
  return m;
}

bool is_spd(const Mat3& m) {
  if (!m.allFinite()) return false;
  const double scale = m.cwiseAbs().maxCoeff();
  if (!(scale > 0)) return false;
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale) return false;
  const Eigen::Vector3d ev = eig(0.5 * (m + m.transpose())).eigenvalues();
  return ev.minCoeff() > 0 && std::isfinite(ev.maxCoeff());
}

Mat3 metric_from_sizes(const Mat3& axes, const Eigen::Vector3d& h) {
  const Eigen::Vector3d d(1.0 / (h[0] * h[0]), 1.0 / (h[1] * h[1]), 1.0 / (h[2] * h[2]));
  return rebuild(axes, d);
}

Mat3 isotropic_metric(double h) { return Mat3::Identity() / (h * h); }

Mat3 metric_log(const Mat3& m) {
  const auto es = eig(m);
  return rebuild(es.eigenvectors(), es.eigenvalues().array().log().matrix());
}

Mat3 metric_exp(const Mat3& s) {
  const auto es = eig(s);
  return rebuild(es.eigenvectors(), es.eigenvalues().array().exp().matrix());
}

Mat3 metric_exp_fast(const Mat3& s) {
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(s, Eigen::ComputeEigenvectors);
  return rebuild(es.eigenvectors(), es.eigenvalues().array().exp().matrix());
}

Mat3 interpolate_log_euclidean(const std::vector<Mat3>& logs, const std::vector<double>& weights) {
  Mat3 s = Mat3::Zero();
  for (size_t i = 0; i < logs.size(); ++i) s += weights[i] * logs[i];
  return metric_exp(s);
}

double metric_norm(const Mat3& m, const Vec3& e) { return std::sqrt(std::max(0.0, e.dot(m * e))); }

double edge_length_geometric(double la, double lb) {
  const double diff = la - lb;
  if (std::abs(diff) <= tol::kMetricLengthEqual * std::max(la, lb)) return 0.5 * (la + lb);
  if (la <= 0 || lb <= 0) return 0.5 * (la + lb);
  return diff / std::log(la / lb);
}

double edge_length(const Vec3& a, const Vec3& b, const Mat3& ma, const Mat3& mb) {
  const Vec3 e = b - a;
  return edge_length_geometric(metric_norm(ma, e), metric_norm(mb, e));
}

double edge_metric_midpoint(double la, double lb) {
  if (!(la > 0) || !(lb > 0)) return 0.5;
  const double r = lb / la;
  if (std::abs(r - 1.0) <= tol::kMetricLengthEqual) return 0.5;
  return std::log(0.5 * (1.0 + r)) / std::log(r);
}

double tet_volume_in_metric(const std::array<Vec3, 4>& p, const Mat3& m) {
  const double v = (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) / 6.0;
  return std::sqrt(std::max(0.0, m.determinant())) * v;
}

double tet_quality_in_metric(const std::array<Vec3, 4>& p, const Mat3& m) {
  const double v = tet_volume_in_metric(p, m);
  double sum = 0;
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      const Vec3 e = p[j] - p[i];
      sum += e.dot(m * e);
    }
  }
  if (!(sum > 0)) return 0.0;
  const double q = 12.0 * std::cbrt(9.0 * v * v) / sum;
  return v < 0 ? -q : q;
}

Mat3 intersect_metrics(const Mat3& m1, const Mat3& m2) {
  // Generalized problem M2 p = lambda M1 p: the eigenvectors are M1- and M2-orthogonal.
  Eigen::GeneralizedSelfAdjointEigenSolver<Mat3> ges(m2, m1, Eigen::ComputeEigenvectors);
  const Mat3 p = ges.eigenvectors();
  Eigen::Vector3d d;
  for (int i = 0; i < 3; ++i) {
    const Vec3 v = p.col(i);
    d[i] = std::max(v.dot(m1 * v), v.dot(m2 * v));
  }
  const Mat3 pinv = p.inverse();
  Mat3 m = pinv.transpose() * d.asDiagonal() * pinv;
  return 0.5 * (m + m.transpose());
}

Mat3 bound_metric(const Mat3& m, double hmin, double hmax, double max_aniso) {
  if (!(hmin > 0) || !(hmax >= hmin) || !(max_aniso >= 1)) {
    throw InputError("metric bounds: hmin " + std::to_string(hmin) + ", hmax " +
                     std::to_string(hmax) + ", max anisotropy " + std::to_string(max_aniso) +
                     ": need 0 < hmin <= hmax and anisotropy >= 1");
  }
  const auto es = eig(m);
  Eigen::Vector3d d = es.eigenvalues();
  const double lo = 1.0 / (hmax * hmax), hi = 1.0 / (hmin * hmin);
  for (int i = 0; i < 3; ++i) d[i] = std::clamp(d[i], lo, hi);
  const double floor = d.maxCoeff() / (max_aniso * max_aniso);
  for (int i = 0; i < 3; ++i) d[i] = std::max(d[i], floor);
  return rebuild(es.eigenvectors(), d);
}

Mat3 ugawg_linear(const Vec3& x) {
  const double hz = 0.001 + 2.0 * (0.1 - 0.001) * std::abs(x.z() - 0.5);
  Mat3 m = Mat3::Zero();
  m(0, 0) = m(1, 1) = 1.0 / (0.1 * 0.1);
  m(2, 2) = 1.0 / (hz * hz);
  return m;
}

Mat3 ugawg_polar1(const Vec3& x) { return polar_metric(x, false); }
Mat3 ugawg_polar2(const Vec3& x) { return polar_metric(x, true); }

MetricFunction ugawg_metric(const std::string& name) {
  std::string n = name;
  if (n.rfind("ugawg-", 0) == 0) n = n.substr(6);
  if (n == "linear") return ugawg_linear;
  if (n == "polar1" || n == "polar-1") return ugawg_polar1;
  if (n == "polar2" || n == "polar-2") return ugawg_polar2;
  throw InputError("metric '" + name +
                   "' is not an analytic UGAWG metric: accepted ugawg-linear, ugawg-polar1, "
                   "ugawg-polar2");
}

MetricField evaluate_metric(const Mesh& mesh, const MetricFunction& f) {
  MetricField field(mesh.points.size());
  for (size_t i = 0; i < mesh.points.size(); ++i) field[i] = f(mesh.points[i]);
  return field;
}

std::vector<std::pair<std::int32_t, std::int32_t>> tet_edges(const Mesh& mesh) {
  std::vector<std::pair<std::int32_t, std::int32_t>> edges;
  edges.reserve(mesh.tets.size() * 6);
  for (const auto& t : mesh.tets.cells) {
    for (int i = 0; i < 4; ++i) {
      for (int j = i + 1; j < 4; ++j) edges.emplace_back(std::minmax(t[i], t[j]));
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

int apply_gradation(const Mesh& mesh, MetricField& field, double beta, int max_sweeps) {
  if (!(beta >= 1.0)) {
    throw InputError("gradation " + std::to_string(beta) + ": accepted values are >= 1");
  }
  if (field.size() != mesh.points.size()) {
    throw InputError("gradation: metric field has " + std::to_string(field.size()) +
                     " tensors for " + std::to_string(mesh.points.size()) + " points");
  }
  const auto edges = tet_edges(mesh);
  const double lnb = std::log(beta);
  auto propagate = [&](std::int32_t p, std::int32_t q) {
    const Vec3 e = mesh.points[q] - mesh.points[p];
    const double l = metric_norm(field[p], e);
    const double eta = 1.0 / ((1.0 + l * lnb) * (1.0 + l * lnb));
    const Mat3 grown = intersect_metrics(field[q], eta * field[p]);
    const double change = (grown - field[q]).norm() / field[q].norm();
    field[q] = grown;
    return change > tol::kMetricGradationChange;
  };
  int sweeps = 0;
  while (sweeps < max_sweeps) {
    ++sweeps;
    bool changed = false;
    for (const auto& [a, b] : edges) {
      changed |= propagate(a, b);
      changed |= propagate(b, a);
    }
    for (auto it = edges.rbegin(); it != edges.rend(); ++it) {
      changed |= propagate(it->first, it->second);
      changed |= propagate(it->second, it->first);
    }
    if (!changed) break;
  }
  return sweeps;
}

MetricMeshStats metric_mesh_stats(const Mesh& mesh, const MetricField& field) {
  if (field.size() != mesh.points.size()) {
    throw InputError("metric statistics: metric field has " + std::to_string(field.size()) +
                     " tensors for " + std::to_string(mesh.points.size()) + " points");
  }
  MetricMeshStats s;
  const auto edges = tet_edges(mesh);
  s.edges = static_cast<std::int64_t>(edges.size());
  s.tets = static_cast<std::int64_t>(mesh.tets.size());
  s.min_length = std::numeric_limits<double>::infinity();
  s.max_length = 0;
  std::int64_t unit = 0;
  double sum = 0;
  const double lo = 1.0 / std::sqrt(2.0), hi = std::sqrt(2.0);
  for (const auto& [a, b] : edges) {
    const double l = edge_length(mesh.points[a], mesh.points[b], field[a], field[b]);
    s.min_length = std::min(s.min_length, l);
    s.max_length = std::max(s.max_length, l);
    sum += l;
    if (l >= lo && l <= hi) ++unit;
  }
  if (!edges.empty()) {
    s.unit_edge_share = static_cast<double>(unit) / static_cast<double>(edges.size());
    s.mean_length = sum / static_cast<double>(edges.size());
  } else {
    s.min_length = 0;
  }
  std::vector<Mat3> logs(field.size());
  for (size_t i = 0; i < field.size(); ++i) logs[i] = metric_log(field[i]);
  s.min_quality = std::numeric_limits<double>::infinity();
  double qsum = 0;
  for (const auto& t : mesh.tets.cells) {
    const Mat3 m = metric_exp(0.25 * (logs[t[0]] + logs[t[1]] + logs[t[2]] + logs[t[3]]));
    const double q = tet_quality_in_metric(
        {mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]}, m);
    s.min_quality = std::min(s.min_quality, q);
    qsum += q;
  }
  if (!mesh.tets.empty()) {
    s.mean_quality = qsum / static_cast<double>(mesh.tets.size());
  } else {
    s.min_quality = 0;
  }
  return s;
}

}  // namespace octomesh
