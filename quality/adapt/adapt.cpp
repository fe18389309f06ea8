#include "quality/adapt/adapt.h"

#include <Eigen/Eigenvalues>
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
// Returns the metric and writes its logarithm to *log_m.
Mat3 metric_at(const AdaptMesh& am, const std::vector<std::int32_t>& ball, const Vec3& x,
               const AdaptOptions& o, Mat3* log_m) {
  if (o.exact_metric) {
    const Mat3 m = o.exact_metric(x);
    *log_m = metric_log(m);
    return m;
  }
  double best = -std::numeric_limits<double>::infinity();
  Mat3 best_m = Mat3::Identity();
  *log_m = Mat3::Zero();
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
      *log_m = s / sum;
      best_m = metric_exp_fast(*log_m);
    }
  }
  return best_m;
}

// The vertices sharing a tet with v (sorted, unique).
std::vector<std::int32_t> neighbours(const AdaptMesh& am, std::int32_t v) {
  std::vector<std::int32_t> nbrs;
  for (auto t : am.ball[v]) {
    for (auto w : am.tets[t]) {
      if (w != v) nbrs.push_back(w);
    }
  }
  std::sort(nbrs.begin(), nbrs.end());
  nbrs.erase(std::unique(nbrs.begin(), nbrs.end()), nbrs.end());
  return nbrs;
}

// Where v would be if each neighbour w placed it at unit metric distance along the current
// direction w -> v (the average of these points).
Vec3 unit_length_target(const AdaptMesh& am, std::int32_t v, const std::vector<std::int32_t>& nbrs) {
  Vec3 target = Vec3::Zero();
  for (auto w : nbrs) {
    const double l = std::max(edge_length(am, v, w), 1e-12);
    target += am.points[w] + (am.points[v] - am.points[w]) / l;
  }
  return target / static_cast<double>(nbrs.size());
}

// The patch a surface vertex may slide on: -1 for an interior vertex, -2 when it may not move.
std::int32_t move_patch(const AdaptMesh& am, std::int32_t v) {
  if (am.kind[v] == VertexKind::kRidge || am.kind[v] == VertexKind::kCorner) return -2;
  if (am.kind[v] == VertexKind::kInterior) return -1;
  const auto patches = vertex_patches(am, v);
  return patches.size() == 1 ? patches[0] : -2;
}

// Sum over the edges at v of (ln l)^2, with v at x and metric m there.
double length_energy(const AdaptMesh& am, std::int32_t v, const std::vector<std::int32_t>& nbrs,
                     const Vec3& x, const Mat3& m) {
  double e = 0;
  for (auto w : nbrs) {
    const double l = edge_length(x, am.points[w], m, am.metric[w]);
    const double g = std::log(std::max(l, 1e-12));
    e += g * g;
  }
  return e;
}

std::int64_t collapse_pass(AdaptMesh& am, const AdaptOptions& o, double max_edge,
                           AdaptStats& s) {
  std::vector<std::pair<double, std::pair<std::int32_t, std::int32_t>>> todo;
  for (const auto& [a, b] : live_edges(am)) {
    const double l = edge_length(am, a, b);
    if (l < o.collapse_below) todo.push_back({l, {a, b}});
  }
  std::sort(todo.begin(), todo.end());
  AcceptCriteria c;
  c.min_quality = o.quality_floor;
  c.max_edge = max_edge;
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

// When a swap or move last failed at a tet / vertex (am.clock then); an attempt is repeated only
// after a cavity touched one of its vertices since (AdaptMesh::vertex_stamp).
struct Memo {
  std::vector<std::uint64_t> tet_tried, vertex_tried, smooth_tried, sliver_tried;
  bool fresh_tet(const AdaptMesh& am, std::int32_t t) {
    if (tet_tried.size() < am.tets.size()) tet_tried.resize(am.tets.size(), 0);
    for (auto v : am.tets[t]) {
      if (am.vertex_stamp[v] > tet_tried[t]) return true;
    }
    return false;
  }
  bool fresh_vertex(const AdaptMesh& am, std::int32_t v) {
    if (vertex_tried.size() < am.points.size()) vertex_tried.resize(am.points.size(), 0);
    return am.vertex_stamp[v] > vertex_tried[v];
  }
};

std::int64_t swap_pass(AdaptMesh& am, double below, AdaptStats& s, Memo& memo) {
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
    if (!am.tet_alive(t) || !memo.fresh_tet(am, t)) continue;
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
    if (changed) {
      ++done;
    } else {
      memo.tet_tried[t] = am.clock;
    }
  }
  return done;
}

std::int64_t move_pass(AdaptMesh& am, const AdaptOptions& o, double below, AdaptStats& s,
                       Memo& memo) {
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
    if (!mark[v] || !am.vertex_alive[v] || !memo.fresh_vertex(am, v)) continue;
    if (am.kind[v] == VertexKind::kRidge || am.kind[v] == VertexKind::kCorner) continue;
    std::int32_t patch = -1;
    if (am.kind[v] == VertexKind::kSurface) {
      const auto patches = vertex_patches(am, v);
      if (patches.size() != 1) continue;
      patch = patches[0];
    }
    const Vec3 target = unit_length_target(am, v, neighbours(am, v));
    bool moved = false;
    for (double omega : {1.0, 0.5, 0.25}) {
      Vec3 x = am.points[v] + omega * (target - am.points[v]);
      if (patch >= 0) x = project_to_patch(am, patch, x);
      Mat3 log_m;
      const Mat3 m = metric_at(am, am.ball[v], x, o, &log_m);
      const CavityStatus st = move_vertex(am, v, x, m, c, &log_m);
      if (st == CavityStatus::kOk) {
        moved = true;
        break;
      }
    }
    if (moved) {
      ++done;
      ++s.moves;
    } else {
      memo.vertex_tried[v] = am.clock;
    }
  }
  return done;
}


// Moves every free vertex towards unit_length_target when that lowers the sum of (ln l)^2 over its
// edges and keeps every tet of its ball at quality >= min(o.smooth_quality, the ball's worst).
std::int64_t smooth_pass(AdaptMesh& am, const AdaptOptions& o, AdaptStats& s, Memo& memo) {
  AcceptCriteria c;
  c.min_quality = o.smooth_quality;
  std::int64_t done = 0;
  const auto n = static_cast<std::int32_t>(am.points.size());
  for (std::int32_t v = 0; v < n; ++v) {
    if (!am.vertex_alive[v] || am.ball[v].empty()) continue;
    if (memo.smooth_tried.size() < am.points.size()) memo.smooth_tried.resize(am.points.size(), 0);
    if (am.vertex_stamp[v] <= memo.smooth_tried[v]) continue;
    const std::int32_t patch = move_patch(am, v);
    if (patch == -2) continue;
    const auto nbrs = neighbours(am, v);
    const Vec3 target = unit_length_target(am, v, nbrs);
    const double e0 = length_energy(am, v, nbrs, am.points[v], am.metric[v]);
    bool moved = false;
    for (double omega : {1.0, 0.5}) {
      Vec3 x = am.points[v] + omega * (target - am.points[v]);
      if (patch >= 0) x = project_to_patch(am, patch, x);
      Mat3 log_m;
      const Mat3 m = metric_at(am, am.ball[v], x, o, &log_m);
      if (length_energy(am, v, nbrs, x, m) >= e0) continue;
      if (move_vertex(am, v, x, m, c, &log_m) == CavityStatus::kOk) {
        moved = true;
        break;
      }
    }
    if (moved) {
      ++done;
      ++s.smooths;
    } else {
      memo.smooth_tried[v] = am.clock;
    }
  }
  return done;
}

// Sliver removal: for every tet below o.sliver_below (worst first), every operation of the cavity
// operator that could remove it is planned: the collapse of each of its edges (both ways; new
// edges up to o.sliver_max_edge), the split of its longest edge, and the relocation of each free
// vertex along the axes of its metric (steps of 0.3 and 0.1 sizes). Of the plans that raise the
// worst quality of their cavity, the one with the best new worst quality is applied.
std::int64_t sliver_pass(AdaptMesh& am, const AdaptOptions& o, AdaptStats& s, Memo& memo) {
  std::vector<std::pair<double, std::int32_t>> bad;
  for (size_t t = 0; t < am.tets.size(); ++t) {
    if (!am.tet_alive(static_cast<std::int32_t>(t))) continue;
    const double q = tet_quality(am, static_cast<std::int32_t>(t));
    if (q < o.sliver_below) bad.push_back({q, static_cast<std::int32_t>(t)});
  }
  std::sort(bad.begin(), bad.end());
  AcceptCriteria c;
  c.improve = true;
  AcceptCriteria cc = c;
  cc.max_edge = o.sliver_max_edge;
  std::int64_t done = 0;
  if (memo.sliver_tried.size() < am.tets.size()) memo.sliver_tried.resize(am.tets.size(), 0);
  for (const auto& [q0, t] : bad) {
    if (!am.tet_alive(t)) continue;
    if (memo.sliver_tried.size() < am.tets.size()) memo.sliver_tried.resize(am.tets.size(), 0);
    bool fresh = false;
    for (auto v : am.tets[t]) fresh |= am.vertex_stamp[v] > memo.sliver_tried[t];
    if (!fresh) continue;
    const auto v = am.tets[t];
    double best_q = -1e300;
    CavityRequest best_req;
    CavityPlan best_plan;
    auto consider = [&](const CavityRequest& req, const AcceptCriteria& crit) {
      CavityPlan plan;
      double q = 0;
      if (check_request(am, req, crit, &plan, &q) == CavityStatus::kOk && q > best_q) {
        best_q = q;
        best_req = req;
        best_plan = std::move(plan);
      }
    };
    double longest = -1;
    int la = 0, lb = 1;
    for (int i = 0; i < 4; ++i) {
      for (int j = i + 1; j < 4; ++j) {
        CavityRequest req;
        if (collapse_request(am, v[j], v[i], &req) == CavityStatus::kOk) consider(req, cc);
        if (collapse_request(am, v[i], v[j], &req) == CavityStatus::kOk) consider(req, cc);
        const double l = edge_length(am, v[i], v[j]);
        if (l > longest) {
          longest = l;
          la = i;
          lb = j;
        }
      }
    }
    {
      CavityRequest req;
      if (split_request(am, v[la], v[lb], &req) == CavityStatus::kOk) consider(req, c);
    }
    for (int i = 0; i < 4; ++i) {
      const std::int32_t w = v[i];
      const std::int32_t patch = move_patch(am, w);
      if (patch == -2) continue;
      const Eigen::SelfAdjointEigenSolver<Mat3> es(am.metric[w]);
      for (int axis = 0; axis < 3; ++axis) {
        const Vec3 dir = es.eigenvectors().col(axis) / std::sqrt(es.eigenvalues()[axis]);
        for (double step : {0.3, -0.3, 0.1, -0.1}) {
          Vec3 x = am.points[w] + step * dir;
          if (patch >= 0) x = project_to_patch(am, patch, x);
          Mat3 log_m;
          const Mat3 m = metric_at(am, am.ball[w], x, o, &log_m);
          CavityRequest req;
          if (move_request(am, w, x, m, &log_m, &req) == CavityStatus::kOk) consider(req, c);
        }
      }
    }
    if (best_q > -1e300) {
      const std::int32_t p = apply_cavity(am, best_req, best_plan);
      if (best_req.point < 0 && o.exact_metric) {
        am.metric[p] = o.exact_metric(am.points[p]);
        am.log_metric[p] = metric_log(am.metric[p]);
        refresh_quality(am, p);
      }
      ++done;
      ++s.sliver_fixes;
    } else {
      memo.sliver_tried[t] = am.clock;
    }
  }
  return done;
}

}  // namespace

void adapt(AdaptMesh& am, const AdaptOptions& o, AdaptStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  AdaptStats local;
  AdaptStats& s = stats ? *stats : local;
  Memo memo;
  auto now = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  // Relaxed passes first (collapses may create edges up to collapse_max_edge_relaxed, which the
  // splits then cut), strict ones (collapse_max_edge) once the relaxed ones changed little.
  int relaxed_left = o.relaxed_passes;
  for (int pass = 0; pass < o.max_passes; ++pass) {
    ++s.passes;
    const bool relaxed = relaxed_left > 0;
    const double t0 = now();
    const std::int64_t collapsed =
        collapse_pass(am, o, relaxed ? o.collapse_max_edge_relaxed : o.collapse_max_edge, s);
    const double t1 = now();
    const std::int64_t split = split_pass(am, o, s);
    const double t2 = now();
    std::int64_t swapped = 0, moved = 0;
    for (int k = 0; k < o.optimize_sweeps; ++k) {
      swapped += swap_pass(am, o.optimize_below, s, memo);
      if (o.smooth) moved += smooth_pass(am, o, s, memo);
      moved += move_pass(am, o, o.optimize_below, s, memo);
    }
    const double t3 = now();
    const double edges = static_cast<double>(am.live_tets()) * 1.2;
    if (o.verbose) {
      std::fprintf(stderr,
                   "adapt pass %d%s: %lld collapses (%.1f s), %lld splits (%.1f s), %lld swaps + "
                   "%lld moves (%.1f s), %lld tets\n",
                   pass + 1, relaxed ? " (relaxed)" : "", static_cast<long long>(collapsed),
                   t1 - t0, static_cast<long long>(split), t2 - t1,
                   static_cast<long long>(swapped), static_cast<long long>(moved), t3 - t2,
                   static_cast<long long>(am.live_tets()));
    }
    const bool settled = static_cast<double>(collapsed + split) < o.stop_fraction * edges;
    if (relaxed) {
      --relaxed_left;
      if (settled) relaxed_left = 0;
    } else if (settled) {
      break;
    }
  }
  for (int k = 0; k < o.final_sweeps; ++k) {
    std::int64_t changed = swap_pass(am, o.final_optimize_below, s, memo);
    if (o.smooth) changed += smooth_pass(am, o, s, memo);
    changed += move_pass(am, o, o.final_optimize_below, s, memo);
    changed += sliver_pass(am, o, s, memo);
    changed += swap_pass(am, o.final_optimize_below, s, memo);
    if (changed == 0) break;
  }
  if (o.verbose) std::fprintf(stderr, "adapt final sweeps done (%.1f s)\n", now());
  s.seconds += now();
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
