#include "quality/predicates.h"

#include <gmpxx.h>

#include <algorithm>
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

// Exact integer arithmetic wide enough for the determinants of 40-bit inputs: 3 x 41-bit factors
// and a sum of 6 terms need 126 bits. (__extension__ keeps -Wpedantic quiet about __int128.)
__extension__ typedef __int128 Int128;
constexpr int kSmallBits = 40;

int sign_of(Int128 v) { return (v > 0) - (v < 0); }
int sign_of(const mpz_class& v) { return sgn(v); }

// The n doubles of `in` as integers times one common power of two (2^k, k the smallest exponent
// of the inputs' odd mantissas). Orientation determinants are homogeneous in the inputs'
// differences, so the common positive factor does not change any sign. Fills `small` and returns
// true when every scaled value fits in kSmallBits bits (grid-like data: the common case of exact
// degeneracy); otherwise fills `big`.
template <int N>
bool to_scaled_integers(const double (&in)[N], Int128 (&small)[N], mpz_class (&big)[N]) {
  long mantissa[N];
  int exponent[N];
  int min_exponent = std::numeric_limits<int>::max();
  for (int i = 0; i < N; ++i) {
    int e = 0;
    const double f = std::frexp(in[i], &e);
    mantissa[i] = static_cast<long>(std::ldexp(f, 53));  // exact: |f| < 1 has at most 53 bits
    exponent[i] = e - 53;
    if (mantissa[i] != 0) {
      const int zeros = __builtin_ctzl(static_cast<unsigned long>(mantissa[i]));
      mantissa[i] >>= zeros;  // arithmetic shift of an exact multiple of 2^zeros
      exponent[i] += zeros;
      min_exponent = std::min(min_exponent, exponent[i]);
    }
  }
  bool fits = true;
  for (int i = 0; i < N && fits; ++i) {
    if (mantissa[i] == 0) continue;
    const int shift = exponent[i] - min_exponent;
    const unsigned long magnitude =
        static_cast<unsigned long>(mantissa[i] < 0 ? -mantissa[i] : mantissa[i]);
    const int bits = 64 - __builtin_clzl(magnitude);
    fits = shift + bits <= kSmallBits;
  }
  for (int i = 0; i < N; ++i) {
    const int shift = mantissa[i] == 0 ? 0 : exponent[i] - min_exponent;
    if (fits) {
      small[i] = static_cast<Int128>(mantissa[i]) * (static_cast<Int128>(1) << shift);
    } else {
      big[i] = mantissa[i];
      if (shift > 0) {
        mpz_mul_2exp(big[i].get_mpz_t(), big[i].get_mpz_t(), static_cast<mp_bitcnt_t>(shift));
      }
    }
  }
  return fits;
}

template <typename T>
int orient3d_sign(const T (&v)[12]) {
  const T ux = v[3] - v[0], uy = v[4] - v[1], uz = v[5] - v[2];
  const T wx = v[6] - v[0], wy = v[7] - v[1], wz = v[8] - v[2];
  const T tx = v[9] - v[0], ty = v[10] - v[1], tz = v[11] - v[2];
  const T det = tx * (uy * wz - uz * wy) + ty * (uz * wx - ux * wz) + tz * (ux * wy - uy * wx);
  return sign_of(det);
}

template <typename T>
int orient2d_sign(const T (&v)[6]) {
  const T det = (v[0] - v[4]) * (v[3] - v[5]) - (v[1] - v[5]) * (v[2] - v[4]);
  return sign_of(det);
}

int orient3d_exact(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const double in[12] = {a.x(), a.y(), a.z(), b.x(), b.y(), b.z(),
                         c.x(), c.y(), c.z(), d.x(), d.y(), d.z()};
  Int128 small[12];
  mpz_class big[12];
  return to_scaled_integers(in, small, big) ? orient3d_sign(small) : orient3d_sign(big);
}

int orient2d_exact(const double a[2], const double b[2], const double c[2]) {
  const double in[6] = {a[0], a[1], b[0], b[1], c[0], c[1]};
  Int128 small[6];
  mpz_class big[6];
  return to_scaled_integers(in, small, big) ? orient2d_sign(small) : orient2d_sign(big);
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

// The three normal components of (b - a) x (c - a), exactly, in T.
template <typename T>
void normal_of(const T (&v)[9], T (&n)[3]) {
  const T ux = v[3] - v[0], uy = v[4] - v[1], uz = v[5] - v[2];
  const T wx = v[6] - v[0], wy = v[7] - v[1], wz = v[8] - v[2];
  n[0] = uy * wz - uz * wy;
  n[1] = uz * wx - ux * wz;
  n[2] = ux * wy - uy * wx;
}

template <typename T, typename Abs>
int dominant_of(const T (&n)[3], Abs abs_compare) {
  if (sign_of(n[0]) == 0 && sign_of(n[1]) == 0 && sign_of(n[2]) == 0) return 2;
  int best = 0;
  for (int axis = 1; axis < 3; ++axis) {
    if (abs_compare(n[axis], n[best]) > 0) best = axis;
  }
  return best;
}

// Exact dominant axis of the normal of (a, b, c); ties go to the lowest axis.
int dominant_axis_exact(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double in[9] = {a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), c.x(), c.y(), c.z()};
  Int128 small[9];
  mpz_class big[9];
  if (to_scaled_integers(in, small, big)) {
    Int128 n[3];
    normal_of(small, n);
    return dominant_of(n, [](Int128 x, Int128 y) {
      const Int128 ax = x < 0 ? -x : x, ay = y < 0 ? -y : y;
      return (ax > ay) - (ax < ay);
    });
  }
  mpz_class n[3];
  normal_of(big, n);
  return dominant_of(n, [](const mpz_class& x, const mpz_class& y) {
    return mpz_cmpabs(x.get_mpz_t(), y.get_mpz_t());
  });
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
  return dominant_axis_exact(a, b, c);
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

int hex_orientation(const std::array<Vec3, 8>& corners) {
  int result = 1;
  for (const auto& t : kHexCornerTets) {
    const int s = orient3d(corners[t[0]], corners[t[1]], corners[t[2]], corners[t[3]]);
    if (s < 0) return -1;
    if (s == 0) result = 0;
  }
  return result;
}

}  // namespace octomesh
