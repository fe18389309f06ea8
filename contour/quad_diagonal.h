// The better diagonal of a quad (contour/uniform_dc.h, better_diagonal) written once over a
// number type, so the uniform contourer can decide two quads at a time in the two lanes of an
// SSE2 register. Internal to contour/uniform_dc.cpp and its tests.
//
// Every lane computes exactly what the scalar code computes (IEEE operations lane by lane, the
// same operations in the same order, selects instead of branches), so both give the same choice
// bit for bit; tests/contour_uniform_diagonal.cpp checks the lanes against the scalar function.
#pragma once

#include <cmath>
#include <limits>

#include "volumes/volume.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace octomesh {
namespace quad_diagonal {

// ---- the scalar number type: double, with bool masks --------------------------------------
inline bool both(bool a, bool b) { return a && b; }
inline bool differ(bool a, bool b) { return a != b; }
inline bool negate(bool a) { return !a; }
inline double select(bool m, double a, double b) { return m ? a : b; }
inline bool select(bool m, bool a, bool b) { return m ? a : b; }
inline double square_root(double x) { return std::sqrt(x); }
inline double broadcast(double x, double) { return x; }

#if defined(__SSE2__)
// ---- two doubles in an SSE2 register, with lane masks ---------------------------------------
struct D2 {
  __m128d v;
};
struct M2 {
  __m128d m;  // all ones or all zeros per lane
};
inline D2 operator+(D2 a, D2 b) { return {_mm_add_pd(a.v, b.v)}; }
inline D2 operator-(D2 a, D2 b) { return {_mm_sub_pd(a.v, b.v)}; }
inline D2 operator*(D2 a, D2 b) { return {_mm_mul_pd(a.v, b.v)}; }
inline D2 operator/(D2 a, D2 b) { return {_mm_div_pd(a.v, b.v)}; }
inline D2 operator-(D2 a) { return {_mm_xor_pd(a.v, _mm_set1_pd(-0.0))}; }
inline M2 operator<=(D2 a, D2 b) { return {_mm_cmple_pd(a.v, b.v)}; }
inline M2 operator<(D2 a, D2 b) { return {_mm_cmplt_pd(a.v, b.v)}; }
inline M2 operator>(D2 a, D2 b) { return {_mm_cmpgt_pd(a.v, b.v)}; }
inline M2 both(M2 a, M2 b) { return {_mm_and_pd(a.m, b.m)}; }
inline M2 differ(M2 a, M2 b) { return {_mm_xor_pd(a.m, b.m)}; }
inline M2 negate(M2 a) { return {_mm_xor_pd(a.m, _mm_castsi128_pd(_mm_set1_epi32(-1)))}; }
inline D2 select(M2 m, D2 a, D2 b) {
  return {_mm_or_pd(_mm_and_pd(m.m, a.v), _mm_andnot_pd(m.m, b.v))};
}
inline M2 select(M2 m, M2 a, M2 b) {
  return {_mm_or_pd(_mm_and_pd(m.m, a.m), _mm_andnot_pd(m.m, b.m))};
}
inline D2 square_root(D2 x) { return {_mm_sqrt_pd(x.v)}; }
inline D2 broadcast(double x, D2) { return {_mm_set1_pd(x)}; }
// Lane 0 from x, lane 1 from y.
inline D2 lanes(double x, double y) { return {_mm_set_pd(y, x)}; }
// Bit l: lane l of the mask is set.
inline int lane_bits(M2 m) { return _mm_movemask_pd(m.m); }
#endif

// ---- the algorithm over any of those number types ----------------------------------------
// 3-vectors in Eigen's order of evaluation for Vector3d (cross as MatrixBase::cross; dot and
// squared norm as its vectorised reduction, (x0 y0 + x1 y1) + x2 y2), so scalar results equal
// Eigen's bit for bit.
template <class R>
struct V3 {
  R x, y, z;
};
template <class R>
inline V3<R> sub3(const V3<R>& p, const V3<R>& q) {
  return {p.x - q.x, p.y - q.y, p.z - q.z};
}
template <class R>
inline V3<R> neg3(const V3<R>& u) {
  return {-u.x, -u.y, -u.z};
}
template <class R>
inline R dot3(const V3<R>& u, const V3<R>& v) {
  return u.x * v.x + u.y * v.y + u.z * v.z;
}
template <class R>
inline V3<R> cross3(const V3<R>& u, const V3<R>& v) {
  return {u.y * v.z - u.z * v.y, u.z * v.x - u.x * v.z, u.x * v.y - u.y * v.x};
}
template <class M, class R>
inline V3<R> select3(const M& m, const V3<R>& a, const V3<R>& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}
// std::max(a, b): b when a < b, else a.
template <class R>
inline R max_of(const R& a, const R& b) {
  return select(a < b, b, a);
}

// Cotangent of the smallest angle of the triangle with sides s0 = p1 - p0, s1 = p2 - p1,
// s2 = p0 - p2 (squared lengths l0, l1, l2): the angle opposite the shortest side, at p1 when
// s2 is shortest, else at p2 when s0 is, else at p0. Its two sides are s_apex and -s_(apex-1):
// cot = dot / |cross| of those (larger cot = smaller angle), +inf for a degenerate triangle.
template <class R>
inline R min_angle_cot(const V3<R>& s0, const V3<R>& s1, const V3<R>& s2, const R& l0,
                       const R& l1, const R& l2) {
  const auto at1 = both(l2 <= l1, l2 <= l0);
  const auto at2 = both(negate(at1), both(l0 <= l1, l0 <= l2));
  const V3<R> x = select3(at1, s1, select3(at2, s2, s0));
  const V3<R> y = select3(at1, s0, select3(at2, s1, s2));
  // (x, -y): the cross and dot of (x, y) negated (exactly); the norm does not change.
  const V3<R> n = cross3(x, y);
  const R cr = square_root(dot3(n, n));
  const R dot = -dot3(x, y);
  const R zero = broadcast(0.0, cr);
  return select(cr > zero, dot / cr, broadcast(std::numeric_limits<double>::infinity(), cr));
}

// The diagonal to split quad (a, b, c, d) along, as better_diagonal: set for b-d, clear for
// a-c. A diagonal whose two triangles fold (normals at more than 90 degrees) is avoided when the
// other does not fold; otherwise the larger minimum angle wins (ties: a-c). The quad's six side
// and diagonal vectors are formed once and shared by its four triangles; a vector enters with
// its sign reversed where a triangle runs it the other way (negation is exact), so every value
// is the one of the per-triangle formula.
template <class R>
inline auto choose(const V3<R>& a, const V3<R>& b, const V3<R>& c, const V3<R>& d) {
  const V3<R> ab = sub3(b, a), bc = sub3(c, b), cd = sub3(d, c), da = sub3(a, d),
              ac = sub3(c, a), bd = sub3(d, b);
  // Folds: normals (b - a) x (c - a), (c - a) x (d - a), (b - a) x (d - a), (c - b) x (d - b).
  const V3<R> ad = neg3(da);
  const R zero = broadcast(0.0, ab.x);
  const auto fold0 = negate(dot3(cross3(ab, ac), cross3(ac, ad)) > zero);
  const auto fold1 = negate(dot3(cross3(ab, ad), cross3(bc, bd)) > zero);
  const R lab = dot3(ab, ab), lbc = dot3(bc, bc), lcd = dot3(cd, cd), lda = dot3(da, da),
          lac = dot3(ac, ac), lbd = dot3(bd, bd);
  // Sides: abc (ab, bc, -ac), acd (ac, cd, da), abd (ab, bd, da), bcd (bc, cd, -bd).
  const V3<R> ca = neg3(ac), db = neg3(bd);
  const R cot0 = max_of(min_angle_cot(ab, bc, ca, lab, lbc, lac),
                        min_angle_cot(ac, cd, da, lac, lcd, lda));
  const R cot1 = max_of(min_angle_cot(ab, bd, da, lab, lbd, lda),
                        min_angle_cot(bc, cd, db, lbc, lcd, lbd));
  return select(differ(fold0, fold1), fold0, cot1 < cot0);
}

inline V3<double> v3(const Vec3& p) { return {p[0], p[1], p[2]}; }

#if defined(__SSE2__)
// Point p in lane 0, q in lane 1.
inline V3<D2> v3(const Vec3& p, const Vec3& q) {
  return {lanes(p[0], q[0]), lanes(p[1], q[1]), lanes(p[2], q[2])};
}
#endif

}  // namespace quad_diagonal
}  // namespace octomesh
