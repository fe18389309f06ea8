#include "quality/predicates.h"

#include <gmpxx.h>

#include <cmath>
#include <cstdint>
#include <limits>

namespace octomesh {
namespace {

// Half an ulp of 1.0 (Shewchuk's epsilon for round-to-nearest doubles).
constexpr double kEps = std::numeric_limits<double>::epsilon() * 0.5;
// Shewchuk's static relative bounds for the double evaluation of the determinants below.
constexpr double kOrient2dBound = (3.0 + 16.0 * kEps) * kEps;
constexpr double kOrient3dBound = (7.0 + 56.0 * kEps) * kEps;
// Absolute slack covering gradual underflow in the products (each loses at most 2^-1075).
constexpr double kUnderflowSlack = 1e-300;

// Writes the n doubles in `in` as integers scaled by one common power of two 2^-k (k chosen so
// that every input becomes an integer). Orientation determinants are homogeneous in the inputs'
// differences, so the common positive factor does not change any sign.
void to_scaled_integers(const double* in, int n, mpz_class* out) {
  long mantissa[12];
  int exponent[12];
  int min_exponent = std::numeric_limits<int>::max();
  for (int i = 0; i < n; ++i) {
    int e = 0;
    const double f = std::frexp(in[i], &e);
    mantissa[i] = static_cast<long>(std::ldexp(f, 53));  // exact: |f| < 1 has at most 53 bits
    exponent[i] = e - 53;
    if (mantissa[i] != 0 && exponent[i] < min_exponent) min_exponent = exponent[i];
  }
  for (int i = 0; i < n; ++i) {
    out[i] = mantissa[i];
    if (mantissa[i] != 0)
      mpz_mul_2exp(out[i].get_mpz_t(), out[i].get_mpz_t(),
                   static_cast<mp_bitcnt_t>(exponent[i] - min_exponent));
  }
}

int orient3d_exact(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const double in[12] = {a.x(), a.y(), a.z(), b.x(), b.y(), b.z(),
                         c.x(), c.y(), c.z(), d.x(), d.y(), d.z()};
  mpz_class v[12];
  to_scaled_integers(in, 12, v);
  const mpz_class ux = v[3] - v[0], uy = v[4] - v[1], uz = v[5] - v[2];
  const mpz_class wx = v[6] - v[0], wy = v[7] - v[1], wz = v[8] - v[2];
  const mpz_class tx = v[9] - v[0], ty = v[10] - v[1], tz = v[11] - v[2];
  const mpz_class det =
      tx * (uy * wz - uz * wy) + ty * (uz * wx - ux * wz) + tz * (ux * wy - uy * wx);
  return sgn(det);
}

int orient2d_exact(const double a[2], const double b[2], const double c[2]) {
  const double in[6] = {a[0], a[1], b[0], b[1], c[0], c[1]};
  mpz_class v[6];
  to_scaled_integers(in, 6, v);
  const mpz_class det = (v[0] - v[4]) * (v[3] - v[5]) - (v[1] - v[5]) * (v[2] - v[4]);
  return sgn(det);
}

// Double evaluation of the orient2d determinant and its forward error bound.
void orient2d_filtered(const double a[2], const double b[2], const double c[2], double* det,
                       double* bound) {
  const double left = (a[0] - c[0]) * (b[1] - c[1]);
  const double right = (a[1] - c[1]) * (b[0] - c[0]);
  *det = left - right;
  *bound = kOrient2dBound * (std::fabs(left) + std::fabs(right)) + kUnderflowSlack;
}

void project(const Vec3& p, int axis, double out[2]) {
  out[0] = p[(axis + 1) % 3];
  out[1] = p[(axis + 2) % 3];
}

// The three normal components of (b - a) x (c - a), exactly.
void exact_normal(const Vec3& a, const Vec3& b, const Vec3& c, mpz_class n[3]) {
  const double in[9] = {a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), c.x(), c.y(), c.z()};
  mpz_class v[9];
  to_scaled_integers(in, 9, v);
  const mpz_class ux = v[3] - v[0], uy = v[4] - v[1], uz = v[5] - v[2];
  const mpz_class wx = v[6] - v[0], wy = v[7] - v[1], wz = v[8] - v[2];
  n[0] = uy * wz - uz * wy;
  n[1] = uz * wx - ux * wz;
  n[2] = ux * wy - uy * wx;
}

}  // namespace

int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const double ux = b.x() - a.x(), uy = b.y() - a.y(), uz = b.z() - a.z();
  const double wx = c.x() - a.x(), wy = c.y() - a.y(), wz = c.z() - a.z();
  const double tx = d.x() - a.x(), ty = d.y() - a.y(), tz = d.z() - a.z();
  const double p1 = uy * wz, p2 = uz * wy;
  const double p3 = uz * wx, p4 = ux * wz;
  const double p5 = ux * wy, p6 = uy * wx;
  const double det = tx * (p1 - p2) + ty * (p3 - p4) + tz * (p5 - p6);
  const double permanent = (std::fabs(p1) + std::fabs(p2)) * std::fabs(tx) +
                           (std::fabs(p3) + std::fabs(p4)) * std::fabs(ty) +
                           (std::fabs(p5) + std::fabs(p6)) * std::fabs(tz);
  const double bound = kOrient3dBound * permanent + kUnderflowSlack;
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return orient3d_exact(a, b, c, d);
}

int orient2d(const double a[2], const double b[2], const double c[2]) {
  double det = 0.0, bound = 0.0;
  orient2d_filtered(a, b, c, &det, &bound);
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return orient2d_exact(a, b, c);
}

int orient2d_projected(const Vec3& a, const Vec3& b, const Vec3& c, int axis) {
  double pa[2], pb[2], pc[2];
  project(a, axis, pa);
  project(b, axis, pb);
  project(c, axis, pc);
  return orient2d(pa, pb, pc);
}

int dominant_normal_axis(const Vec3& a, const Vec3& b, const Vec3& c) {
  double value[3], bound[3];
  for (int axis = 0; axis < 3; ++axis) {
    double pa[2], pb[2], pc[2];
    project(a, axis, pa);
    project(b, axis, pb);
    project(c, axis, pc);
    orient2d_filtered(pa, pb, pc, &value[axis], &bound[axis]);
  }
  // Filter: an axis whose lower bound beats every other axis' upper bound is the strict maximum.
  for (int axis = 0; axis < 3; ++axis) {
    const double low = std::fabs(value[axis]) - bound[axis];
    bool wins = low > 0.0;
    for (int other = 0; other < 3 && wins; ++other) {
      if (other != axis && !(low > std::fabs(value[other]) + bound[other])) wins = false;
    }
    if (wins) return axis;
  }
  mpz_class n[3];
  exact_normal(a, b, c, n);
  if (sgn(n[0]) == 0 && sgn(n[1]) == 0 && sgn(n[2]) == 0) return 2;
  int best = 0;
  for (int axis = 1; axis < 3; ++axis) {
    if (mpz_cmpabs(n[axis].get_mpz_t(), n[best].get_mpz_t()) > 0) best = axis;
  }
  return best;
}

bool collinear(const Vec3& a, const Vec3& b, const Vec3& c) {
  for (int axis = 0; axis < 3; ++axis) {
    if (orient2d_projected(a, b, c, axis) != 0) return false;
  }
  return true;
}

bool strictly_inside_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  int axis = -1;
  for (int i = 0; i < 3; ++i) {
    if (a[i] != b[i]) {
      axis = i;
      break;
    }
  }
  if (axis < 0 || !collinear(p, a, b)) return false;
  const double lo = std::fmin(a[axis], b[axis]);
  const double hi = std::fmax(a[axis], b[axis]);
  return p[axis] > lo && p[axis] < hi;
}

bool strictly_inside_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  if (orient3d(a, b, c, p) != 0) return false;
  const int axis = dominant_normal_axis(a, b, c);
  const int s = orient2d_projected(a, b, c, axis);
  if (s == 0) return false;
  return orient2d_projected(a, b, p, axis) == s && orient2d_projected(b, c, p, axis) == s &&
         orient2d_projected(c, a, p, axis) == s;
}

}  // namespace octomesh
