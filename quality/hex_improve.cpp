// Geometric-flow smoothing and condition-number optimisation of hexahedral meshes.
#include "quality/hex_improve.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <queue>
#include <string>
#include <vector>

#include "common/errors.h"
#include "common/tolerances.h"
#include "quality/metrics.h"
#include "quality/predicates.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

using Hex = std::array<std::int32_t, 8>;
using Quad = std::array<std::int32_t, 4>;

// Column-length-scaled determinant; 0 when a column is (numerically) empty.
double scaled_det(const Vec3& c1, const Vec3& c2, const Vec3& c3) {
  const double l = std::sqrt(c1.squaredNorm() * c2.squaredNorm() * c3.squaredNorm());
  if (l <= tol::kMetricDegenerate) return 0.0;
  return c1.dot(c2.cross(c3)) / l;
}

// scaled_det(c[0], c[1], c[2]) and its gradient with respect to each column:
// d/dc_k (det / L) = cof_k / L - s c_k / |c_k|^2 (L the product of the column lengths).
double scaled_det_gradient(const Vec3 c[3], Vec3 g[3]) {
  const double l0 = c[0].squaredNorm(), l1 = c[1].squaredNorm(), l2 = c[2].squaredNorm();
  const double l = std::sqrt(l0 * l1 * l2);
  if (l <= tol::kMetricDegenerate || l0 <= 0 || l1 <= 0 || l2 <= 0) {
    g[0] = g[1] = g[2] = Vec3::Zero();
    return 0.0;
  }
  const Vec3 cof[3] = {c[1].cross(c[2]), c[2].cross(c[0]), c[0].cross(c[1])};
  const double sj = c[0].dot(cof[0]) / l;
  const double len2[3] = {l0, l1, l2};
  for (int k = 0; k < 3; ++k) g[k] = cof[k] / l - sj * c[k] / len2[k];
  return sj;
}

// The sign of hex vertex i in each principal axis of principal_axes().
constexpr int kAxisSign[3][8] = {{-1, 1, 1, -1, -1, 1, 1, -1},
                                 {-1, -1, 1, 1, -1, -1, 1, 1},
                                 {-1, -1, -1, -1, 1, 1, 1, 1}};

std::array<Vec3, 3> principal_axes(const std::array<Vec3, 8>& p) {
  return {(p[1] - p[0]) + (p[2] - p[3]) + (p[5] - p[4]) + (p[6] - p[7]),
          (p[3] - p[0]) + (p[2] - p[1]) + (p[7] - p[4]) + (p[6] - p[5]),
          (p[4] - p[0]) + (p[5] - p[1]) + (p[6] - p[2]) + (p[7] - p[3])};
}

// Squared condition number of corner c of a hex (a term of the optimisation objective);
// +infinity when the corner is not positive.
double corner_condition_energy(const std::array<Vec3, 8>& p, int c) {
  const auto& t = kHexCornerTets[static_cast<size_t>(c)];
  const Vec3 c1 = p[t[1]] - p[t[0]], c2 = p[t[2]] - p[t[0]], c3 = p[t[3]] - p[t[0]];
  const double det = c1.dot(c2.cross(c3));
  if (det <= tol::kMetricDegenerate) return std::numeric_limits<double>::infinity();
  const double f2 = c1.squaredNorm() + c2.squaredNorm() + c3.squaredNorm();
  const double g2 =
      c2.cross(c3).squaredNorm() + c3.cross(c1).squaredNorm() + c1.cross(c2).squaredNorm();
  return f2 * g2 / (9.0 * det * det);
}

// corner_condition_energy and its gradient with respect to the position of local vertex i (a
// vertex of the corner's tet; 0 otherwise). With A = [c1 c2 c3], f2 = |A|_F^2,
// g2 = |cof A|_F^2 = (f2^2 - |A^T A|_F^2) / 2 and d = det A:
//   dE/dc_k = 2 / (9 d^2) (g2 c_k + f2 (f2 c_k - sum_j (c_j . c_k) c_j)) - (2 E / d) cof_k,
// the vertex of column k gets dE/dc_k and the corner vertex minus their sum.
double corner_condition_energy_gradient(const std::array<Vec3, 8>& p, int c, int i, Vec3* grad) {
  const auto& t = kHexCornerTets[static_cast<size_t>(c)];
  const Vec3 col[3] = {p[t[1]] - p[t[0]], p[t[2]] - p[t[0]], p[t[3]] - p[t[0]]};
  const Vec3 cof[3] = {col[1].cross(col[2]), col[2].cross(col[0]), col[0].cross(col[1])};
  const double det = col[0].dot(cof[0]);
  if (det <= tol::kMetricDegenerate) return std::numeric_limits<double>::infinity();
  const double f2 = col[0].squaredNorm() + col[1].squaredNorm() + col[2].squaredNorm();
  const double g2 = cof[0].squaredNorm() + cof[1].squaredNorm() + cof[2].squaredNorm();
  const double e = f2 * g2 / (9.0 * det * det);
  const double a = 2.0 / (9.0 * det * det), b = 2.0 * e / det;
  Vec3 g[3];
  for (int k = 0; k < 3; ++k) {
    Vec3 m = f2 * col[k];
    for (int j = 0; j < 3; ++j) m -= col[j].dot(col[k]) * col[j];
    g[k] = a * (g2 * col[k] + f2 * m) - b * cof[k];
  }
  if (t[0] == i) {
    *grad -= g[0] + g[1] + g[2];
  } else {
    for (int k = 0; k < 3; ++k)
      if (t[static_cast<size_t>(k) + 1] == i) *grad += g[k];
  }
  return e;
}

// For hex corner i: the 4 corner tets of kHexCornerTets that contain vertex i (its own and its
// three edge neighbours'), and the 4 that do not.
struct CornerSplit {
  std::array<std::array<int, 4>, 8> moving{}, fixed{};
  CornerSplit() {
    for (int i = 0; i < 8; ++i) {
      int m = 0, f = 0;
      for (int c = 0; c < 8; ++c) {
        const auto& t = kHexCornerTets[static_cast<size_t>(c)];
        const bool has = std::find(t.begin(), t.end(), i) != t.end();
        (has ? moving[static_cast<size_t>(i)][static_cast<size_t>(m++)]
             : fixed[static_cast<size_t>(i)][static_cast<size_t>(f++)]) = c;
      }
    }
  }
};
const CornerSplit kCornerSplit;
const auto& kMovingCorners = kCornerSplit.moving;
const auto& kFixedCorners = kCornerSplit.fixed;

// Compressed adjacency: the items of key i are items[offset[i] .. offset[i + 1]).
struct Csr {
  std::vector<std::int64_t> offset;
  std::vector<std::int32_t> items;
  template <class F>
  void for_each(std::size_t i, F&& f) const {
    for (std::int64_t k = offset[i]; k < offset[i + 1]; ++k) f(items[static_cast<size_t>(k)]);
  }
};

template <size_t N>
Csr vertex_to_cells(const std::vector<std::array<std::int32_t, N>>& cells, std::size_t n_points) {
  Csr csr;
  csr.offset.assign(n_points + 1, 0);
  for (const auto& c : cells)
    for (std::int32_t v : c) ++csr.offset[static_cast<size_t>(v) + 1];
  for (size_t i = 0; i < n_points; ++i) csr.offset[i + 1] += csr.offset[i];
  csr.items.resize(static_cast<size_t>(csr.offset[n_points]));
  std::vector<std::int64_t> fill(csr.offset.begin(), csr.offset.end() - 1);
  for (size_t c = 0; c < cells.size(); ++c)
    for (std::int32_t v : cells[c])
      csr.items[static_cast<size_t>(fill[static_cast<size_t>(v)]++)] = static_cast<std::int32_t>(c);
  return csr;
}

// The 4-point Gauss rule on [0, 1]^2 (seeds/003 "Quad Area Calculation").
constexpr double kGaussLo = 0.5 - 0.28867513459481287;  // 1/2 - sqrt(3)/6
constexpr double kGaussHi = 0.5 + 0.28867513459481287;

// Area of the bilinear quad and the gradient of that area with respect to its corner a, written
// as c[0] (b - a) + c[1] (d - a) + c[2] (c - a) for the quad (a, b, c, d) in cyclic order.
// Bilinear map S(u, v) = (1-u)(1-v) a + u(1-v) b + (1-u) v d + u v c.
struct QuadAreaGradient {
  double area = 0.0;
  std::array<double, 3> coef{0, 0, 0};
};

QuadAreaGradient quad_area_gradient(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  QuadAreaGradient out;
  const Vec3 e2 = b - a, e3 = d - a, e4 = c - a;
  for (double u : {kGaussLo, kGaussHi}) {
    for (double v : {kGaussLo, kGaussHi}) {
      const Vec3 su = (1 - v) * e2 + v * (e4 - e3);
      const Vec3 sv = (1 - u) * e3 + u * (e4 - e2);
      const double uu = su.squaredNorm(), vv = sv.squaredNorm(), g = su.dot(sv);
      const double n = std::sqrt(std::max(uu * vv - g * g, 0.0));
      out.area += 0.25 * n;
      if (n <= tol::kMetricDegenerate) continue;
      // d|S_u x S_v| / da = alpha S_u + beta S_v (the shape function of a is (1-u)(1-v)).
      const double alpha = (-(1 - v) * vv + (1 - u) * g) / n;
      const double beta = ((1 - v) * g - (1 - u) * uu) / n;
      out.coef[0] += 0.25 * (alpha * (1 - v) - beta * u);
      out.coef[1] += 0.25 * (-alpha * v + beta * (1 - u));
      out.coef[2] += 0.25 * (alpha * v + beta * u);
    }
  }
  return out;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// CPU seconds of this process (all threads).
double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

class HexImprover {
 public:
  HexImprover(Mesh& mesh, const HexImproveOptions& options, const SurfaceProjector& project,
              const SurfaceDistance& distance)
      : mesh_(mesh), opt_(options), project_(project), distance_(distance), pts_(mesh.points) {
    build_topology();
    build_band();
  }

  // One Gauss-Seidel pass over the active vertices (only those with `only` set, when given).
  // A full pass (no `only`) visits only the vertices whose star changed in the pass before (all
  // of them the first time): a vertex whose neighbours stood still has the same target as when
  // it last moved or was refused. A vertex whose target is within tol::kHexSettledMove of its
  // mean edge length is left where it is.
  void sweep(HexImproveStats& stats, const std::vector<char>* only = nullptr) {
    compute_curvatures();
    if (dirty_.empty()) dirty_ = active_;
    std::vector<char> next(only ? 0 : pts_.size(), 0);
    for (size_t v = 0; v < pts_.size(); ++v) {
      if (!active_[v] || (only && !(*only)[v]) || (!only && !dirty_[v])) continue;
      const Vec3 x = pts_[v];
      const Vec3 target = boundary_[v] ? boundary_target(v) : interior_target(v);
      const double settled = tol::kHexSettledMove * mean_edge(v);
      if ((target - x).norm() <= settled) continue;
      try_move(v, target, stats);
      if (!only && (pts_[v] - x).norm() > settled) {
        hex_of_vertex_.for_each(v, [&](std::int32_t hi) {
          for (std::int32_t u : mesh_.hexes.cells[static_cast<size_t>(hi)])
            next[static_cast<size_t>(u)] = 1;
        });
      }
    }
    if (!only) dirty_.swap(next);
  }

  // Mean length of the edges at v.
  double mean_edge(size_t v) const {
    double sum = 0.0;
    int k = 0;
    neighbours_.for_each(v, [&](std::int32_t u) {
      sum += (pts_[static_cast<size_t>(u)] - pts_[v]).norm();
      ++k;
    });
    return k > 0 ? sum / k : 0.0;
  }

  void smooth(HexImproveStats& stats) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = process_cpu_seconds();
    for (int it = 0; it < opt_.smoothing_iterations; ++it) sweep(stats);
    stats.seconds_smooth = seconds_since(t0);
    stats.cpu_seconds_smooth = process_cpu_seconds() - c0;
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = process_cpu_seconds();
    // Fitting: sweeps over the vertices within two rings of the boundary vertices still too far
    // from the surface, with a compass search at each of those.
    // Stops when a sweep did not lower the number of far vertices.
    std::int64_t last_far = std::numeric_limits<std::int64_t>::max();
    for (int it = 0; it < opt_.fit_iterations; ++it) {
      std::vector<char> near = far_vertices();
      const std::int64_t far_now = std::count(near.begin(), near.end(), 1);
      if (far_now == 0 || far_now >= last_far) break;
      last_far = far_now;
      const std::vector<char> far = near;
      for (int ring = 0; ring < opt_.band_rings; ++ring) grow(near);
      push(stats, near);
      sweep(stats, &near);
      for (size_t v = 0; v < pts_.size(); ++v)
        if (far[v] && active_[v]) compass(v, stats);
      for (size_t v = 0; v < pts_.size(); ++v)
        if (far[v] && active_[v]) carry(v, std::max(opt_.accept_floor, kCarryFloor), stats);
      ++stats.fit_sweeps;
    }
    stats.seconds_fit = seconds_since(t1);
    stats.cpu_seconds_fit = process_cpu_seconds() - c1;
  }

  // The joint moves of carry() in the fitting sweeps may lower hexes to this (or to
  // accept_floor when higher). Measured on the brain block of tests/hexmesh_improve.cpp (with an
  // earlier projector): at the sweeps' accept_floor (0.3) its final minimum fell to 0.314, with
  // this it was 0.343.
  static constexpr double kCarryFloor = 0.45;

  // A boundary vertex further from the surface than the tolerance whose own move would fold its
  // hexes (the pillow copy below it is in the way): it moves to its projection, or far enough
  // along the way to end within the tolerance, together with the interior vertices within two
  // edge rings (the copy below it, then the copies of its neighbours and the vertex below the
  // copy), each ring by a fraction of the same displacement (a few choices are tried). The joint
  // move is kept when the smallest 9-point scaled Jacobian of the hexes around the moved
  // vertices stays valid and at or above min(its value before, floor).
  bool carry(size_t v, double floor, HexImproveStats& stats) {
    if (!boundary_[v] || !project_ || !active_[v]) return false;
    const Vec3 x = pts_[v];
    const double dist = surface_distance(x);
    if (!(dist > opt_.surface_tolerance)) return false;
    const Vec3 target = project_(x);
    if (!target.allFinite()) return false;
    const Vec3 delta = target - x;
    const double len = delta.norm();
    if (!(len > 0) || !(surface_distance(target) <= opt_.surface_tolerance)) return false;
    std::vector<size_t> ring1, ring2;
    neighbours_.for_each(v, [&](std::int32_t u) {
      const size_t w = static_cast<size_t>(u);
      if (!boundary_[w] && active_[w]) ring1.push_back(w);
    });
    for (size_t a : ring1) {
      neighbours_.for_each(a, [&](std::int32_t u) {
        const size_t w = static_cast<size_t>(u);
        if (w == v || boundary_[w] || !active_[w]) return;
        if (std::find(ring1.begin(), ring1.end(), w) != ring1.end()) return;
        if (std::find(ring2.begin(), ring2.end(), w) != ring2.end()) return;
        ring2.push_back(w);
      });
    }
    std::vector<std::int32_t> hexes;
    auto add_hexes = [&](size_t u) {
      hex_of_vertex_.for_each(u, [&](std::int32_t hi) { hexes.push_back(hi); });
    };
    add_hexes(v);
    for (size_t u : ring1) add_hexes(u);
    for (size_t u : ring2) add_hexes(u);
    std::sort(hexes.begin(), hexes.end());
    hexes.erase(std::unique(hexes.begin(), hexes.end()), hexes.end());
    auto value = [&](std::int32_t hi) {
      return hex_scaled_jacobian9(corners(mesh_.hexes.cells[static_cast<size_t>(hi)]));
    };
    // Per hex: each must stay valid and at or above min(its value before, floor).
    std::vector<double> need(hexes.size());
    for (size_t k = 0; k < hexes.size(); ++k) {
      const double before = value(hexes[k]);
      if (before <= tol::kHexValidScaledJacobian) return false;
      need[k] = std::max(std::min(before, floor), tol::kHexValidScaledJacobian);
    }
    auto holds = [&] {
      for (size_t k = 0; k < hexes.size(); ++k) {
        const double now = value(hexes[k]);
        if (!(now > tol::kHexValidScaledJacobian) || now < need[k]) return false;
      }
      return true;
    };
    std::vector<Vec3> old1(ring1.size()), old2(ring2.size());
    for (size_t k = 0; k < ring1.size(); ++k) old1[k] = pts_[ring1[k]];
    for (size_t k = 0; k < ring2.size(); ++k) old2[k] = pts_[ring2[k]];
    auto restore = [&] {
      pts_[v] = x;
      for (size_t k = 0; k < ring1.size(); ++k) pts_[ring1[k]] = old1[k];
      for (size_t k = 0; k < ring2.size(); ++k) pts_[ring2[k]] = old2[k];
    };
    const double partial = std::max(0.0, 1.0 - 0.75 * opt_.surface_tolerance / len);
    // Fractions of the displacement for ring 1 and ring 2.
    static constexpr double kWeights[5][2] = {{1, 0.5}, {1, 0}, {0.5, 0}, {1, 1}, {0.5, 0.25}};
    for (double scale : {1.0, partial}) {
      const Vec3 xv = scale == 1.0 ? target : Vec3(x + scale * delta);
      if (scale != 1.0 && !(surface_distance(xv) <= opt_.surface_tolerance)) continue;
      for (const auto& w : kWeights) {
        pts_[v] = xv;
        for (size_t k = 0; k < ring1.size(); ++k) pts_[ring1[k]] = old1[k] + w[0] * scale * delta;
        for (size_t k = 0; k < ring2.size(); ++k) pts_[ring2[k]] = old2[k] + w[1] * scale * delta;
        if (holds()) {
          // A joint move: the star cache may hold any of these vertices' old places.
          moved(v);
          for (size_t u : ring1) moved(u);
          for (size_t u : ring2) moved(u);
          ++stats.moves_accepted;
          return true;
        }
        restore();
      }
    }
    ++stats.moves_rejected;
    return false;
  }

  // Boundary vertices further from the surface than the tolerance.
  std::vector<char> far_vertices() const {
    std::vector<char> far(pts_.size(), 0);
    if (!project_) return far;
    for (size_t v = 0; v < pts_.size(); ++v)
      far[v] = boundary_[v] && used_[v] && surface_distance(pts_[v]) > opt_.surface_tolerance;
    return far;
  }

  std::int64_t far_count() const {
    const std::vector<char> far = far_vertices();
    return std::count(far.begin(), far.end(), 1);
  }

  // Adds the vertices of the hexes around the marked ones.
  void grow(std::vector<char>& mark) const {
    std::vector<char> out = mark;
    for (size_t v = 0; v < pts_.size(); ++v) {
      if (!mark[v]) continue;
      hex_of_vertex_.for_each(v, [&](std::int32_t hi) {
        for (std::int32_t u : mesh_.hexes.cells[static_cast<size_t>(hi)]) out[static_cast<size_t>(u)] = 1;
      });
    }
    mark.swap(out);
  }

  std::int64_t active_count() const { return std::count(active_.begin(), active_.end(), 1); }

  // Compass search on the smallest scaled Jacobian around the vertices of the worst hexes: each
  // vertex tries steps along the axes (tangent and normal ones on the boundary), shrinking, and
  // keeps every step that raises its local minimum.
  void maximin(HexImproveStats& stats) {
    worst_rounds(opt_.maximin_rounds, [&](size_t v) { compass(v, stats); });
    worst_first(stats);
    // Last, the boundary vertices still too far from the surface approach it, in rounds each
    // followed by another worst-first ascent (which raises the hexes the approach lowered to
    // approach_floor(): alternating lets more vertices reach the surface).
    for (int round = 0; round < opt_.approach_rounds; ++round) {
      std::int64_t moved = 0;
      for (int pass = 0; pass < 3; ++pass) {
        compute_curvatures();
        const std::vector<char> far = far_vertices();
        std::int64_t pass_moved = 0;
        for (size_t v = 0; v < pts_.size(); ++v)
          if (far[v] && active_[v] && approach(v, stats)) ++pass_moved;
        moved += pass_moved;
        if (pass_moved == 0) break;
      }
      if (moved == 0) break;
      worst_first(stats);
    }
  }

  // The floor of approach(): approach_floor, but not below accept_floor nor above raise_below
  // (with raise_below 0 there is no ascent after it to undo, so accept_floor).
  double approach_floor() const {
    return std::max(opt_.accept_floor, std::min(opt_.raise_below, opt_.approach_floor));
  }

  // Worst hex first: the hexes below raise_below in a queue by their 9-point scaled Jacobian;
  // the worst one's active vertices each take an ascent along the gradient of their worst point
  // and a compass search (both only ever raise the smallest scaled Jacobian around the vertex,
  // so the mesh minimum never drops). A hex that gained goes back into the queue, with the hexes
  // around the vertices that moved; one whose vertices could not move is dropped. At most
  // `budget` hexes are worked on.
  void worst_first(HexImproveStats& stats) {
    const auto& hexes = mesh_.hexes.cells;
    const size_t nh = hexes.size();
    std::vector<double> sj(nh);
    using Item = std::pair<double, std::int32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    for (size_t h = 0; h < nh; ++h) {
      sj[h] = hex_scaled_jacobian9(corners(hexes[h]));
      if (sj[h] < opt_.raise_below) queue.emplace(sj[h], static_cast<std::int32_t>(h));
    }
    std::int64_t budget = 20 * static_cast<std::int64_t>(queue.size()) + 1000;
    compute_curvatures();
    while (!queue.empty() && budget-- > 0) {
      const auto [value, h] = queue.top();
      queue.pop();
      if (value != sj[static_cast<size_t>(h)]) continue;  // stale entry
      std::vector<size_t> movers;
      for (std::int32_t id : hexes[static_cast<size_t>(h)]) {
        const size_t v = static_cast<size_t>(id);
        if (!active_[v]) continue;
        const bool a = ascend(v, stats);
        const bool b = compass(v, stats);
        if (a || b) movers.push_back(v);
      }
      for (size_t v : movers) {
        hex_of_vertex_.for_each(v, [&](std::int32_t hi) {
          const size_t u = static_cast<size_t>(hi);
          const double now = hex_scaled_jacobian9(corners(hexes[u]));
          if (now == sj[u]) return;
          sj[u] = now;
          if (now < opt_.raise_below) queue.emplace(now, hi);
        });
      }
    }
  }

  // A boundary vertex further from the surface than the tolerance whose projection does not
  // help (the projector's walk fails where the field is flat): steps along the normal (either
  // way) and in the tangent plane, shrinking, each kept when it lowers the distance (and is
  // accepted as in try_move, with the floor below); from each candidate the projection is tried
  // first.
  bool approach(size_t v, HexImproveStats& stats) {
    if (!boundary_[v] || !project_) return false;
    double dist = surface_distance(pts_[v]);
    if (!(dist > opt_.surface_tolerance)) return false;
    const Vec3& n = normal_[v];
    if (n.squaredNorm() < 0.5) return false;
    const double length = mean_edge(v);
    if (!(length > 0)) return false;
    const Vec3 t1 = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
    const Vec3 dirs[6] = {-n, n, t1, -t1, n.cross(t1), -n.cross(t1)};
    // Its moves keep each hex at or above min(its value, this floor), so that little of the
    // ascent before is undone (the ascent after raises what they lowered).
    const double floor = approach_floor();
    bool moved = false;
    for (double h = 0.5 * length; h > 0.05 * length && dist > opt_.surface_tolerance; h *= 0.5) {
      bool step = true;
      for (int guard = 0; step && guard < 4 && dist > opt_.surface_tolerance; ++guard) {
        step = false;
        const Vec3 x = pts_[v];
        if (local_min_sj(v) <= tol::kHexValidScaledJacobian) return moved;
        for (const Vec3& d : dirs) {
          const Vec3 raw = x + h * d;
          for (const Vec3& cand : {project_(raw), raw}) {
            if (!cand.allFinite()) continue;
            const double dc = surface_distance(cand);
            if (!(dc < dist - 1e-3 * length)) continue;
            if (!accept(v, cand, dist, floor)) continue;
            dist = dc;
            step = moved = true;
            ++stats.moves_accepted;
            break;
          }
          if (step) break;
        }
      }
    }
    return moved;
  }

  // Gradient ascent of the smallest scaled Jacobian around v: steps along the gradient (with
  // respect to pts_[v]) of the worst corner or centre that depends on v, in the tangent plane
  // on the boundary (then projected), each step kept only when the smallest value around v rises.
  bool ascend(size_t v, HexImproveStats& stats) {
    double best = local_min_sj(v);
    if (best <= tol::kHexValidScaledJacobian) return false;
    const double length = mean_edge(v);
    if (!(length > 0)) return false;
    const double old_dist = boundary_[v] && project_ ? surface_distance(pts_[v]) : 0.0;
    const double limit = std::max(opt_.surface_tolerance, old_dist);
    bool moved = false;
    double h = 0.1 * length;
    for (int it = 0; it < 8 && h > 1e-4 * length; ++it) {
      Vec3 d = worst_point_gradient(v);
      if (boundary_[v]) {
        const Vec3& n = normal_[v];
        if (n.squaredNorm() < 0.5) return moved;
        d -= n * n.dot(d);
      }
      const double dn = d.norm();
      if (!(dn > 0) || !std::isfinite(dn)) return moved;
      d /= dn;
      const Vec3 x = pts_[v];
      bool step = false;
      for (int ls = 0; ls < 4 && !step; ++ls, h *= 0.5) {
        const Vec3 cand = place(v, x + h * d);
        if (!cand.allFinite()) continue;
        if (boundary_[v] && project_ && surface_distance(cand) > limit) continue;
        pts_[v] = cand;
        const double sv = local_min_sj(v, best + 1e-9);
        if (sv > best + 1e-9) {
          best = sv;
          step = moved = true;
          ++stats.moves_accepted;
        } else {
          pts_[v] = x;
        }
      }
      if (step) h *= 2.0;  // undo the last halving: the step that worked is tried again
    }
    return moved;
  }

  // The gradient with respect to pts_[v] of the smallest scaled Jacobian among the corners and
  // centres of the hexes around v that depend on v.
  Vec3 worst_point_gradient(size_t v) const {
    double worst = std::numeric_limits<double>::infinity();
    Vec3 out = Vec3::Zero();
    hex_of_vertex_.for_each(v, [&](std::int32_t hi) {
      const int i = local_of(v, hi);
      const std::array<Vec3, 8> p = corners(mesh_.hexes.cells[static_cast<size_t>(hi)]);
      for (int c : kMovingCorners[static_cast<size_t>(i)]) {
        const auto& t = kHexCornerTets[static_cast<size_t>(c)];
        const Vec3 col[3] = {p[t[1]] - p[t[0]], p[t[2]] - p[t[0]], p[t[3]] - p[t[0]]};
        Vec3 g[3];
        const double sv = scaled_det_gradient(col, g);
        if (sv >= worst) continue;
        worst = sv;
        if (t[0] == i) {
          out = -(g[0] + g[1] + g[2]);
        } else {
          out = Vec3::Zero();
          for (int k = 0; k < 3; ++k)
            if (t[static_cast<size_t>(k) + 1] == i) out = g[k];
        }
      }
      const auto ax = principal_axes(p);
      const Vec3 col[3] = {ax[0], ax[1], ax[2]};
      Vec3 g[3];
      const double sv = scaled_det_gradient(col, g);
      if (sv < worst) {
        worst = sv;
        out = kAxisSign[0][i] * g[0] + kAxisSign[1][i] * g[1] + kAxisSign[2][i] * g[2];
      }
    });
    return out;
  }

  void optimise(HexImproveStats& stats) {
    worst_rounds(opt_.optimisation_rounds, [&](size_t v) {
      optimise_vertex(v, stats);
      ++stats.optimised_vertices;
    });
  }

  // Rounds of `work` on the active vertices of the hexes below optimise_below. From the second
  // round on only the vertices whose star changed in the round before are visited (the work is
  // deterministic, so an unchanged star would give the same refusal); stops when nothing moved.
  template <class Work>
  void worst_rounds(int rounds, Work&& work) {
    std::vector<char> woken;  // empty: every vertex
    for (int round = 0; round < rounds; ++round) {
      compute_curvatures();
      std::vector<char> worst(pts_.size(), 0);
      std::int64_t count = 0;
      for (const Hex& h : mesh_.hexes.cells) {
        if (hex_scaled_jacobian9(corners(h)) >= opt_.optimise_below) continue;
        for (std::int32_t v : h) {
          const size_t u = static_cast<size_t>(v);
          if (!worst[u] && active_[u] && (woken.empty() || woken[u])) {
            worst[u] = 1;
            ++count;
          }
        }
      }
      if (count == 0) break;
      std::vector<char> next(pts_.size(), 0);
      std::int64_t movers = 0;
      for (size_t v = 0; v < pts_.size(); ++v) {
        if (!worst[v]) continue;
        const Vec3 x = pts_[v];
        work(v);
        if (pts_[v] == x) continue;
        ++movers;
        hex_of_vertex_.for_each(v, [&](std::int32_t hi) {
          for (std::int32_t u : mesh_.hexes.cells[static_cast<size_t>(hi)])
            next[static_cast<size_t>(u)] = 1;
        });
      }
      if (movers == 0) break;
      woken.swap(next);
    }
  }

  double max_surface_distance() const {
    if (!project_) return 0.0;
    double d = 0.0;
    for (size_t v = 0; v < pts_.size(); ++v)
      if (boundary_[v] && used_[v]) d = std::max(d, surface_distance(pts_[v]));
    return d;
  }

  std::int64_t boundary_count() const { return std::count(boundary_.begin(), boundary_.end(), 1); }
  std::int64_t fixed_count() const { return std::count(fixed_.begin(), fixed_.end(), 1); }

 private:
  std::array<Vec3, 8> corners(const Hex& h) const {
    std::array<Vec3, 8> p;
    for (int i = 0; i < 8; ++i) p[i] = pts_[static_cast<size_t>(h[i])];
    return p;
  }

  void build_topology() {
    const size_t n = pts_.size();
    const auto& hexes = mesh_.hexes.cells;
    hex_of_vertex_ = vertex_to_cells(hexes, n);
    used_.assign(n, 0);
    for (const Hex& h : hexes)
      for (std::int32_t v : h) used_[static_cast<size_t>(v)] = 1;
    // Boundary quads: the faces used by one hex (outward, from quality/validate's face table),
    // in hex order.
    const auto nt = static_cast<std::int64_t>(mesh_.tets.size());
    for (const auto& [cell, local] : match_faces(mesh_).boundary) {
      if (cell < nt) continue;
      const Hex& h = hexes[static_cast<size_t>(cell - nt)];
      quads_.push_back({h[kHexFaces[local][0]], h[kHexFaces[local][1]], h[kHexFaces[local][2]],
                        h[kHexFaces[local][3]]});
    }
    quad_of_vertex_ = vertex_to_cells(quads_, n);
    boundary_.assign(n, 0);
    for (const Quad& q : quads_)
      for (std::int32_t v : q) boundary_[static_cast<size_t>(v)] = 1;
    fixed_.assign(n, 0);
    if (mesh_.point_tags.size() == n) {
      for (size_t v = 0; v < n; ++v)
        if (mesh_.point_tags[v] & kTagInterface) fixed_[v] = 1;
    }
    // Vertices of non-manifold boundary edges (more than two boundary quads) stay where they are.
    std::vector<std::pair<std::int32_t, std::int32_t>> edges;
    edges.reserve(quads_.size() * 4);
    for (const Quad& q : quads_) {
      for (int k = 0; k < 4; ++k) {
        const std::int32_t a = q[k], b = q[(k + 1) % 4];
        edges.emplace_back(std::min(a, b), std::max(a, b));
      }
    }
    std::sort(edges.begin(), edges.end());
    for (size_t i = 0; i < edges.size();) {
      size_t j = i + 1;
      while (j < edges.size() && edges[j] == edges[i]) ++j;
      if (j - i != 2) {
        fixed_[static_cast<size_t>(edges[i].first)] = 1;
        fixed_[static_cast<size_t>(edges[i].second)] = 1;
      }
      i = j;
    }
    curvature_.assign(n, 0.0);
    normal_.assign(n, Vec3::Zero());
    // Features: a boundary quad normal far from the vertex's mean normal.
    compute_curvatures();
    const double cos_feature = std::cos(opt_.feature_angle_deg * M_PI / 180.0);
    for (size_t v = 0; v < n; ++v) {
      if (!boundary_[v]) continue;
      quad_of_vertex_.for_each(v, [&](std::int32_t qi) {
        const Quad& q = quads_[static_cast<size_t>(qi)];
        const Vec3 nq =
            (pts_[static_cast<size_t>(q[2])] - pts_[static_cast<size_t>(q[0])])
                .cross(pts_[static_cast<size_t>(q[3])] - pts_[static_cast<size_t>(q[1])]);
        const double len = nq.norm();
        if (len <= tol::kMetricDegenerate || normal_[v].dot(nq) < cos_feature * len) fixed_[v] = 1;
      });
    }
  }

  // The vertices that may move: not fixed, within band_rings hex rings of a boundary vertex or of
  // a hex that is not nearly a box.
  void build_band() {
    const size_t n = pts_.size();
    const auto& hexes = mesh_.hexes.cells;
    std::vector<int> ring(n, -1);
    std::vector<std::int32_t> frontier;
    for (size_t c = 0; c < hexes.size(); ++c) {
      bool seed = hex_scaled_jacobian9(corners(hexes[c])) < 0.99;
      for (std::int32_t v : hexes[c]) seed = seed || boundary_[static_cast<size_t>(v)];
      if (!seed) continue;
      for (std::int32_t v : hexes[c]) {
        if (ring[static_cast<size_t>(v)] < 0) {
          ring[static_cast<size_t>(v)] = 0;
          frontier.push_back(v);
        }
      }
    }
    for (int r = 1; r <= opt_.band_rings && !frontier.empty(); ++r) {
      std::vector<std::int32_t> next;
      for (std::int32_t v : frontier) {
        hex_of_vertex_.for_each(static_cast<size_t>(v), [&](std::int32_t hi) {
          for (std::int32_t u : hexes[static_cast<size_t>(hi)]) {
            if (ring[static_cast<size_t>(u)] < 0) {
              ring[static_cast<size_t>(u)] = r;
              next.push_back(u);
            }
          }
        });
      }
      frontier.swap(next);
    }
    active_.assign(n, 0);
    for (size_t v = 0; v < n; ++v) active_[v] = used_[v] && !fixed_[v] && ring[v] >= 0;
    // Edge neighbours and the edge-ring depth below the boundary (for the push of fit()).
    static constexpr int kEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                          {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
    std::vector<std::pair<std::int32_t, std::int32_t>> edges;
    edges.reserve(hexes.size() * 24);
    for (const Hex& h : hexes) {
      for (const auto& e : kEdges) {
        edges.emplace_back(h[e[0]], h[e[1]]);
        edges.emplace_back(h[e[1]], h[e[0]]);
      }
    }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    neighbours_.offset.assign(n + 1, 0);
    for (const auto& e : edges) ++neighbours_.offset[static_cast<size_t>(e.first) + 1];
    for (size_t i = 0; i < n; ++i) neighbours_.offset[i + 1] += neighbours_.offset[i];
    neighbours_.items.resize(edges.size());
    for (size_t i = 0; i < edges.size(); ++i) neighbours_.items[i] = edges[i].second;
    depth_.assign(n, -1);
    std::vector<std::int32_t> frontier2;
    for (size_t v = 0; v < n; ++v) {
      if (boundary_[v]) {
        depth_[v] = 0;
        frontier2.push_back(static_cast<std::int32_t>(v));
      }
    }
    for (int r = 1; r <= opt_.band_rings && !frontier2.empty(); ++r) {
      std::vector<std::int32_t> next;
      for (std::int32_t v : frontier2) {
        neighbours_.for_each(static_cast<size_t>(v), [&](std::int32_t u) {
          if (depth_[static_cast<size_t>(u)] < 0) {
            depth_[static_cast<size_t>(u)] = r;
            next.push_back(u);
          }
        });
      }
      frontier2.swap(next);
    }
  }

  // The push of one fitting sweep: every boundary vertex wants to move to its projection; that
  // displacement is carried into the layers below (see the loop), and the vertices of `only`
  // move by theirs, deepest layer first (each move
  // checked as in try_move, halved when refused), so the layers below make room first.
  void push(HexImproveStats& stats, const std::vector<char>& only) {
    const size_t n = pts_.size();
    std::vector<Vec3> delta(n, Vec3::Zero());
    std::vector<size_t> order;
    for (size_t v = 0; v < n; ++v) {
      if (!only[v] || depth_[v] < 0) continue;
      order.push_back(v);
      if (boundary_[v]) {
        const Vec3 p = project_(pts_[v]);
        if (p.allFinite()) delta[v] = p - pts_[v];
      }
    }
    // Layer by layer: the mean displacement of the neighbours one layer up, damped with depth
    // (the layer right below the boundary follows it fully).
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return depth_[a] < depth_[b]; });
    for (size_t v : order) {
      if (depth_[v] <= 0) continue;
      Vec3 sum = Vec3::Zero();
      int k = 0;
      neighbours_.for_each(v, [&](std::int32_t u) {
        if (depth_[static_cast<size_t>(u)] != depth_[v] - 1) return;
        sum += delta[static_cast<size_t>(u)];
        ++k;
      });
      const double damping = depth_[v] == 1 ? 1.0 : 0.5;
      if (k > 0) delta[v] = damping * sum / k;
    }
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return depth_[a] > depth_[b]; });
    for (size_t v : order) {
      if (!active_[v] || delta[v].squaredNorm() == 0.0) continue;
      if (local_min_sj(v) <= tol::kHexValidScaledJacobian) continue;
      const double old_dist = boundary_[v] ? surface_distance(pts_[v]) : 0.0;
      const Vec3 x = pts_[v];
      double s = 1.0;
      bool moved = false;
      for (int attempt = 0; attempt < 4 && !moved; ++attempt, s *= 0.5)
        moved = accept(v, x + s * delta[v], old_dist);
      ++(moved ? stats.moves_accepted : stats.moves_rejected);
    }
  }

  // Mean curvature H = n . (2 grad A / A) and the unit normal of every boundary vertex.
  void compute_curvatures() {
    for (size_t v = 0; v < pts_.size(); ++v) {
      if (!boundary_[v]) continue;
      Vec3 grad = Vec3::Zero(), nsum = Vec3::Zero();
      double area = 0.0;
      quad_of_vertex_.for_each(v, [&](std::int32_t qi) {
        const Quad& q = quads_[static_cast<size_t>(qi)];
        const int r = local_index(q, static_cast<std::int32_t>(v));
        const Vec3& a = pts_[static_cast<size_t>(q[r])];
        const Vec3& b = pts_[static_cast<size_t>(q[(r + 1) % 4])];
        const Vec3& c = pts_[static_cast<size_t>(q[(r + 2) % 4])];
        const Vec3& d = pts_[static_cast<size_t>(q[(r + 3) % 4])];
        const QuadAreaGradient g = quad_area_gradient(a, b, c, d);
        area += g.area;
        grad += g.coef[0] * (b - a) + g.coef[1] * (d - a) + g.coef[2] * (c - a);
        nsum += (c - a).cross(d - b);
      });
      const double nn = nsum.norm();
      normal_[v] = nn > tol::kMetricDegenerate ? Vec3(nsum / nn) : Vec3::Zero();
      curvature_[v] = area > tol::kMetricDegenerate ? normal_[v].dot(2.0 * grad / area) : 0.0;
    }
  }

  static int local_index(const Quad& q, std::int32_t v) {
    for (int k = 0; k < 4; ++k)
      if (q[k] == v) return k;
    return 0;
  }

  // Boundary: surface diffusion (Delta H along the normal) plus tangential motion to the
  // area-weighted mass centre of the quads around v (seeds/003 "Tangent Movement").
  Vec3 boundary_target(size_t v) const {
    const Vec3& x = pts_[v];
    double area = 0.0, length = 0.0;
    int edges = 0;
    Vec3 centre = Vec3::Zero();
    double lap = 0.0;
    quad_of_vertex_.for_each(v, [&](std::int32_t qi) {
      const Quad& q = quads_[static_cast<size_t>(qi)];
      const int r = local_index(q, static_cast<std::int32_t>(v));
      const std::array<std::int32_t, 3> ids = {q[(r + 1) % 4], q[(r + 3) % 4], q[(r + 2) % 4]};
      const Vec3& a = x;
      const Vec3& b = pts_[static_cast<size_t>(ids[0])];
      const Vec3& d = pts_[static_cast<size_t>(ids[1])];
      const Vec3& c = pts_[static_cast<size_t>(ids[2])];
      const QuadAreaGradient g = quad_area_gradient(a, b, c, d);
      area += g.area;
      centre += g.area * 0.25 * (a + b + c + d);
      length += (b - a).norm() + (d - a).norm();
      edges += 2;
      // Laplace-Beltrami weights: Delta f = (4 / A) sum_k (-coef_k) (f_k - f_v).
      for (int k = 0; k < 3; ++k) {
        lap += -g.coef[k] * (curvature_[static_cast<size_t>(ids[k])] - curvature_[v]);
      }
    });
    if (area <= tol::kMetricDegenerate || edges == 0) return x;
    const Vec3& n = normal_[v];
    const double mean_length = length / edges;
    const Vec3 m = centre / area;
    Vec3 move = opt_.relaxation * (m - x);
    move -= n * n.dot(move);  // tangential part only
    const double delta_h = 4.0 * lap / area;
    const double dt = opt_.flow_time_step * std::pow(mean_length, 4);
    double normal_step = dt * delta_h;
    const double cap = tol::kHexFlowMaxNormalStep * mean_length;
    normal_step = std::clamp(normal_step, -cap, cap);
    return x + move + normal_step * n;
  }

  // Interior: the centroids of the hexes around v weighted by their trilinear volumes.
  Vec3 interior_target(size_t v) const {
    Vec3 m = Vec3::Zero();
    double vol = 0.0;
    hex_of_vertex_.for_each(v, [&](std::int32_t hi) {
      const std::array<Vec3, 8> p = corners(mesh_.hexes.cells[static_cast<size_t>(hi)]);
      const double w = std::max(hex_volume(p), 0.0);
      Vec3 c = Vec3::Zero();
      for (const Vec3& q : p) c += q;
      m += w * c / 8.0;
      vol += w;
    });
    if (vol <= tol::kMetricDegenerate) return pts_[v];
    return pts_[v] + opt_.relaxation * (m / vol - pts_[v]);
  }

  // The local index of v in hex hi.
  int local_of(size_t v, std::int32_t hi) const {
    const Hex& h = mesh_.hexes.cells[static_cast<size_t>(hi)];
    for (int i = 0; i < 8; ++i)
      if (static_cast<size_t>(h[i]) == v) return i;
    return 0;
  }

  // An entry of the star cache of load_star().
  struct StarHex {
    std::int32_t hex;
    int local;
    double fixed;  // the smallest scaled Jacobian of the hex's 4 corners without v
  };

  // The star of v (its hexes and v's corner in each) and the smallest scaled Jacobian of the 4
  // corners of each hex that do not contain v (per hex and over the star): only v moves while v
  // is worked on, so that part is computed once per vertex (recomputed when another vertex moved
  // since: every write to another vertex's point goes through moved()).
  void load_star(size_t v) const {
    if (star_vertex_ == v) return;
    star_vertex_ = v;
    star_values_vertex_ = kNoVertex;
    star_.clear();
    star_fixed_min_ = 1.0;
    for (std::int64_t k = hex_of_vertex_.offset[v]; k < hex_of_vertex_.offset[v + 1]; ++k) {
      const std::int32_t hi = hex_of_vertex_.items[static_cast<size_t>(k)];
      const int i = local_of(v, hi);
      const std::array<Vec3, 8> p = corners(mesh_.hexes.cells[static_cast<size_t>(hi)]);
      double fixed = 1.0;
      for (int c : kFixedCorners[i]) {
        const auto& t = kHexCornerTets[c];
        fixed = std::min(fixed, scaled_det(p[t[1]] - p[t[0]], p[t[2]] - p[t[0]],
                                           p[t[3]] - p[t[0]]));
      }
      star_.push_back({hi, i, fixed});
      star_fixed_min_ = std::min(star_fixed_min_, fixed);
    }
  }

  // Called after the point of vertex u changed while u is not the vertex being worked on (a
  // joint move): the star cache of another vertex may hold u's old place.
  void moved(size_t u) const {
    if (star_vertex_ != u) star_vertex_ = kNoVertex;
  }

  // The 9-point scaled Jacobian of the star hex sh of the loaded star (its fixed corners from
  // the cache).
  double star_hex_value(const StarHex& sh) const {
    const std::array<Vec3, 8> p = corners(mesh_.hexes.cells[static_cast<size_t>(sh.hex)]);
    double s = sh.fixed;
    for (int c : kMovingCorners[sh.local]) {
      const auto& t = kHexCornerTets[c];
      s = std::min(s, scaled_det(p[t[1]] - p[t[0]], p[t[2]] - p[t[0]], p[t[3]] - p[t[0]]));
    }
    const auto x = principal_axes(p);
    return std::min(s, scaled_det(x[0], x[1], x[2]));
  }

  // The 9-point scaled Jacobian of every hex of v's star (in star_ order) at v's current place.
  const std::vector<double>& star_values(size_t v) const {
    load_star(v);
    if (star_values_vertex_ == v && star_values_at_ == pts_[v]) return star_values_;
    star_values_.resize(star_.size());
    for (size_t k = 0; k < star_.size(); ++k) star_values_[k] = star_hex_value(star_[k]);
    star_values_vertex_ = v;
    star_values_at_ = pts_[v];
    return star_values_;
  }

  // The smallest 9-point scaled Jacobian of the hexes around v; with `stop_below`, the scan may
  // stop at the first hex below it (the value returned is then some value below it).
  double local_min_sj(size_t v, double stop_below = -2.0) const {
    load_star(v);
    double s = star_fixed_min_;
    if (s < stop_below) return s;
    for (const StarHex& sh : star_) {
      s = std::min(s, star_hex_value(sh));
      if (s < stop_below) break;
    }
    return s;
  }

  // The part of the condition energy of the hexes around v that depends on v (the 4 corners of
  // each hex that contain v); +infinity when one of them is not positive.
  double local_energy(size_t v) const {
    load_star(v);
    double e = 0.0;
    for (const StarHex& sh : star_) {
      const std::array<Vec3, 8> p = corners(mesh_.hexes.cells[static_cast<size_t>(sh.hex)]);
      for (int c : kMovingCorners[sh.local]) e += corner_condition_energy(p, c);
    }
    return e;
  }

  // local_energy(v) and its gradient with respect to pts_[v] (analytic, see
  // corner_condition_energy_gradient); +infinity (gradient undefined) when a corner is not
  // positive.
  double local_energy_gradient(size_t v, Vec3* grad) const {
    load_star(v);
    double e = 0.0;
    *grad = Vec3::Zero();
    for (const StarHex& sh : star_) {
      const std::array<Vec3, 8> p = corners(mesh_.hexes.cells[static_cast<size_t>(sh.hex)]);
      for (int c : kMovingCorners[sh.local]) {
        e += corner_condition_energy_gradient(p, c, sh.local, grad);
        if (!std::isfinite(e)) return e;
      }
    }
    return e;
  }

  double surface_distance(const Vec3& x) const {
    if (distance_) return distance_(x);
    return project_ ? (project_(x) - x).norm() : 0.0;
  }

  // Where a boundary vertex lands when asked to go to `x`.
  Vec3 place(size_t v, const Vec3& x) const {
    if (!boundary_[v]) return x;
    if (project_) return project_(x);
    const Vec3& n = normal_[v];
    return x - n * n.dot(x - pts_[v]);
  }

  // Commits pts_[v] = candidate when the checks of the header pass: a boundary vertex ends no
  // further from the surface than max(surface_tolerance, old_dist), and every hex around it
  // stays valid and at or above min(its value before, floor) (per hex: a move may not take a good
  // hex down to the level of a bad neighbour, which is how the fitting of pillowed boundary
  // vertices lowered the brain's minimum); around an interior vertex the smallest value may not
  // drop unless it ends at or above floor (per hex there lowered the adaptive sphere's mean).
  bool accept(size_t v, const Vec3& candidate, double old_dist) {
    return accept(v, candidate, old_dist, opt_.accept_floor);
  }
  bool accept(size_t v, const Vec3& candidate, double old_dist, double floor) {
    if (!candidate.allFinite()) return false;
    if (boundary_[v] && project_) {
      const double d = surface_distance(candidate);
      if (d > std::max(opt_.surface_tolerance, old_dist)) return false;
    }
    const std::vector<double>& values = star_values(v);
    before_.assign(values.begin(), values.end());
    const Vec3 old = pts_[v];
    pts_[v] = candidate;
    if (boundary_[v] ? keeps_floor(before_, floor) : keeps_star_min(before_, floor)) return true;
    pts_[v] = old;
    return false;
  }

  // The rule for interior vertices: the smallest scaled Jacobian of the star stays valid and
  // does not drop, or ends at or above floor (before[k] as in keeps_floor).
  bool keeps_star_min(const std::vector<double>& before, double floor) const {
    double old_min = 1.0, now_min = 1.0;
    for (size_t k = 0; k < star_.size(); ++k) {
      old_min = std::min(old_min, before[k]);
      now_min = std::min(now_min, star_hex_value(star_[k]));
    }
    return now_min > tol::kHexValidScaledJacobian && (now_min >= old_min || now_min >= floor);
  }

  // Whether every hex of the loaded star (at the current place of its vertex) is valid and at
  // or above min(before[k], floor), before[k] its value before (star_values()).
  bool keeps_floor(const std::vector<double>& before, double floor) const {
    for (size_t k = 0; k < star_.size(); ++k) {
      const double need = std::max(std::min(before[k], floor), tol::kHexValidScaledJacobian);
      const double now = star_hex_value(star_[k]);
      if (!(now > tol::kHexValidScaledJacobian) || now < need) return false;
    }
    return true;
  }

  void try_move(size_t v, const Vec3& target, HexImproveStats& stats) {
    // Invalid neighbourhoods are left alone.
    if (local_min_sj(v) <= tol::kHexValidScaledJacobian) return;
    const double old_dist = boundary_[v] ? surface_distance(pts_[v]) : 0.0;
    const Vec3 x = pts_[v];
    double s = 1.0;
    for (int attempt = 0; attempt < 3; ++attempt, s *= 0.5) {
      if (accept(v, place(v, x + s * (target - x)), old_dist)) {
        ++stats.moves_accepted;
        return;
      }
    }
    if (boundary_[v] && project_) {
      // Part of the way to the projected target: a vertex off the surface approaches it.
      const Vec3 p = place(v, target);
      s = 0.5;
      for (int attempt = 0; attempt < 3; ++attempt, s *= 0.5) {
        if (accept(v, x + s * (p - x), old_dist)) {
          ++stats.moves_accepted;
          return;
        }
      }
    }
    ++stats.moves_rejected;
  }

  // One compass search at v (see maximin()); true when v moved.
  bool compass(size_t v, HexImproveStats& stats) {
    double best = local_min_sj(v);
    if (best <= tol::kHexValidScaledJacobian) return false;
    double length = 0.0;
    int count = 0;
    hex_of_vertex_.for_each(v, [&](std::int32_t hi) {
      for (std::int32_t u : mesh_.hexes.cells[static_cast<size_t>(hi)]) {
        if (static_cast<size_t>(u) == v) continue;
        length += (pts_[static_cast<size_t>(u)] - pts_[v]).norm();
        ++count;
      }
    });
    if (count == 0) return false;
    length /= count;
    Eigen::Matrix3d basis = Eigen::Matrix3d::Identity();
    if (boundary_[v]) {
      const Vec3& n = normal_[v];
      if (n.squaredNorm() < 0.5) return false;
      const Vec3 t1 = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
      basis.col(0) = t1;
      basis.col(1) = n.cross(t1);
      basis.col(2) = n;
    }
    const double old_dist = boundary_[v] && project_ ? surface_distance(pts_[v]) : 0.0;
    const double limit = std::max(opt_.surface_tolerance, old_dist);
    bool moved = false;
    double h = 0.25 * length;
    for (int level = 0; level < 6; ++level, h *= 0.5) {
      bool step_taken = true;
      for (int guard = 0; step_taken && guard < 8; ++guard) {
        step_taken = false;
        const int directions = boundary_[v] && !project_ ? 4 : 6;  // no projector: tangent only
        for (int k = 0; k < directions && !step_taken; ++k) {
          const Vec3 x = pts_[v];
          const Vec3 cand = x + (k % 2 ? -h : h) * basis.col(k / 2);
          if (boundary_[v] && project_ && surface_distance(cand) > limit) continue;
          pts_[v] = cand;
          const double s = local_min_sj(v, best + 1e-9);
          if (s > best + 1e-9) {
            best = s;
            step_taken = moved = true;
            ++stats.moves_accepted;
          } else {
            pts_[v] = x;
          }
        }
      }
    }
    return moved;
  }

  // Nonlinear conjugate gradients (Polak-Ribiere) on the sum of squared corner condition numbers
  // of the hexes around v, with the analytic gradient; boundary vertices move in their
  // tangent plane and are projected.
  void optimise_vertex(size_t v, HexImproveStats& stats) {
    if (local_min_sj(v) <= tol::kHexValidScaledJacobian) return;
    double length = 0.0;
    int count = 0;
    hex_of_vertex_.for_each(v, [&](std::int32_t hi) {
      const Hex& h = mesh_.hexes.cells[static_cast<size_t>(hi)];
      for (std::int32_t u : h) {
        if (static_cast<size_t>(u) == v) continue;
        length += (pts_[static_cast<size_t>(u)] - pts_[v]).norm();
        ++count;
      }
    });
    if (count == 0) return;
    length /= count;
    Eigen::Matrix3d basis = Eigen::Matrix3d::Identity();
    int dim = 3;
    if (boundary_[v]) {
      const Vec3& n = normal_[v];
      if (n.squaredNorm() < 0.5) return;
      const Vec3 t1 = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
      basis.col(0) = t1;
      basis.col(1) = n.cross(t1);
      dim = 2;
    }
    auto energy_at = [&](const Vec3& x) {
      const Vec3 old = pts_[v];
      pts_[v] = x;
      const double e = local_energy(v);
      pts_[v] = old;
      return e;
    };
    Vec3 dir_prev = Vec3::Zero(), grad_prev = Vec3::Zero();
    for (int it = 0; it < opt_.cg_iterations; ++it) {
      const Vec3 x = pts_[v];
      Vec3 full;
      const double e0 = local_energy_gradient(v, &full);
      if (!std::isfinite(e0)) return;
      Vec3 grad = Vec3::Zero();
      for (int k = 0; k < dim; ++k) grad += basis.col(k) * basis.col(k).dot(full);
      if (grad.norm() <= std::numeric_limits<double>::epsilon() * e0) return;
      Vec3 dir = -grad;
      if (it > 0 && grad_prev.squaredNorm() > 0) {
        const double beta = std::max(0.0, grad.dot(grad - grad_prev) / grad_prev.squaredNorm());
        dir += beta * dir_prev;
        if (dir.dot(grad) >= 0) dir = -grad;
      }
      double alpha = 0.2 * length / dir.norm();
      const double old_dist = boundary_[v] ? surface_distance(x) : 0.0;
      bool moved = false;
      for (int ls = 0; ls < 8 && !moved; ++ls, alpha *= 0.5) {
        // On the boundary: the projected step, else the step in the tangent plane.
        for (int variant = 0; variant < (boundary_[v] && project_ ? 2 : 1) && !moved; ++variant) {
          const Vec3 cand = variant == 0 ? place(v, x + alpha * dir) : Vec3(x + alpha * dir);
          if (energy_at(cand) >= e0) continue;
          if (accept(v, cand, old_dist)) moved = true;
        }
      }
      if (!moved) {
        ++stats.moves_rejected;
        return;
      }
      ++stats.moves_accepted;
      grad_prev = grad;
      dir_prev = dir;
    }
  }

  Mesh& mesh_;
  const HexImproveOptions& opt_;
  const SurfaceProjector& project_;
  const SurfaceDistance& distance_;
  std::vector<Vec3>& pts_;
  Csr hex_of_vertex_, quad_of_vertex_, neighbours_;
  std::vector<int> depth_;  // edge rings below the boundary (-1: deeper than band_rings)
  std::vector<Quad> quads_;
  std::vector<char> used_, boundary_, fixed_, active_;
  std::vector<char> dirty_;  // the vertices the next full sweep visits
  std::vector<double> curvature_;
  std::vector<Vec3> normal_;
  // The star cache of load_star().
  static constexpr size_t kNoVertex = static_cast<size_t>(-1);
  mutable size_t star_vertex_ = kNoVertex;
  mutable std::vector<StarHex> star_;
  mutable double star_fixed_min_ = 1.0;
  // star_values() of star_values_vertex_ at star_values_at_.
  mutable std::vector<double> star_values_;
  std::vector<double> before_;  // scratch of accept()
  mutable size_t star_values_vertex_ = kNoVertex;
  mutable Vec3 star_values_at_ = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
};

void sj_summary(const Mesh& mesh, double* min_out, double* mean_out) {
  double mn = 1.0, sum = 0.0;
  for (const Hex& h : mesh.hexes.cells) {
    std::array<Vec3, 8> p;
    for (int i = 0; i < 8; ++i) p[i] = mesh.points[static_cast<size_t>(h[i])];
    const double s = hex_scaled_jacobian9(p);
    mn = std::min(mn, s);
    sum += s;
  }
  *min_out = mesh.hexes.empty() ? 0.0 : mn;
  *mean_out = mesh.hexes.empty() ? 0.0 : sum / static_cast<double>(mesh.hexes.size());
}

void check_options(const HexImproveOptions& o) {
  auto bad = [](const std::string& name, double value, const std::string& accepted) {
    throw InputError("hex improvement option " + name + " = " + std::to_string(value) +
                     ": accepted " + accepted);
  };
  if (o.smoothing_iterations < 0) bad("smoothing_iterations", o.smoothing_iterations, ">= 0");
  if (!(o.relaxation > 0 && o.relaxation <= 1)) bad("relaxation", o.relaxation, "(0, 1]");
  if (!(o.flow_time_step >= 0) || !std::isfinite(o.flow_time_step))
    bad("flow_time_step", o.flow_time_step, "a finite number >= 0");
  if (o.optimisation_rounds < 0) bad("optimisation_rounds", o.optimisation_rounds, ">= 0");
  if (o.cg_iterations < 0) bad("cg_iterations", o.cg_iterations, ">= 0");
  if (o.fit_iterations < 0) bad("fit_iterations", o.fit_iterations, ">= 0");
  if (o.band_rings < 0) bad("band_rings", o.band_rings, ">= 0");
  if (o.maximin_rounds < 0) bad("maximin_rounds", o.maximin_rounds, ">= 0");
  if (!(o.raise_below >= 0 && o.raise_below <= 1)) bad("raise_below", o.raise_below, "[0, 1]");
  if (o.approach_rounds < 0) bad("approach_rounds", o.approach_rounds, ">= 0");
  if (!(o.approach_floor > 0 && o.approach_floor <= 1))
    bad("approach_floor", o.approach_floor, "(0, 1]");
  if (!(o.accept_floor > 0 && o.accept_floor <= 1)) bad("accept_floor", o.accept_floor, "(0, 1]");
  if (!(o.feature_angle_deg > 0 && o.feature_angle_deg <= 180))
    bad("feature_angle_deg", o.feature_angle_deg, "(0, 180] degrees");
  if (!(o.surface_tolerance >= 0) || !std::isfinite(o.surface_tolerance))
    bad("surface_tolerance", o.surface_tolerance, "a finite number >= 0 (mm)");
}

}  // namespace

double hex_scaled_jacobian9(const std::array<Vec3, 8>& p) {
  double s = 1.0;
  for (const auto& t : kHexCornerTets)
    s = std::min(s, scaled_det(p[t[1]] - p[t[0]], p[t[2]] - p[t[0]], p[t[3]] - p[t[0]]));
  const auto x = principal_axes(p);
  return std::min(s, scaled_det(x[0], x[1], x[2]));
}

double hex_vertex_condition_energy(const std::array<Vec3, 8>& p, int i, Vec3* gradient) {
  if (i < 0 || i > 7) throw InputError("hex_vertex_condition_energy: local vertex " + std::to_string(i) + " is not in 0..7");
  Vec3 g = Vec3::Zero();
  double e = 0.0;
  for (int c : kMovingCorners[static_cast<size_t>(i)]) e += corner_condition_energy_gradient(p, c, i, &g);
  if (gradient) *gradient = g;
  return e;
}

double hex_condition(const std::array<Vec3, 8>& p) {
  double worst = 0.0;
  for (const auto& t : kHexCornerTets) {
    const Vec3 c1 = p[t[1]] - p[t[0]], c2 = p[t[2]] - p[t[0]], c3 = p[t[3]] - p[t[0]];
    const double det = c1.dot(c2.cross(c3));
    if (det <= tol::kMetricDegenerate) return kMetricMax;
    const double f = std::sqrt(c1.squaredNorm() + c2.squaredNorm() + c3.squaredNorm());
    const double g = std::sqrt(c2.cross(c3).squaredNorm() + c3.cross(c1).squaredNorm() +
                               c1.cross(c2).squaredNorm());
    worst = std::max(worst, f * g / (3.0 * det));
  }
  return worst;
}

void improve_hexes(Mesh& mesh, const HexImproveOptions& options, const SurfaceProjector& project,
                   HexImproveStats* stats, const SurfaceDistance& distance) {
  check_options(options);
  check_vertex_ids(mesh);
  HexImproveStats local;
  HexImproveStats& s = stats ? *stats : local;
  s = HexImproveStats{};
  sj_summary(mesh, &s.min_scaled_jacobian_before, &s.mean_scaled_jacobian_before);
  if (!mesh.hexes.empty()) {
    auto t = std::chrono::steady_clock::now();
    double c = process_cpu_seconds();
    HexImprover improver(mesh, options, project, distance);
    s.seconds_setup = seconds_since(t);
    s.cpu_seconds_setup = process_cpu_seconds() - c;
    s.boundary_vertices = improver.boundary_count();
    s.fixed_vertices = improver.fixed_count();
    s.active_vertices = improver.active_count();
    improver.smooth(s);
    t = std::chrono::steady_clock::now();
    c = process_cpu_seconds();
    improver.optimise(s);
    s.seconds_optimise = seconds_since(t);
    s.cpu_seconds_optimise = process_cpu_seconds() - c;
    t = std::chrono::steady_clock::now();
    c = process_cpu_seconds();
    improver.maximin(s);
    s.seconds_maximin = seconds_since(t);
    s.cpu_seconds_maximin = process_cpu_seconds() - c;
    s.max_surface_distance = improver.max_surface_distance();
    s.far_vertices = improver.far_count();
  }
  sj_summary(mesh, &s.min_scaled_jacobian_after, &s.mean_scaled_jacobian_after);
}

}  // namespace octomesh
