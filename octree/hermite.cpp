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
  int last_side = 0;  // Illinois: halve the stale end's value when one end is kept twice
  for (int step = 0; step < tol::kHermiteRefineSteps; ++step) {
    const double width = std::fabs(tb - ta);
    if (width < tol::kHermiteRefineWidth) break;
    double tn = ta + ga / (ga - gb) * (tb - ta);
    if (!(std::fabs(tn - ta) > 0.0) || !(std::fabs(tn - tb) > 0.0) || !std::isfinite(tn))
      tn = 0.5 * (ta + tb);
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
    t = ga == 0.0 ? ta : ta + ga / (ga - gb) * (tb - ta);
    if (std::fabs(tb - ta) > 0.5 * width) {
      // Slow progress: one bisection step keeps the bracket shrinking geometrically.
      const double tm = 0.5 * (ta + tb);
      const double gm = field.value(p0 + tm * dir) - iso;
      if (!std::isfinite(gm)) break;
      if (gm >= 0.0) {
        ta = tm;
        ga = gm;
      } else {
        tb = tm;
        gb = gm;
      }
      last_side = 0;
      t = ga == 0.0 ? ta : ta + ga / (ga - gb) * (tb - ta);
    }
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
