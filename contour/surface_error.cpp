#include "contour/surface_error.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/errors.h"

namespace octomesh {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kBisections = 32;  // a step of 1/8 voxel down to 3e-11 voxel

// Marks the points faces use; throws on an index outside the point array.
std::vector<char> used_points(const Mesh& mesh) {
  std::vector<char> used(mesh.points.size(), 0);
  const auto n = static_cast<std::int64_t>(mesh.points.size());
  auto mark = [&](const auto& cells, const char* kind) {
    for (std::size_t c = 0; c < cells.size(); ++c) {
      for (const std::int32_t v : cells[c]) {
        if (v < 0 || v >= n) {
          throw InputError(std::string("surface error: ") + kind + " " + std::to_string(c) +
                           " refers to point " + std::to_string(v) + ", outside [0, " +
                           std::to_string(n) + ")");
        }
        used[static_cast<std::size_t>(v)] = 1;
      }
    }
  };
  mark(mesh.tris.cells, "triangle");
  mark(mesh.quads.cells, "quad");
  return used;
}

// The physical positions where the error is sampled: used points, then face centroids.
std::vector<Vec3> sample_positions(const Mesh& mesh) {
  const std::vector<char> used = used_points(mesh);
  std::vector<Vec3> at;
  at.reserve(mesh.points.size() + mesh.tris.size() + mesh.quads.size());
  for (std::size_t i = 0; i < mesh.points.size(); ++i) {
    if (used[i]) at.push_back(mesh.points[i]);
  }
  for (const auto& t : mesh.tris.cells) {
    at.push_back((mesh.points[t[0]] + mesh.points[t[1]] + mesh.points[t[2]]) / 3.0);
  }
  for (const auto& q : mesh.quads.cells) {
    at.push_back((mesh.points[q[0]] + mesh.points[q[1]] + mesh.points[q[2]] + mesh.points[q[3]]) /
                 4.0);
  }
  return at;
}

// The field minus iso, -infinity (outside) beyond half a voxel past the grid.
class Signed {
 public:
  Signed(const GridField& f, double iso) : f_(f), iso_(iso) {
    for (int a = 0; a < 3; ++a)
      hi_[a] = static_cast<double>(f.geometry().dims[static_cast<std::size_t>(a)]) - 0.5;
  }
  double operator()(const Vec3& p) const {
    for (int a = 0; a < 3; ++a)
      if (!(p[a] >= -0.5 && p[a] <= hi_[a])) return -kInf;
    return f_.value(p) - iso_;
  }

 private:
  const GridField& f_;
  double iso_;
  Vec3 hi_;
};

// The distance along unit direction u from p to the first sign change (p's side: `in`), if it is
// below `limit`; otherwise `limit`. The line is marched in steps, the last one ending at `end`
// (a point known to be across, such as a grid vertex of the other sign: `end_point`, when given,
// is that point, evaluated as it is rather than as p + end u, since the other side may be a
// set as thin as the point itself), then bisected.
double first_crossing(const Signed& g, const Vec3& p, const Vec3& u, bool in, double limit,
                      double end = kInf, const Vec3* end_point = nullptr) {
  double lo = 0.0;
  while (lo < limit) {
    const double t = std::min(lo + kSurfaceErrorStep, end);
    const Vec3 at = t >= end && end_point != nullptr ? *end_point : p + t * u;
    if ((g(at) >= 0.0) != in) {
      double hi = t;
      for (int k = 0; k < kBisections; ++k) {
        const double mid = 0.5 * (lo + hi);
        if ((g(p + mid * u) >= 0.0) == in) {
          lo = mid;
        } else {
          hi = mid;
        }
      }
      return std::min(limit, 0.5 * (lo + hi));
    }
    if (t >= end) break;
    lo = t;
  }
  return limit;
}

// The line searches' nearest crossing q is only the nearest on their lines; the nearest point of
// the isosurface is where p - q is normal to it. From q: step to p's projection on q's tangent
// plane, back onto the surface by Newton steps along the gradient, while that gets closer to p
// (halving the tangential step when it does not). A point counts as on the surface only when the
// field changes sign within kFootPointBracket of it along its gradient, and the distance returned
// includes that bracket, so the result stays an upper bound of the true distance.
constexpr double kFootPointBracket = 1e-6;  // voxels
constexpr int kFootPointIterations = 24;
constexpr size_t kFootPointStarts = 4;

bool on_surface(const Signed& g, const GridField& field, const Vec3& q) {
  const Vec3 grad = field.gradient(q);
  const double s = grad.norm();
  if (!(s > 0.0) || !std::isfinite(s)) return false;
  const Vec3 n = grad / s;
  return (g(q + kFootPointBracket * n) >= 0.0) != (g(q - kFootPointBracket * n) >= 0.0);
}

// Newton steps from x onto {g = 0}; false when they do not converge to within the bracket.
bool newton_onto_surface(const Signed& g, const GridField& field, Vec3& x) {
  double gap = g(x);
  for (int step = 0; step < 12; ++step) {
    if (!std::isfinite(gap)) return false;
    if (on_surface(g, field, x)) return true;
    const Vec3 grad = field.gradient(x);
    const double g2 = grad.squaredNorm();
    if (!(g2 > 0.0)) return false;
    x -= (gap / g2) * grad;
    gap = g(x);
  }
  return on_surface(g, field, x);
}

double foot_point_distance(const Signed& g, const GridField& field, const Vec3& p, Vec3 q,
                           Vec3* foot) {
  if (!newton_onto_surface(g, field, q)) return kInf;
  double best = (p - q).norm() + kFootPointBracket;
  double step = 1.0;
  for (int it = 0; it < kFootPointIterations && step > 1e-3; ++it) {
    const Vec3 grad = field.gradient(q);
    const double s = grad.norm();
    if (!(s > 0.0) || !std::isfinite(s)) break;
    const Vec3 n = grad / s;
    const Vec3 r = p - q;
    const Vec3 tangential = r - r.dot(n) * n;
    if (tangential.norm() < 1e-9) break;
    Vec3 x = q + step * tangential;
    if (newton_onto_surface(g, field, x) && (p - x).norm() + kFootPointBracket < best) {
      q = x;
      best = (p - x).norm() + kFootPointBracket;
    } else {
      step *= 0.5;
    }
  }
  *foot = q;
  return best;
}

const std::array<Vec3, 13>& lattice_directions() {
  static const std::array<Vec3, 13> dirs = [] {
    std::array<Vec3, 13> d;
    int n = 0;
    for (int z = -1; z <= 1; ++z)
      for (int y = -1; y <= 1; ++y)
        for (int x = -1; x <= 1; ++x) {
          // One of each opposite pair: the first nonzero coordinate positive.
          const int first = x != 0 ? x : y != 0 ? y : z;
          if (first <= 0) continue;
          d[static_cast<std::size_t>(n++)] =
              Vec3(double(x), double(y), double(z)).normalized();
        }
    return d;
  }();
  return dirs;
}

}  // namespace

namespace {

double search_isosurface(const GridField& field, double iso, const Vec3& p, bool* zero_gradient,
                         Vec3* nearest) {
  const Signed g(field, iso);
  const double v = g(p);
  const bool in = v >= 0.0;
  const Vec3 grad = field.gradient(p);
  const double slope = grad.norm();
  if (zero_gradient != nullptr) *zero_gradient = !(slope > 0.0);
  *nearest = p;
  if (v == 0.0) return 0.0;
  double best = kSurfaceErrorSearchRadius;
  // Every crossing that was the nearest when found (so the last is the nearest of all).
  std::vector<Vec3> found;
  auto search = [&](const Vec3& u, double end = kInf, const Vec3* end_point = nullptr) {
    const double d = first_crossing(g, p, u, in, best, end, end_point);
    if (d < best) {
      best = d;
      found.push_back(p + d * u);
    }
  };
  if (slope > 0.0 && std::isfinite(slope)) {
    const Vec3 u = grad / slope;
    search(in ? -u : u);  // down the slope first
    search(in ? u : -u);
  }
  if (best > 2.0 * kSurfaceErrorStep) {
    for (const Vec3& u : lattice_directions()) {
      search(u);
      search(-u);
    }
    // The segments to the 4 x 4 x 4 grid vertices around p that lie on the other side: each
    // holds a crossing, even where the surface is a single point (a sample equal to iso amid
    // lower ones) or a blob that no line through p meets.
    const Index3 dims = field.geometry().dims;
    const std::int64_t b[3] = {static_cast<std::int64_t>(std::floor(p[0])),
                               static_cast<std::int64_t>(std::floor(p[1])),
                               static_cast<std::int64_t>(std::floor(p[2]))};
    auto on_grid = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
      return i >= 0 && j >= 0 && k >= 0 && i < dims[0] && j < dims[1] && k < dims[2];
    };
    auto toward = [&](const Vec3& q) {
      const double len = (q - p).norm();
      if (len < best && len > 0.0) search((q - p) / len, len, &q);
    };
    for (std::int64_t k = b[2] - 1; k <= b[2] + 2; ++k)
      for (std::int64_t j = b[1] - 1; j <= b[1] + 2; ++j)
        for (std::int64_t i = b[0] - 1; i <= b[0] + 2; ++i) {
          if (!on_grid(i, j, k)) continue;
          const Vec3 q(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k));
          if ((g(q) >= 0.0) != in) toward(q);
          // The edges from this vertex (within the block): the field is linear along a grid
          // edge, so the part of it on the other side is an interval whose nearest point to p
          // is known; where that side is a segment of zero thickness (samples equal to iso amid
          // lower ones), no line through p meets it and it is only found this way.
          for (int a = 0; a < 3; ++a) {
            std::int64_t e[3] = {i, j, k};
            ++e[a];
            if (e[a] > b[a] + 2 || !on_grid(e[0], e[1], e[2])) continue;
            const Vec3 r(static_cast<double>(e[0]), static_cast<double>(e[1]),
                         static_cast<double>(e[2]));
            const double vq = g(q), vr = g(r);
            const bool oq = (vq >= 0.0) != in, orr = (vr >= 0.0) != in;
            if (!oq && !orr) continue;
            // The other side's interval [t0, t1] of the edge q + t (r - q), t in [0, 1].
            double t0 = 0.0, t1 = 1.0;
            if (oq != orr) {
              const double t = vq / (vq - vr);
              (oq ? t1 : t0) = std::clamp(t, 0.0, 1.0);
            }
            double t = std::clamp(p[a] - q[a], t0, t1);
            // Rounded to 2^-20 towards the interval's inner end and checked: the interpolant's
            // rounding decides the side, not the formula.
            const double inner = oq && orr ? t : oq ? 0.0 : 1.0;
            t = inner <= t ? std::floor(t * 1048576.0) / 1048576.0
                           : std::ceil(t * 1048576.0) / 1048576.0;
            Vec3 x = q;
            x[a] += t;
            if ((g(x) >= 0.0) == in) continue;  // the vertex itself was tried above
            if (t > 0.0 && t < 1.0) toward(x);
          }
        }
  }
  if (best >= kSurfaceErrorSearchRadius) return kInf;
  // The line's crossing is within the bisection's width of the surface; the foot point is on it.
  *nearest = found.back();
  // Foot points from the nearest few crossings (the trilinear field's kinks at cell faces can stop
  // one iteration short of the nearest point).
  double result = best;
  const size_t starts = std::min<size_t>(found.size(), kFootPointStarts);
  for (size_t k = 0; k < starts; ++k) {
    Vec3 foot = found[found.size() - 1 - k];
    const double d = foot_point_distance(g, field, p, foot, &foot);
    if (d < result) {
      result = d;
      *nearest = foot;
    }
  }
  return result;
}

}  // namespace

double distance_to_isosurface(const GridField& field, double iso, const Vec3& p,
                              bool* zero_gradient) {
  Vec3 q;
  return search_isosurface(field, iso, p, zero_gradient, &q);
}

bool nearest_isosurface_point(const GridField& field, double iso, const Vec3& p, Vec3* q) {
  return std::isfinite(search_isosurface(field, iso, p, nullptr, q));
}

SurfaceErrorStats surface_error(const Mesh& mesh, const GridField& field, double iso) {
  if (!mesh.has_surface_cells()) {
    throw InputError("surface error: the mesh has no triangle or quad to measure");
  }
  const std::vector<Vec3> at = sample_positions(mesh);
  const GridGeometry& grid = field.geometry();
  std::vector<double> error(at.size());
  std::vector<char> flat(at.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, at.size(), 1024), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      bool zero = false;
      error[i] = distance_to_isosurface(field, iso, grid.to_index(at[i]), &zero);
      flat[i] = zero ? 1 : 0;
    }
  });
  SurfaceErrorStats s;
  s.samples = at.size();
  s.zero_gradient = static_cast<std::size_t>(std::count(flat.begin(), flat.end(), 1));
  s.beyond_search = static_cast<std::size_t>(
      std::count_if(error.begin(), error.end(), [](double e) { return std::isinf(e); }));
  s.max = *std::max_element(error.begin(), error.end());
  const auto mid = error.begin() + static_cast<std::ptrdiff_t>((error.size() - 1) / 2);
  std::nth_element(error.begin(), mid, error.end());
  s.median = *mid;
  return s;
}

}  // namespace octomesh
