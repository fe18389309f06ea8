#include "quality/adapt/adapt.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>

#include "common/errors.h"
#include "quality/predicates.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

// The metric at x for a vertex whose ball is `ball`: exact when known, else log-Euclidean
// interpolated in the ball's tet that holds x (barycentric), else at the nearest vertex.
Mat3 metric_at(const AdaptMesh& am, const std::vector<std::int32_t>& ball, const Vec3& x,
               const AdaptOptions& o) {
  if (o.exact_metric) return o.exact_metric(x);
  double best = -std::numeric_limits<double>::infinity();
  Mat3 best_m = Mat3::Identity();
  for (auto t : ball) {
    const auto& v = am.tets[t];
    const Vec3& a = am.points[v[0]];
    Eigen::Matrix3d j;
    j.col(0) = am.points[v[1]] - a;
    j.col(1) = am.points[v[2]] - a;
    j.col(2) = am.points[v[3]] - a;
    const Vec3 l = j.inverse() * (x - a);
    const double w[4] = {1.0 - l.sum(), l[0], l[1], l[2]};
    const double worst = std::min(std::min(w[0], w[1]), std::min(w[2], w[3]));
    if (worst > best) {
      best = worst;
      Mat3 s = Mat3::Zero();
      for (int i = 0; i < 4; ++i) s += std::max(0.0, w[i]) * am.log_metric[v[i]];
      const double sum =
          std::max(0.0, w[0]) + std::max(0.0, w[1]) + std::max(0.0, w[2]) + std::max(0.0, w[3]);
      best_m = metric_exp(s / sum);
    }
  }
  return best_m;
}

std::int64_t collapse_pass(AdaptMesh& am, const AdaptOptions& o, AdaptStats& s) {
  std::vector<std::pair<double, std::pair<std::int32_t, std::int32_t>>> todo;
  for (const auto& [a, b] : live_edges(am)) {
    const double l = edge_length(am, a, b);
    if (l < o.collapse_below) todo.push_back({l, {a, b}});
  }
  std::sort(todo.begin(), todo.end());
  AcceptCriteria c;
  c.min_quality = o.quality_floor;
  c.max_edge = o.collapse_max_edge;
  std::int64_t done = 0;
  for (const auto& [l0, e] : todo) {
    auto [a, b] = e;
    if (!am.vertex_alive[a] || !am.vertex_alive[b]) continue;
    if (edge_shell(am, a, b).empty()) continue;
    if (edge_length(am, a, b) >= o.collapse_below) continue;
    // Remove the vertex with fewer constraints first.
    if (am.kind[a] < am.kind[b]) std::swap(a, b);
    CavityStatus st = collapse_edge(am, b, a, c);
    if (st != CavityStatus::kOk) st = collapse_edge(am, a, b, c);
    if (st == CavityStatus::kOk) {
      ++done;
      ++s.collapses;
    } else {
      ++s.refused_collapses[static_cast<int>(st)];
    }
  }
  return done;
}

std::int64_t split_pass(AdaptMesh& am, const AdaptOptions& o, AdaptStats& s) {
  std::vector<std::pair<double, std::pair<std::int32_t, std::int32_t>>> todo;
  for (const auto& [a, b] : live_edges(am)) {
    const double l = edge_length(am, a, b);
    if (l > o.split_above) todo.push_back({-l, {a, b}});
  }
  std::sort(todo.begin(), todo.end());
  AcceptCriteria c;
  c.min_quality = o.quality_floor;
  c.relative = o.split_relative;
  std::int64_t done = 0;
  for (const auto& [l0, e] : todo) {
    const auto [a, b] = e;
    if (edge_shell(am, a, b).empty()) continue;
    std::int32_t p = -1;
    AcceptCriteria ce = c;
    if (-l0 > o.split_any_above) ce.relative = 0.0;
    const CavityStatus st = split_edge(am, a, b, ce, &p);
    if (st == CavityStatus::kOk) {
      ++done;
      ++s.splits;
      if (o.exact_metric) {
        am.metric[p] = o.exact_metric(am.points[p]);
        am.log_metric[p] = metric_log(am.metric[p]);
        refresh_quality(am, p);
      }
    } else {
      ++s.refused_splits[static_cast<int>(st)];
    }
  }
  return done;
}

std::int64_t swap_pass(AdaptMesh& am, double below, AdaptStats& s) {
  AcceptCriteria c;
  c.improve = true;
  std::vector<std::pair<double, std::int32_t>> bad;
  for (size_t t = 0; t < am.tets.size(); ++t) {
    if (!am.tet_alive(static_cast<std::int32_t>(t))) continue;
    const double q = tet_quality(am, static_cast<std::int32_t>(t));
    if (q < below) bad.push_back({q, static_cast<std::int32_t>(t)});
  }
  std::sort(bad.begin(), bad.end());
  std::int64_t done = 0;
  for (const auto& [q0, t] : bad) {
    if (!am.tet_alive(t)) continue;
    const auto v = am.tets[t];
    bool changed = false;
    for (int i = 0; i < 4 && !changed; ++i) {
      for (int j = i + 1; j < 4 && !changed; ++j) {
        if (swap_edge(am, v[i], v[j], c) == CavityStatus::kOk) {
          changed = true;
          ++s.edge_swaps;
        }
      }
    }
    for (int f = 0; f < 4 && !changed; ++f) {
      if (!am.tet_alive(t) || am.tets[t] != v) break;
      if (swap_face(am, t, f, c) == CavityStatus::kOk) {
        changed = true;
        ++s.face_swaps;
      }
    }
    if (changed) ++done;
  }
  return done;
}

std::int64_t move_pass(AdaptMesh& am, const AdaptOptions& o, double below, AdaptStats& s) {
  std::vector<char> mark(am.points.size(), 0);
  for (size_t t = 0; t < am.tets.size(); ++t) {
    if (!am.tet_alive(static_cast<std::int32_t>(t))) continue;
    if (tet_quality(am, static_cast<std::int32_t>(t)) < below) {
      for (auto v : am.tets[t]) mark[v] = 1;
    }
  }
  AcceptCriteria c;
  c.improve = true;
  std::int64_t done = 0;
  for (size_t vi = 0; vi < mark.size(); ++vi) {
    const auto v = static_cast<std::int32_t>(vi);
    if (!mark[v] || !am.vertex_alive[v]) continue;
    if (am.kind[v] == VertexKind::kRidge || am.kind[v] == VertexKind::kCorner) continue;
    std::int32_t patch = -1;
    if (am.kind[v] == VertexKind::kSurface) {
      const auto patches = vertex_patches(am, v);
      if (patches.size() != 1) continue;
      patch = patches[0];
    }
    // Each neighbour w would like v at unit metric distance along the current direction.
    std::vector<std::int32_t> nbrs;
    for (auto t : am.ball[v]) {
      for (auto w : am.tets[t]) {
        if (w != v) nbrs.push_back(w);
      }
    }
    std::sort(nbrs.begin(), nbrs.end());
    nbrs.erase(std::unique(nbrs.begin(), nbrs.end()), nbrs.end());
    Vec3 target = Vec3::Zero();
    for (auto w : nbrs) {
      const double l = std::max(edge_length(am, v, w), 1e-12);
      target += am.points[w] + (am.points[v] - am.points[w]) / l;
    }
    target /= static_cast<double>(nbrs.size());
    bool moved = false;
    for (double omega : {1.0, 0.5, 0.25}) {
      Vec3 x = am.points[v] + omega * (target - am.points[v]);
      if (patch >= 0) x = project_to_patch(am, patch, x);
      const Mat3 m = metric_at(am, am.ball[v], x, o);
      const CavityStatus st = move_vertex(am, v, x, m, c);
      if (st == CavityStatus::kOk) {
        moved = true;
        break;
      }
    }
    if (moved) {
      ++done;
      ++s.moves;
    }
  }
  return done;
}

}  // namespace

void adapt(AdaptMesh& am, const AdaptOptions& o, AdaptStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  AdaptStats local;
  AdaptStats& s = stats ? *stats : local;
  for (int pass = 0; pass < o.max_passes; ++pass) {
    ++s.passes;
    auto now = [&] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    const double t0 = now();
    const std::int64_t collapsed = collapse_pass(am, o, s);
    const double t1 = now();
    const std::int64_t split = split_pass(am, o, s);
    const double t2 = now();
    std::int64_t swapped = 0, moved = 0;
    for (int k = 0; k < o.optimize_sweeps; ++k) {
      swapped += swap_pass(am, o.optimize_below, s);
      moved += move_pass(am, o, o.optimize_below, s);
    }
    const double t3 = now();
    const double edges = static_cast<double>(am.live_tets()) * 1.2;
    if (o.verbose) {
      std::fprintf(stderr,
                   "adapt pass %d: %lld collapses (%.1f s), %lld splits (%.1f s), %lld swaps + "
                   "%lld moves (%.1f s), %lld tets\n",
                   pass + 1, static_cast<long long>(collapsed), t1 - t0,
                   static_cast<long long>(split), t2 - t1, static_cast<long long>(swapped),
                   static_cast<long long>(moved), t3 - t2, static_cast<long long>(am.live_tets()));
    }
    if (static_cast<double>(collapsed + split) < o.stop_fraction * edges) break;
  }
  for (int k = 0; k < o.final_sweeps; ++k) {
    const std::int64_t changed =
        swap_pass(am, o.final_optimize_below, s) + move_pass(am, o, o.final_optimize_below, s);
    if (changed == 0) break;
  }
  s.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Mesh adapt_mesh(const Mesh& mesh, const MetricField& field, const AdaptOptions& options,
                AdaptStats* stats, MetricField* out_field) {
  AdaptMesh am = make_adapt_mesh(mesh, field, options.ridge_angle_deg);
  adapt(am, options, stats);
  if (out_field) out_field->clear();
  return to_mesh(am, out_field, true);
}

Mesh cube_mesh(int n, double size) {
  if (n < 1) throw InputError("cube mesh: " + std::to_string(n) + " cells: accepted >= 1");
  Mesh m;
  const int np = n + 1;
  auto id = [np](int i, int j, int k) { return static_cast<std::int32_t>((k * np + j) * np + i); };
  for (int k = 0; k < np; ++k) {
    for (int j = 0; j < np; ++j) {
      for (int i = 0; i < np; ++i) {
        m.points.emplace_back(size * i / n, size * j / n, size * k / n);
      }
    }
  }
  // Kuhn split: the 6 paths from corner 000 to 111 along +x, +y, +z in every order.
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        for (const auto& p : perms) {
          int c[3] = {i, j, k};
          std::array<std::int32_t, 4> t;
          t[0] = id(c[0], c[1], c[2]);
          for (int s = 0; s < 3; ++s) {
            ++c[p[s]];
            t[s + 1] = id(c[0], c[1], c[2]);
          }
          if (orient3d(m.points[t[0]], m.points[t[1]], m.points[t[2]], m.points[t[3]]) < 0) {
            std::swap(t[2], t[3]);
          }
          m.tets.add(t);
        }
      }
    }
  }
  return m;
}

}  // namespace octomesh
