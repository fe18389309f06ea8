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
using detail::kUnderflowSlack;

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

// ---- floating-point expansions (Shewchuk 1997, sections 2.3 to 2.6) ------------------------
// An expansion is a sum of doubles, stored by increasing magnitude without zeros, whose
// components do not overlap; its sign is the sign of its largest component. The operations below
// are exact for round-to-nearest-even doubles as long as no product underflows or overflows;
// the callers guarantee that by bounding the magnitudes of their inputs.

// a + b = sum + err exactly.
inline void two_sum(double a, double b, double& sum, double& err) {
  sum = a + b;
  const double b_virtual = sum - a;
  const double a_virtual = sum - b_virtual;
  err = (a - a_virtual) + (b - b_virtual);
}

// The same when |a| >= |b| (or a == 0).
inline void fast_two_sum(double a, double b, double& sum, double& err) {
  sum = a + b;
  err = b - (sum - a);
}

// a - b, and whether the rounded difference is exact.
inline bool exact_difference(double a, double b, double& diff) {
  diff = a - b;
  const double b_virtual = a - diff;
  const double a_virtual = diff + b_virtual;
  return (a - a_virtual) + (b_virtual - b) == 0.0;
}

// a * b = product + err exactly (the fused multiply-add rounds once).
inline void two_product(double a, double b, double& product, double& err) {
  product = a * b;
  err = std::fma(a, b, -product);
}

// h = e + f (lengths m, n; h has room for m + n). Returns the length of h (>= 1; h = {0} for a
// zero sum).
int expansion_sum(const double* e, int m, const double* f, int n, double* h) {
  // Merge by magnitude, then carry the running sum upwards (Fast-Expansion-Sum).
  double g[32];
  int i = 0, j = 0, k = 0;
  while (i < m && j < n) g[k++] = std::fabs(f[j]) < std::fabs(e[i]) ? f[j++] : e[i++];
  while (i < m) g[k++] = e[i++];
  while (j < n) g[k++] = f[j++];
  int length = 0;
  if (k == 0) {
    h[0] = 0.0;
    return 1;
  }
  double q = g[0];
  int next = 1;
  if (k > 1) {
    double err = 0.0;
    fast_two_sum(g[1], q, q, err);
    if (err != 0.0) h[length++] = err;
    next = 2;
  }
  for (; next < k; ++next) {
    double err = 0.0;
    two_sum(q, g[next], q, err);
    if (err != 0.0) h[length++] = err;
  }
  if (q != 0.0 || length == 0) h[length++] = q;
  return length;
}

// h = e * b (length m; h has room for 2 m). Returns the length of h.
int scale_expansion(const double* e, int m, double b, double* h) {
  int length = 0;
  double q = 0.0, err = 0.0;
  two_product(e[0], b, q, err);
  if (err != 0.0) h[length++] = err;
  for (int i = 1; i < m; ++i) {
    double product = 0.0, product_err = 0.0, sum = 0.0;
    two_product(e[i], b, product, product_err);
    two_sum(q, product_err, sum, err);
    if (err != 0.0) h[length++] = err;
    fast_two_sum(product, sum, q, err);
    if (err != 0.0) h[length++] = err;
  }
  if (q != 0.0 || length == 0) h[length++] = q;
  return length;
}

int expansion_sign(const double* e, int m) { return (e[m - 1] > 0.0) - (e[m - 1] < 0.0); }

// x y - z w exactly, as an expansion of at most 4 components in h.
int two_by_two(double x, double y, double z, double w, double* h) {
  double p[2], q[2];
  two_product(x, y, p[1], p[0]);
  two_product(z, w, q[1], q[0]);
  q[0] = -q[0];
  q[1] = -q[1];
  const double* pp = p[0] == 0.0 ? p + 1 : p;
  const double* qq = q[0] == 0.0 ? q + 1 : q;
  return expansion_sum(pp, p[0] == 0.0 ? 1 : 2, qq, q[0] == 0.0 ? 1 : 2, h);
}

// Magnitudes for which the expansion arithmetic below is exact: a nonzero double of magnitude at
// least 2^-250 is a multiple of 2^-302, so every component of a product of three of them, and
// every sum of such components, is a multiple of 2^-906 (a normal double when nonzero), and
// nothing reaches the overflow threshold.
constexpr double kExpansionMin = 0x1p-250;
constexpr double kExpansionMax = 0x1p+250;

bool expansion_safe(double v) {
  const double m = std::fabs(v);
  return m == 0.0 || (m >= kExpansionMin && m <= kExpansionMax);
}

// Exact sign of the orient3d determinant from the differences u = b - a, w = c - a, t = d - a
// when those are exact doubles of safe magnitude; returns 2 when they are not.
int orient3d_expansion(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  double v[9];
  for (int k = 0; k < 3; ++k) {
    if (!exact_difference(b[k], a[k], v[k]) || !exact_difference(c[k], a[k], v[3 + k]) ||
        !exact_difference(d[k], a[k], v[6 + k]))
      return 2;
  }
  for (const double x : v) {
    if (!expansion_safe(x)) return 2;
  }
  const double ux = v[0], uy = v[1], uz = v[2], wx = v[3], wy = v[4], wz = v[5];
  const double tx = v[6], ty = v[7], tz = v[8];
  double minor[4], s1[8], s2[8], s3[8], s12[16], det[24];
  int n = two_by_two(uy, wz, uz, wy, minor);
  const int n1 = scale_expansion(minor, n, tx, s1);
  n = two_by_two(uz, wx, ux, wz, minor);
  const int n2 = scale_expansion(minor, n, ty, s2);
  n = two_by_two(ux, wy, uy, wx, minor);
  const int n3 = scale_expansion(minor, n, tz, s3);
  const int n12 = expansion_sum(s1, n1, s2, n2, s12);
  const int nd = expansion_sum(s12, n12, s3, n3, det);
  return expansion_sign(det, nd);
}

// The same for orient2d: (a - c) x (b - c).
int orient2d_expansion(const double a[2], const double b[2], const double c[2]) {
  double v[4];
  if (!exact_difference(a[0], c[0], v[0]) || !exact_difference(a[1], c[1], v[1]) ||
      !exact_difference(b[0], c[0], v[2]) || !exact_difference(b[1], c[1], v[3]))
    return 2;
  for (const double x : v) {
    if (!expansion_safe(x)) return 2;
  }
  double det[4];
  const int n = two_by_two(v[0], v[3], v[1], v[2], det);
  return expansion_sign(det, n);
}

int orient3d_exact(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  // Four points in one plane of constant coordinate (flat parts of meshes on a grid).
  for (int k = 0; k < 3; ++k) {
    if (a[k] == b[k] && a[k] == c[k] && a[k] == d[k]) return 0;
  }
  const int e = orient3d_expansion(a, b, c, d);
  if (e != 2) return e;
  const double in[12] = {a.x(), a.y(), a.z(), b.x(), b.y(), b.z(),
                         c.x(), c.y(), c.z(), d.x(), d.y(), d.z()};
  Int128 small[12];
  mpz_class big[12];
  return to_scaled_integers(in, small, big) ? orient3d_sign(small) : orient3d_sign(big);
}

int orient2d_exact(const double a[2], const double b[2], const double c[2]) {
  for (int k = 0; k < 2; ++k) {
    if (a[k] == b[k] && a[k] == c[k]) return 0;
  }
  const int e = orient2d_expansion(a, b, c);
  if (e != 2) return e;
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

namespace detail {

int orient3d_exact_sign(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return orient3d_exact(a, b, c, d);
}

}  // namespace detail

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
