#include "octree/qef.h"

#include <algorithm>
#include <cmath>

namespace octomesh {

namespace {

// Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations: a = v diag(w) v^T,
// columns of v are the eigenvectors. Zero off-diagonal entries are never rotated, so a block
// structure (zero rows and columns of fixed coordinates) is preserved exactly.
void symmetric_eigen3(double a[3][3], double w[3], double v[3][3]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) v[i][j] = i == j ? 1.0 : 0.0;
  constexpr int kMaxSweeps = 12;
  for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    const double diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
    if (off <= 1e-30 * diag || off == 0.0) break;
    for (int p = 0; p < 2; ++p) {
      for (int q = p + 1; q < 3; ++q) {
        const double apq = a[p][q];
        if (apq == 0.0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * apq);
        const double t =
            (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0);
        const double s = t * c;
        for (int k = 0; k < 3; ++k) {  // a <- a J (columns p, q)
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {  // a <- J^T a (rows p, q)
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        a[p][q] = a[q][p] = 0.0;
        for (int k = 0; k < 3; ++k) {
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
    }
  }
  for (int i = 0; i < 3; ++i) w[i] = a[i][i];
}

// Least-squares y minimising |A y - d|^2 with A's singular values below `threshold` times the
// largest dropped; coordinates with free[c] == false are held at 0 (their columns removed).
// Returns the rank kept.
int truncated_solve(const double a[3][3], const double d[3], const bool free[3], double threshold,
                    double y[3]) {
  double ata[3][3], atd[3];
  for (int i = 0; i < 3; ++i) {
    atd[i] = 0.0;
    for (int k = 0; k < 3; ++k) atd[i] += a[k][i] * d[k];
    if (!free[i]) atd[i] = 0.0;
    for (int j = 0; j < 3; ++j) {
      double s = 0.0;
      for (int k = 0; k < 3; ++k) s += a[k][i] * a[k][j];
      ata[i][j] = (free[i] && free[j]) ? s : 0.0;
    }
  }
  double w[3], v[3][3];
  symmetric_eigen3(ata, w, v);
  const double wmax = std::max({w[0], w[1], w[2], 0.0});
  y[0] = y[1] = y[2] = 0.0;
  if (!(wmax > 0.0)) return 0;
  const double cut = threshold * threshold * wmax;  // eigenvalues are singular values squared
  int rank = 0;
  for (int e = 0; e < 3; ++e) {
    if (!(w[e] > cut) && !(w[e] == wmax)) continue;
    ++rank;
    double proj = 0.0;
    for (int k = 0; k < 3; ++k) proj += v[k][e] * atd[k];
    const double coef = proj / w[e];
    for (int k = 0; k < 3; ++k) y[k] += coef * v[k][e];
  }
  for (int k = 0; k < 3; ++k)
    if (!free[k]) y[k] = 0.0;
  return rank;
}

bool inside_box(const Vec3& x, const Vec3& lo, const Vec3& hi) {
  for (int c = 0; c < 3; ++c)
    if (!(x[c] >= lo[c] && x[c] <= hi[c])) return false;
  return true;
}

Vec3 clamp_box(const Vec3& x, const Vec3& lo, const Vec3& hi) {
  Vec3 r;
  for (int c = 0; c < 3; ++c) r[c] = std::isfinite(x[c]) ? std::clamp(x[c], lo[c], hi[c]) : lo[c];
  return r;
}

}  // namespace

void Qef::add_row(double w0, double w1, double w2, double w3) {
  double w[4] = {w0, w1, w2, w3};
  for (int i = 0; i < 4; ++i) {
    if (w[i] == 0.0) continue;
    const double a = r_[i][i];
    const double b = w[i];
    const double r = std::sqrt(a * a + b * b);
    const double c = a / r;
    const double s = b / r;
    r_[i][i] = r;
    w[i] = 0.0;
    for (int j = i + 1; j < 4; ++j) {
      const double rij = r_[i][j];
      const double wj = w[j];
      r_[i][j] = c * rij + s * wj;
      w[j] = -s * rij + c * wj;
    }
  }
}

void Qef::add(const Vec3& point, const Vec3& normal) {
  ++count_;
  for (int c = 0; c < 3; ++c) mass_[c] += point[c];
  const double len = normal.norm();
  if (!(len > 0.0) || !std::isfinite(len)) return;
  const Vec3 n = normal / len;
  add_row(n[0], n[1], n[2], n.dot(point));
}

void Qef::merge(const Qef& other) {
  count_ += other.count_;
  for (int c = 0; c < 3; ++c) mass_[c] += other.mass_[c];
  for (int i = 0; i < 4; ++i) {
    double row[4] = {0, 0, 0, 0};
    for (int j = i; j < 4; ++j) row[j] = other.r_[i][j];
    add_row(row[0], row[1], row[2], row[3]);
  }
}

Vec3 Qef::mass_point() const {
  if (count_ == 0) return Vec3::Zero();
  return Vec3(mass_[0], mass_[1], mass_[2]) / static_cast<double>(count_);
}

double Qef::error_at(const Vec3& x) const {
  double e = r_[3][3] * r_[3][3];
  for (int i = 0; i < 3; ++i) {
    double row = -r_[i][3];
    for (int j = i; j < 3; ++j) row += r_[i][j] * x[j];
    e += row * row;
  }
  return e;
}

Qef::Solution Qef::solve(const Vec3& lo, const Vec3& hi, double relative_threshold) const {
  if (count_ == 0) {
    const Vec3 centre = 0.5 * (lo + hi);
    return {centre, error_at(centre), 0};
  }
  const Vec3 mass = clamp_box(mass_point(), lo, hi);
  double a[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a[i][j] = j >= i ? r_[i][j] : 0.0;

  // Solve for the offset y from a base point x0: A (x0 + y) ~ b  <=>  A y ~ b - A x0.
  auto solve_from = [&](const Vec3& x0, const bool free[3], int* rank) {
    double d[3];
    for (int i = 0; i < 3; ++i) {
      d[i] = r_[i][3];
      for (int j = i; j < 3; ++j) d[i] -= a[i][j] * x0[j];
    }
    double y[3];
    *rank = truncated_solve(a, d, free, relative_threshold, y);
    return Vec3(x0[0] + y[0], x0[1] + y[1], x0[2] + y[2]);
  };

  const bool all_free[3] = {true, true, true};
  int rank = 0;
  const Vec3 x = solve_from(mass_point(), all_free, &rank);
  if (inside_box(x, lo, hi)) return {x, error_at(x), rank};

  // Active set: fix the coordinates that leave the box on the face they cross, re-solve the rest.
  bool free[3] = {true, true, true};
  Vec3 base = mass;
  Vec3 current = x;
  for (int round = 0; round < 3; ++round) {
    bool changed = false;
    for (int c = 0; c < 3; ++c) {
      if (!free[c]) continue;
      if (!(current[c] >= lo[c]) || !(current[c] <= hi[c])) {
        free[c] = false;
        base[c] = !(current[c] >= lo[c]) ? lo[c] : hi[c];
        changed = true;
      }
    }
    if (!changed) break;
    int sub_rank = 0;
    current = solve_from(base, free, &sub_rank);
  }
  const Vec3 candidates[3] = {clamp_box(current, lo, hi), clamp_box(x, lo, hi), mass};
  Vec3 best = candidates[0];
  double best_error = error_at(best);
  for (int c = 1; c < 3; ++c) {
    const double e = error_at(candidates[c]);
    if (e < best_error) {
      best_error = e;
      best = candidates[c];
    }
  }
  return {best, best_error, rank};
}

}  // namespace octomesh
