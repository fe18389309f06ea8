#include "octree/hermite.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/tolerances.h"

namespace octomesh {

double edge_crossing_parameter(const GridField& field, const Index3& v, int axis, double f0,
                               double f1, double iso) {
  double t = linear_crossing(f0, f1, iso);
  if (field.dense() != nullptr) return t;

  // Bracket [ta, tb] with g(ta) >= 0 (inside side) and g(tb) < 0, g(t) = value(t) - iso, in the
  // signs of the stored samples; interior values come from the exact function.
  const Vec3 p0(static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2]));
  Vec3 dir = Vec3::Zero();
  dir[axis] = 1.0;
  const bool inside0 = is_inside(f0, iso);
  // Orient so that the bracket's "a" end is the inside one.
  double ta = inside0 ? 0.0 : 1.0, tb = inside0 ? 1.0 : 0.0;
  double ga = (inside0 ? f0 : f1) - iso, gb = (inside0 ? f1 : f0) - iso;
  if (!(ga >= 0.0)) ga = 0.0;
  if (!(gb < 0.0)) gb = -std::numeric_limits<double>::min();
  // Iterates: the linear root first, then secant steps through the last two iterates (order
  // 1.6 on a smooth field), or, when that step leaves the bracket, the bracket's regula falsi
  // step (Illinois: the value of an end kept twice in a row is halved); a bisection instead
  // whenever a step is not below half the one before (a kink, a flat stretch, a second root
  // nearby), so the bracket keeps shrinking. At most 2 kHermiteRefineSteps evaluations (one
  // regula falsi and one bisection per step, as the bracket-width rule before it allowed).
  double tn = t, tp = 0.0, gp = 0.0;
  double last_step = std::numeric_limits<double>::infinity();
  bool have_previous = false;
  int last_side = 0;
  auto strictly_inside = [&](double x) { return x > std::min(ta, tb) && x < std::max(ta, tb); };
  for (int step = 0; step < 2 * tol::kHermiteRefineSteps; ++step) {
    if (!strictly_inside(tn)) tn = 0.5 * (ta + tb);
    const double gn = field.value(p0 + tn * dir) - iso;
    if (!std::isfinite(gn)) break;
    if (gn >= 0.0) {
      ta = tn;
      ga = gn;
      if (last_side == -1) gb *= 0.5;
      last_side = -1;
    } else {
      tb = tn;
      gb = gn;
      if (last_side == 1) ga *= 0.5;
      last_side = 1;
    }
    if (gn == 0.0) {
      t = tn;
      break;
    }
    double next = have_previous && gn != gp ? tn - gn * (tn - tp) / (gn - gp) : tn;
    if (!strictly_inside(next)) next = ta + ga / (ga - gb) * (tb - ta);
    const double step_size = std::fabs(next - tn);
    // The estimate would move by less than the width: the root is found.
    if (step_size < tol::kHermiteRefineWidth || std::fabs(tb - ta) < tol::kHermiteRefineWidth) {
      t = next;
      break;
    }
    if (step_size > 0.5 * last_step) next = 0.5 * (ta + tb);
    last_step = step_size;
    t = ta + ga / (ga - gb) * (tb - ta);  // the answer if the evaluations run out
    tp = tn;
    gp = gn;
    have_previous = true;
    tn = next;
  }
  return std::clamp(t, 0.0, 1.0);
}

HermiteSample edge_crossing(const GridField& field, const Index3& v, int axis, double f0, double f1,
                            double iso) {
  const double t = edge_crossing_parameter(field, v, axis, f0, f1, iso);
  HermiteSample h;
  h.point = Vec3(static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2]));
  h.point[axis] += t;
  const Vec3 g = field.gradient(h.point);
  const double len = g.norm();
  h.normal = (len > 0.0 && std::isfinite(len)) ? Vec3(g / len) : Vec3(Vec3::Zero());
  return h;
}

}  // namespace octomesh
