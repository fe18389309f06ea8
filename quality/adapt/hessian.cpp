#include "quality/adapt/hessian.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <string>

#include "common/errors.h"

namespace octomesh {

namespace {

// The 6 second-order monomials of d with the weights of d^T H d / 2, in the order
// (xx, yy, zz, xy, xz, yz).
void quadratic_terms(const Vec3& d, double* out) {
  out[0] = 0.5 * d.x() * d.x();
  out[1] = 0.5 * d.y() * d.y();
  out[2] = 0.5 * d.z() * d.z();
  out[3] = d.x() * d.y();
  out[4] = d.x() * d.z();
  out[5] = d.y() * d.z();
}

Mat3 hessian_of(const double* c) {
  Mat3 h;
  h << c[0], c[3], c[4], c[3], c[1], c[5], c[4], c[5], c[2];
  return h;
}

std::vector<std::vector<std::int32_t>> vertex_neighbors(const Mesh& mesh) {
  std::vector<std::vector<std::int32_t>> nbr(mesh.points.size());
  for (const auto& t : mesh.tets.cells) {
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) {
        if (i != j) nbr[t[i]].push_back(t[j]);
      }
    }
  }
  for (auto& n : nbr) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  return nbr;
}

// Least-squares fit of u(w) - u(v) = g . d + d^T H d / 2 over `pts`; false when rank < 9.
bool fit_vertex(const Mesh& mesh, const std::vector<double>& values, std::int32_t v,
                const std::vector<std::int32_t>& pts, Mat3* h) {
  if (pts.size() < 9) return false;
  const Vec3& x = mesh.points[v];
  double scale = 0;
  for (auto w : pts) scale = std::max(scale, (mesh.points[w] - x).norm());
  if (!(scale > 0)) return false;
  Eigen::MatrixXd a(pts.size(), 9);
  Eigen::VectorXd b(pts.size());
  for (size_t r = 0; r < pts.size(); ++r) {
    const Vec3 d = (mesh.points[pts[r]] - x) / scale;
    a(r, 0) = d.x();
    a(r, 1) = d.y();
    a(r, 2) = d.z();
    double q[6];
    quadratic_terms(d, q);
    for (int c = 0; c < 6; ++c) a(r, 3 + c) = q[c];
    b[r] = values[pts[r]] - values[v];
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() < 9) return false;
  const Eigen::VectorXd c = qr.solve(b);
  *h = hessian_of(c.data() + 3) / (scale * scale);
  return true;
}

}  // namespace

std::vector<Mat3> recover_hessian(const Mesh& mesh, const std::vector<double>& values) {
  if (mesh.tets.empty()) throw InputError("Hessian recovery: the mesh has no tetrahedra");
  if (values.size() != mesh.points.size()) {
    throw InputError("Hessian recovery: " + std::to_string(values.size()) + " values for " +
                     std::to_string(mesh.points.size()) + " points (one per point is accepted)");
  }
  const auto nbr = vertex_neighbors(mesh);
  std::vector<Mat3> out(mesh.points.size(), Mat3::Zero());
  std::vector<std::int32_t> ring;
  for (size_t vi = 0; vi < mesh.points.size(); ++vi) {
    const auto v = static_cast<std::int32_t>(vi);
    if (nbr[v].empty()) continue;
    if (nbr[v].size() >= static_cast<size_t>(kHessianMinPoints) &&
        fit_vertex(mesh, values, v, nbr[v], &out[v])) {
      continue;
    }
    ring = nbr[v];
    for (auto w : nbr[v]) ring.insert(ring.end(), nbr[w].begin(), nbr[w].end());
    std::sort(ring.begin(), ring.end());
    ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
    ring.erase(std::remove(ring.begin(), ring.end(), v), ring.end());
    if (!fit_vertex(mesh, values, v, ring, &out[v])) {
      throw InputError("Hessian recovery: the two rings of point " + std::to_string(v) +
                       " do not determine a quadratic (a degenerate neighbourhood)");
    }
  }
  return out;
}

std::vector<Mat3> image_hessian(const Volume& volume, const std::vector<Vec3>& points,
                                int radius) {
  if (volume.values.empty()) {
    throw InputError("image Hessian: a label image has no intensity (an intensity image is "
                     "accepted)");
  }
  if (radius < 1) {
    throw InputError("image Hessian: window radius " + std::to_string(radius) +
                     ": accepted values are >= 1");
  }
  const auto& g = volume.geometry;
  const int w = 2 * radius + 1;
  for (int a = 0; a < 3; ++a) {
    if (g.dims[a] < w) {
      throw InputError("image Hessian: the image has " + std::to_string(g.dims[a]) +
                       " samples along axis " + std::to_string(a) + ", fewer than the window's " +
                       std::to_string(w));
    }
  }
  // The fit c + g . d + d^T H d / 2 over the window's physical offsets; only H's rows of the
  // pseudo-inverse are kept.
  const Mat3 jac = g.direction * g.spacing.asDiagonal();
  const int n = w * w * w;
  Eigen::MatrixXd a(n, 10);
  int r = 0;
  for (int k = -radius; k <= radius; ++k) {
    for (int j = -radius; j <= radius; ++j) {
      for (int i = -radius; i <= radius; ++i, ++r) {
        const Vec3 d = jac * Vec3(i, j, k);
        a(r, 0) = 1.0;
        a(r, 1) = d.x();
        a(r, 2) = d.y();
        a(r, 3) = d.z();
        double q[6];
        quadratic_terms(d, q);
        for (int c = 0; c < 6; ++c) a(r, 4 + c) = q[c];
      }
    }
  }
  const Eigen::MatrixXd ata = a.transpose() * a;
  const Eigen::MatrixXd pinv = ata.ldlt().solve(a.transpose());  // 10 x n
  const Eigen::MatrixXd rows = pinv.bottomRows(6);
  std::vector<Mat3> out(points.size());
  Eigen::VectorXd u(n);
  for (size_t p = 0; p < points.size(); ++p) {
    const Vec3 idx = g.to_index(points[p]);
    std::int64_t c[3];
    for (int ax = 0; ax < 3; ++ax) {
      const double rounded = std::isfinite(idx[ax]) ? std::round(idx[ax]) : 0.0;
      c[ax] = std::clamp<std::int64_t>(static_cast<std::int64_t>(rounded), radius,
                                       g.dims[ax] - 1 - radius);
    }
    r = 0;
    for (int k = -radius; k <= radius; ++k) {
      for (int j = -radius; j <= radius; ++j) {
        for (int i = -radius; i <= radius; ++i, ++r) {
          u[r] = volume.at(c[0] + i, c[1] + j, c[2] + k);
        }
      }
    }
    const Eigen::VectorXd coef = rows * u;
    out[p] = hessian_of(coef.data());
  }
  return out;
}

std::vector<double> lumped_volumes(const Mesh& mesh) {
  std::vector<double> vol(mesh.points.size(), 0.0);
  for (const auto& t : mesh.tets.cells) {
    const Vec3& p0 = mesh.points[t[0]];
    const double v = std::abs((mesh.points[t[1]] - p0)
                                  .cross(mesh.points[t[2]] - p0)
                                  .dot(mesh.points[t[3]] - p0)) /
                     6.0;
    for (auto id : t) vol[id] += 0.25 * v;
  }
  return vol;
}

double metric_complexity(const Mesh& mesh, const MetricField& field) {
  if (field.size() != mesh.points.size()) {
    throw InputError("metric complexity: " + std::to_string(field.size()) + " tensors for " +
                     std::to_string(mesh.points.size()) + " points");
  }
  const auto vol = lumped_volumes(mesh);
  double c = 0;
  for (size_t i = 0; i < vol.size(); ++i) {
    if (vol[i] > 0) c += vol[i] * std::sqrt(std::max(0.0, field[i].determinant()));
  }
  return c;
}

MetricField lp_metric(const Mesh& mesh, const std::vector<Mat3>& h, const LpOptions& o) {
  if (!(o.complexity > 0) || !std::isfinite(o.complexity)) {
    throw InputError("--complexity " + std::to_string(o.complexity) +
                     ": accepted values are > 0");
  }
  if (!(o.norm >= 1) || !std::isfinite(o.norm)) {
    throw InputError("--norm " + std::to_string(o.norm) + ": accepted values are >= 1");
  }
  if (o.hmin < 0 || o.hmax < 0 || (o.hmin > 0 && o.hmax > 0 && o.hmin > o.hmax)) {
    throw InputError("Lp metric: sizes hmin " + std::to_string(o.hmin) + ", hmax " +
                     std::to_string(o.hmax) + ": need 0 <= hmin <= hmax (0: no bound)");
  }
  if (h.size() != mesh.points.size()) {
    throw InputError("Lp metric: " + std::to_string(h.size()) + " Hessians for " +
                     std::to_string(mesh.points.size()) + " points");
  }
  const auto vol = lumped_volumes(mesh);
  const size_t n = h.size();
  std::vector<Mat3> axes(n);
  std::vector<Eigen::Vector3d> lam(n);
  double lmax = 0;
  for (size_t i = 0; i < n; ++i) {
    Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (h[i] + h[i].transpose()),
                                           Eigen::ComputeEigenvectors);
    axes[i] = es.eigenvectors();
    lam[i] = es.eigenvalues().cwiseAbs();
    if (vol[i] > 0) lmax = std::max(lmax, lam[i].maxCoeff());
  }
  if (!(lmax > 0) || !std::isfinite(lmax)) {
    throw InputError("Lp metric: the Hessian of the field is zero (or not finite) everywhere; "
                     "a field with curvature is needed");
  }
  const double floor = o.eigen_floor * lmax;
  const double p = o.norm;
  // The shape S = det|H|^(-1/(2p+3)) |H| and the unbounded scale D.
  std::vector<Eigen::Vector3d> shape(n);
  double integral = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d l = lam[i].cwiseMax(floor);
    const double det = l.prod();
    shape[i] = l * std::pow(det, -1.0 / (2 * p + 3));
    integral += vol[i] * std::pow(det, p / (2 * p + 3));
  }
  const double lo_eig = o.hmax > 0 ? 1.0 / (o.hmax * o.hmax) : 0.0;
  const double hi_eig = o.hmin > 0 ? 1.0 / (o.hmin * o.hmin) : INFINITY;
  auto bounded = [&](size_t i, double d) {
    return (d * shape[i]).cwiseMax(lo_eig).cwiseMin(hi_eig).eval();
  };
  auto complexity = [&](double d) {
    double c = 0;
    for (size_t i = 0; i < n; ++i) {
      if (vol[i] > 0) c += vol[i] * std::sqrt(bounded(i, d).prod());
    }
    return c;
  };
  const double n_target = o.complexity;
  double d = std::pow(n_target, 2.0 / 3.0) * std::pow(integral, -2.0 / 3.0);
  if (o.hmin > 0 || o.hmax > 0) {
    double total = 0;
    for (auto v : vol) total += v;
    const double cmin = o.hmax > 0 ? total / std::pow(o.hmax, 3) : 0.0;
    const double cmax = o.hmin > 0 ? total / std::pow(o.hmin, 3) : INFINITY;
    if (!(n_target > cmin * (1 + 1e-12)) || !(n_target < cmax * (1 - 1e-12))) {
      throw InputError("--complexity " + std::to_string(n_target) +
                       " is out of reach with these sizes: between " + std::to_string(cmin) +
                       " (all hmax) and " + std::to_string(cmax) + " (all hmin)");
    }
    // C(d) is continuous and non-decreasing; bisection in log d.
    double lo = d, hi = d;
    while (complexity(lo) > n_target) lo *= 0.5;
    while (complexity(hi) < n_target) hi *= 2.0;
    for (int it = 0; it < 200 && hi > lo * (1 + 1e-15); ++it) {
      const double mid = std::sqrt(lo * hi);
      (complexity(mid) < n_target ? lo : hi) = mid;
    }
    d = std::sqrt(lo * hi);
  }
  MetricField out(n);
  for (size_t i = 0; i < n; ++i) {
    out[i] = axes[i] * bounded(i, d).asDiagonal() * axes[i].transpose();
    out[i] = 0.5 * (out[i] + out[i].transpose());
  }
  return out;
}

}  // namespace octomesh
