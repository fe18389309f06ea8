#include "quality/adapt/cavity.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "common/tolerances.h"
#include "quality/predicates.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

constexpr std::int32_t kNewPoint = -2;
// Edge swaps are tried on shells of at most this many tets (the fans of larger rings rarely win).
constexpr size_t kMaxSwapShell = 8;

// A face of the cavity's boundary, oriented with its normal pointing out of the cavity.
struct CavityFace {
  std::array<std::int32_t, 3> v;
  std::int32_t owner;     // cavity tet holding it
  std::int32_t neighbor;  // tet across it (-1: boundary of the mesh)
  int local;              // its index in kTetFaces for the owner
  bool dropped;           // not reconnected (holds P, a removed vertex or the removed edge)
};

template <typename C, typename T>
bool has(const C& c, const T& x) {
  return std::find(c.begin(), c.end(), x) != c.end();
}

bool face_has(const std::array<std::int32_t, 3>& f, std::int32_t x) {
  return f[0] == x || f[1] == x || f[2] == x;
}

// Where a vertex of a planned tet is, and its log-metric (P taken from the request).
struct PlanGeometry {
  const AdaptMesh& am;
  const CavityRequest& req;
  PlanGeometry(const AdaptMesh& m, const CavityRequest& r) : am(m), req(r) {}
  bool is_p(std::int32_t id) const { return id == kNewPoint || id == req.point; }
  const Vec3& pos(std::int32_t id) const { return is_p(id) ? req.position : am.points[id]; }
  const Mat3& log(std::int32_t id) const { return is_p(id) ? req.log_metric : am.log_metric[id]; }
  const Mat3& metric(std::int32_t id) const { return is_p(id) ? req.metric : am.metric[id]; }
  double quality(const std::array<std::int32_t, 4>& t) const {
    const Mat3 m = metric_exp_fast(0.25 * (log(t[0]) + log(t[1]) + log(t[2]) + log(t[3])));
    return tet_quality_in_metric({pos(t[0]), pos(t[1]), pos(t[2]), pos(t[3])}, m);
  }
};

Vec3 unit_normal(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  const double len = n.norm();
  return len > 0 ? Vec3(n / len) : Vec3(Vec3::Zero());
}

// The faces of the cavity's boundary: faces of cavity tets found once among them. Whether a face
// lies on the mesh boundary is read from the boundary map; the tet across an inner face is looked
// up only when the correction needs it (neighbor == kUnknownNeighbor).
constexpr std::int32_t kUnknownNeighbor = -3;

void collect_faces(const AdaptMesh& am, const CavityRequest& req,
                   const std::vector<std::int32_t>& cav, std::int32_t p,
                   std::vector<CavityFace>* faces) {
  struct Local {
    FaceKey key;
    std::int32_t tet;
    int f;
  };
  std::vector<Local> all;
  all.reserve(cav.size() * 4);
  for (auto t : cav) {
    const auto& v = am.tets[t];
    for (int f = 0; f < 4; ++f) {
      const auto& lf = kTetFaces[f];
      all.push_back({face_key(v[lf[0]], v[lf[1]], v[lf[2]]), t, f});
    }
  }
  std::sort(all.begin(), all.end(), [](const Local& x, const Local& y) { return x.key < y.key; });
  faces->clear();
  for (size_t i = 0; i < all.size();) {
    size_t j = i;
    while (j < all.size() && all[j].key == all[i].key) ++j;
    if (j - i == 1) {
      const auto& v = am.tets[all[i].tet];
      const auto& lf = kTetFaces[all[i].f];
      CavityFace cf{{v[lf[0]], v[lf[1]], v[lf[2]]}, all[i].tet, kUnknownNeighbor, all[i].f, false};
      const bool on_surface = am.kind[cf.v[0]] != VertexKind::kInterior &&
                              am.kind[cf.v[1]] != VertexKind::kInterior &&
                              am.kind[cf.v[2]] != VertexKind::kInterior;
      if (on_surface && am.boundary_patch.count(all[i].key)) cf.neighbor = -1;
      cf.dropped = face_has(cf.v, p);
      for (auto r : req.removed_vertices) cf.dropped |= face_has(cf.v, r);
      if (req.removed_edge[0] >= 0) {
        cf.dropped |= face_has(cf.v, req.removed_edge[0]) && face_has(cf.v, req.removed_edge[1]);
      }
      faces->push_back(cf);
    }
    i = j;
  }
}

}  // namespace

const char* to_string(CavityStatus s) {
  switch (s) {
    case CavityStatus::kOk:
      return "ok";
    case CavityStatus::kInvisible:
      return "invisible";
    case CavityStatus::kRemovesVertex:
      return "removes-vertex";
    case CavityStatus::kMaterial:
      return "material";
    case CavityStatus::kNotConforming:
      return "not-conforming";
    case CavityStatus::kSurface:
      return "surface";
    case CavityStatus::kFeature:
      return "feature";
    case CavityStatus::kTooLarge:
      return "too-large";
    case CavityStatus::kQuality:
      return "quality";
    case CavityStatus::kStale:
      return "stale";
  }
  return "?";
}

CavityStatus plan_cavity(const AdaptMesh& am, const CavityRequest& req, CavityPlan* plan) {
  const std::int32_t p = req.point >= 0 ? req.point : kNewPoint;
  if (req.tets.empty()) return CavityStatus::kStale;
  if (req.point >= static_cast<std::int32_t>(am.points.size())) return CavityStatus::kStale;
  if (req.point >= 0 && !am.vertex_alive[req.point]) return CavityStatus::kStale;
  std::vector<std::int32_t> cav;
  for (auto t : req.tets) {
    if (t < 0 || t >= static_cast<std::int32_t>(am.tets.size()) || !am.tet_alive(t)) {
      return CavityStatus::kStale;
    }
    if (!has(cav, t)) cav.push_back(t);
  }
  const size_t required = cav.size();
  const std::int32_t material = am.material[cav[0]];
  for (auto t : cav) {
    if (am.material[t] != material) return CavityStatus::kMaterial;
  }
  // Correction: shrink or grow until P sees every reconnected face.
  std::vector<CavityFace> faces;
  int corrections = 0;
  for (;;) {
    collect_faces(am, req, cav, p, &faces);
    const CavityFace* bad = nullptr;
    for (const auto& f : faces) {
      if (f.dropped) continue;
      if (orient3d(am.points[f.v[0]], am.points[f.v[2]], am.points[f.v[1]], req.position) <= 0) {
        bad = &f;
        break;
      }
    }
    if (!bad) break;
    if (++corrections > req.max_corrections) return CavityStatus::kInvisible;
    const auto owner = std::find(cav.begin(), cav.end(), bad->owner);
    if (static_cast<size_t>(owner - cav.begin()) >= required) {
      cav.erase(owner);
    } else if (const std::int32_t n =
                   bad->neighbor == -1 ? -1 : face_neighbor(am, bad->owner, bad->local);
               n >= 0 && am.material[n] == material) {
      cav.push_back(n);
      if (cav.size() > req.max_tets) return CavityStatus::kTooLarge;
    } else {
      return CavityStatus::kInvisible;
    }
  }
  // The new tets: P over every kept face (reversed, so that the tet is positive).
  plan->cavity = cav;
  plan->material = material;
  plan->corrections = corrections;
  plan->new_tets.clear();
  for (const auto& f : faces) {
    if (!f.dropped) plan->new_tets.push_back({f.v[0], f.v[2], f.v[1], p});
  }
  if (plan->new_tets.empty()) return CavityStatus::kNotConforming;
  // Vertices: all survive but the removed ones, which must leave entirely.
  std::vector<std::int32_t> survivors = {p};
  for (const auto& t : plan->new_tets) survivors.insert(survivors.end(), t.begin(), t.end());
  std::sort(survivors.begin(), survivors.end());
  survivors.erase(std::unique(survivors.begin(), survivors.end()), survivors.end());
  auto survives = [&](std::int32_t v) {
    return std::binary_search(survivors.begin(), survivors.end(), v);
  };
  for (auto t : cav) {
    for (auto v : am.tets[t]) {
      if (has(req.removed_vertices, v)) continue;
      if (!survives(v)) return CavityStatus::kRemovesVertex;
    }
  }
  for (auto r : req.removed_vertices) {
    if (survives(r)) return CavityStatus::kRemovesVertex;
    for (auto t : am.ball[r]) {
      if (!has(cav, t)) return CavityStatus::kRemovesVertex;
    }
  }
  if (req.removed_edge[0] >= 0) {
    for (auto t : edge_shell(am, req.removed_edge[0], req.removed_edge[1])) {
      if (!has(cav, t)) return CavityStatus::kRemovesVertex;
    }
  }
  // Faces at P: matched in pairs among the new tets, or with a dropped face shared with an outer
  // tet, or else new boundary faces.
  struct PFace {
    FaceKey key;
    std::array<std::int32_t, 3> v;  // outward from its new tet
  };
  std::vector<PFace> pfaces;
  for (const auto& t : plan->new_tets) {
    for (int f = 0; f < 4; ++f) {
      const auto& lf = kTetFaces[f];
      const std::array<std::int32_t, 3> v = {t[lf[0]], t[lf[1]], t[lf[2]]};
      if (!face_has(v, p)) continue;
      pfaces.push_back({face_key(v[0], v[1], v[2]), v});
    }
  }
  std::sort(pfaces.begin(), pfaces.end(),
            [](const PFace& x, const PFace& y) { return x.key < y.key; });
  std::vector<PFace> open;
  for (size_t i = 0; i < pfaces.size();) {
    size_t j = i;
    while (j < pfaces.size() && pfaces[j].key == pfaces[i].key) ++j;
    if (j - i > 2) return CavityStatus::kNotConforming;
    if (j - i == 1) open.push_back(pfaces[i]);
    i = j;
  }
  plan->old_boundary.clear();
  std::vector<const CavityFace*> old_faces;
  for (const auto& f : faces) {
    if (!f.dropped) continue;
    const FaceKey k = face_key(f.v[0], f.v[1], f.v[2]);
    const bool p_unmoved = req.point >= 0 && req.position == am.points[req.point];
    if (f.neighbor == -1 && p_unmoved && face_has(f.v, p)) {
      // A boundary face at an unmoved P that the new tets rebuild unchanged (swaps) stays.
      const auto it =
          std::find_if(open.begin(), open.end(), [&](const PFace& o) { return o.key == k; });
      if (it != open.end()) {
        open.erase(it);
        continue;
      }
    }
    if (f.neighbor != -1) {
      // Shared with a tet that stays: some new tet must close it.
      const auto it =
          std::find_if(open.begin(), open.end(), [&](const PFace& o) { return o.key == k; });
      if (it == open.end()) return CavityStatus::kNotConforming;
      open.erase(it);
    } else {
      plan->old_boundary.push_back(k);
      old_faces.push_back(&f);
    }
  }
  // The surface cavity: the open faces replace the dropped boundary faces.
  plan->new_boundary.clear();
  plan->lost_ridges.clear();
  plan->new_ridges.clear();
  if (open.empty() && old_faces.empty()) return CavityStatus::kOk;
  if (open.empty() || old_faces.empty()) return CavityStatus::kNotConforming;
  const VertexKind pkind = req.point >= 0 ? am.kind[req.point] : req.kind;
  if (pkind == VertexKind::kInterior) return CavityStatus::kSurface;
  std::vector<std::int32_t> p_patches;
  if (req.point >= 0) {
    p_patches = vertex_patches(am, req.point);
  } else {
    for (const auto& k : plan->old_boundary) p_patches.push_back(am.boundary_patch.at(k));
  }
  const PlanGeometry geo(am, req);
  std::vector<std::int32_t> new_patch(open.size());
  for (size_t i = 0; i < open.size(); ++i) {
    const auto& v = open[i].v;
    std::int32_t u = -1, w = -1;
    for (auto x : v) {
      if (x == p) continue;
      (u < 0 ? u : w) = x;
    }
    const CavityFace* g = nullptr;
    for (auto f : old_faces) {
      if (face_has(f->v, u) && face_has(f->v, w)) g = f;
    }
    if (!g) return CavityStatus::kSurface;
    const std::int32_t patch = am.boundary_patch.at(face_key(g->v[0], g->v[1], g->v[2]));
    if (!has(p_patches, patch)) return CavityStatus::kSurface;
    const Vec3 n_old = unit_normal(am.points[g->v[0]], am.points[g->v[1]], am.points[g->v[2]]);
    const Vec3 n_new = unit_normal(geo.pos(v[0]), geo.pos(v[1]), geo.pos(v[2]));
    if (n_new.dot(n_old) < tol::kAdaptSurfaceNormalCos) return CavityStatus::kSurface;
    new_patch[i] = patch;
    plan->new_boundary.push_back({open[i].key, patch});
  }
  // Ridges: an old ridge inside the surface cavity may go only with a removed vertex or edge; new
  // ridges (edges at P between two new faces of different patches) only join ridge vertices.
  std::vector<EdgeKey> new_edges;
  for (const auto& o : open) {
    for (int i = 0; i < 3; ++i) new_edges.push_back(edge_key(o.v[i], o.v[(i + 1) % 3]));
  }
  std::sort(new_edges.begin(), new_edges.end());
  for (auto f : old_faces) {
    for (int i = 0; i < 3; ++i) {
      const std::int32_t a = f->v[i], b = f->v[(i + 1) % 3];
      const EdgeKey e = edge_key(a, b);
      if (!am.ridges.count(e) || std::binary_search(new_edges.begin(), new_edges.end(), e)) {
        continue;
      }
      if (has(plan->lost_ridges, e)) continue;
      const bool removed =
          has(req.removed_vertices, a) || has(req.removed_vertices, b) ||
          (req.removed_edge[0] >= 0 && edge_key(req.removed_edge[0], req.removed_edge[1]) == e);
      if (!removed) return CavityStatus::kSurface;
      plan->lost_ridges.push_back(e);
    }
  }
  for (size_t i = 0; i < open.size(); ++i) {
    for (size_t j = i + 1; j < open.size(); ++j) {
      if (new_patch[i] == new_patch[j]) continue;
      // A shared edge at P?
      for (auto w : open[i].v) {
        if (w == p || !face_has(open[j].v, w)) continue;
        const bool w_feature =
            am.kind[w] == VertexKind::kRidge || am.kind[w] == VertexKind::kCorner;
        const bool p_feature = pkind == VertexKind::kRidge || pkind == VertexKind::kCorner;
        if (!w_feature || !p_feature) return CavityStatus::kSurface;
        plan->new_ridges.emplace_back(p, w);
      }
    }
  }
  return CavityStatus::kOk;
}

std::int32_t apply_cavity(AdaptMesh& am, const CavityRequest& req, const CavityPlan& plan) {
  std::int32_t p = req.point;
  if (p < 0) {
    p = static_cast<std::int32_t>(am.points.size());
    am.points.push_back(req.position);
    am.metric.push_back(req.metric);
    am.log_metric.push_back(req.log_metric);
    am.kind.push_back(req.kind);
    am.vertex_alive.push_back(1);
    am.ball.emplace_back();
    am.vertex_stamp.push_back(0);
  } else if (req.position != am.points[p]) {
    am.points[p] = req.position;
    am.metric[p] = req.metric;
    am.log_metric[p] = req.log_metric;
  }
  const std::uint64_t stamp = ++am.clock;
  am.vertex_stamp[p] = stamp;
  for (auto t : plan.cavity) {
    for (auto v : am.tets[t]) {
      am.vertex_stamp[v] = stamp;
      auto& b = am.ball[v];
      b.erase(std::find(b.begin(), b.end(), t));
    }
    am.tets[t][0] = -1;
    am.free_tets.push_back(t);
  }
  for (auto r : req.removed_vertices) am.vertex_alive[r] = 0;
  for (auto nt : plan.new_tets) {
    for (auto& v : nt) {
      if (v == kNewPoint) v = p;
    }
    std::int32_t slot;
    if (!am.free_tets.empty()) {
      slot = am.free_tets.back();
      am.free_tets.pop_back();
      am.tets[slot] = nt;
      am.material[slot] = plan.material;
      am.quality[slot] = tet_quality(am, nt);
    } else {
      slot = static_cast<std::int32_t>(am.tets.size());
      am.tets.push_back(nt);
      am.material.push_back(plan.material);
      am.quality.push_back(tet_quality(am, nt));
    }
    for (auto v : nt) am.ball[v].push_back(slot);
  }
  for (const auto& k : plan.old_boundary) am.boundary_patch.erase(k);
  for (auto [k, patch] : plan.new_boundary) {
    for (auto& v : k) {
      if (v == kNewPoint) v = p;
    }
    am.boundary_patch[face_key(k[0], k[1], k[2])] = patch;
  }
  for (auto e : plan.lost_ridges) am.ridges.erase(e);
  for (auto [a, b] : plan.new_ridges) {
    am.ridges.insert(edge_key(a == kNewPoint ? p : a, b == kNewPoint ? p : b));
  }
  return p;
}

std::pair<double, double> plan_qualities(const AdaptMesh& am, const CavityRequest& req,
                                         const CavityPlan& plan) {
  double old_q = 1e300, new_q = 1e300;
  for (auto t : plan.cavity) old_q = std::min(old_q, tet_quality(am, t));
  const PlanGeometry geo(am, req);
  for (const auto& t : plan.new_tets) new_q = std::min(new_q, geo.quality(t));
  return {old_q, new_q};
}

CavityStatus check_request(const AdaptMesh& am, const CavityRequest& req, const AcceptCriteria& c,
                           CavityPlan* plan, double* new_worst) {
  const CavityStatus s = plan_cavity(am, req, plan);
  if (s != CavityStatus::kOk) return s;
  const PlanGeometry geo(am, req);
  const std::int32_t p = req.point >= 0 ? req.point : kNewPoint;
  if (c.max_edge < std::numeric_limits<double>::infinity()) {
    for (const auto& t : plan->new_tets) {
      for (auto w : t) {
        if (w == p) continue;
        if (edge_length(geo.pos(p), geo.pos(w), geo.metric(p), geo.metric(w)) > c.max_edge) {
          return CavityStatus::kQuality;
        }
      }
    }
  }
  const auto [old_q, new_q] = plan_qualities(am, req, *plan);
  if (new_worst) *new_worst = new_q;
  if (new_q < std::min(c.min_quality, c.relative * old_q)) return CavityStatus::kQuality;
  if (c.improve && new_q <= old_q + c.improve_by) return CavityStatus::kQuality;
  return CavityStatus::kOk;
}

namespace {

// Plans, checks the criteria, applies. `p_out` receives the id of P.
CavityStatus run_request(AdaptMesh& am, const CavityRequest& req, const AcceptCriteria& c,
                         std::int32_t* p_out = nullptr) {
  CavityPlan plan;
  const CavityStatus s = check_request(am, req, c, &plan, nullptr);
  if (s != CavityStatus::kOk) return s;
  const std::int32_t id = apply_cavity(am, req, plan);
  if (p_out) *p_out = id;
  return CavityStatus::kOk;
}

}  // namespace

CavityStatus split_request(const AdaptMesh& am, std::int32_t a, std::int32_t b,
                           CavityRequest* out) {
  if (!am.vertex_alive[a] || !am.vertex_alive[b]) return CavityStatus::kStale;
  CavityRequest& req = *out;
  req = CavityRequest{};
  req.tets = edge_shell(am, a, b);
  if (req.tets.empty()) return CavityStatus::kStale;
  const Vec3 e = am.points[b] - am.points[a];
  const double t = edge_metric_midpoint(metric_norm(am.metric[a], e), metric_norm(am.metric[b], e));
  req.position = am.points[a] + t * e;
  req.log_metric = (1.0 - t) * am.log_metric[a] + t * am.log_metric[b];
  req.metric = metric_exp_fast(req.log_metric);
  req.removed_edge = {a, b};
  req.max_corrections = 0;
  if (am.ridges.count(edge_key(a, b))) {
    req.kind = VertexKind::kRidge;
    // The new point goes onto the input ridge between the two patches the edge separates (the
    // edge itself is a chord of it after collapses along the ridge).
    std::vector<std::int32_t> patches;
    for (auto u : req.tets) {
      for (auto x : am.tets[u]) {
        if (x == a || x == b) continue;
        const auto it = am.boundary_patch.find(face_key(a, b, x));
        if (it != am.boundary_patch.end()) patches.push_back(it->second);
      }
    }
    std::sort(patches.begin(), patches.end());
    patches.erase(std::unique(patches.begin(), patches.end()), patches.end());
    if (patches.size() == 2) {
      req.position = project_to_ridge(am, patches[0], patches[1], req.position);
    }
  } else if (am.kind[a] != VertexKind::kInterior && am.kind[b] != VertexKind::kInterior &&
             is_boundary_edge(am, a, b)) {
    req.kind = VertexKind::kSurface;
    for (auto u : req.tets) {
      for (auto x : am.tets[u]) {
        if (x == a || x == b) continue;
        const auto it = am.boundary_patch.find(face_key(a, b, x));
        if (it != am.boundary_patch.end()) {
          req.position = project_to_patch(am, it->second, req.position);
          break;
        }
      }
    }
  }
  return CavityStatus::kOk;
}

CavityStatus split_edge(AdaptMesh& am, std::int32_t a, std::int32_t b, const AcceptCriteria& c,
                        std::int32_t* new_vertex) {
  CavityRequest req;
  const CavityStatus s = split_request(am, a, b, &req);
  if (s != CavityStatus::kOk) return s;
  return run_request(am, req, c, new_vertex);
}

CavityStatus collapse_request(const AdaptMesh& am, std::int32_t remove_b, std::int32_t keep_a,
                              CavityRequest* out) {
  if (!am.vertex_alive[remove_b] || !am.vertex_alive[keep_a]) return CavityStatus::kStale;
  const VertexKind kb = am.kind[remove_b];
  if (kb == VertexKind::kCorner) return CavityStatus::kFeature;
  if (kb == VertexKind::kRidge && !am.ridges.count(edge_key(remove_b, keep_a))) {
    return CavityStatus::kFeature;
  }
  if (kb == VertexKind::kSurface && !is_boundary_edge(am, remove_b, keep_a)) {
    return CavityStatus::kFeature;
  }
  if (edge_shell(am, remove_b, keep_a).empty()) return CavityStatus::kStale;
  CavityRequest& req = *out;
  req = CavityRequest{};
  req.tets = am.ball[remove_b];
  req.point = keep_a;
  req.position = am.points[keep_a];
  req.metric = am.metric[keep_a];
  req.log_metric = am.log_metric[keep_a];
  req.removed_vertices = {remove_b};
  req.max_corrections = 0;
  return CavityStatus::kOk;
}

CavityStatus collapse_edge(AdaptMesh& am, std::int32_t remove_b, std::int32_t keep_a,
                           const AcceptCriteria& c) {
  CavityRequest req;
  const CavityStatus s = collapse_request(am, remove_b, keep_a, &req);
  if (s != CavityStatus::kOk) return s;
  return run_request(am, req, c);
}

CavityStatus move_request(const AdaptMesh& am, std::int32_t v, const Vec3& position,
                          const Mat3& metric, const Mat3* log_metric, CavityRequest* out) {
  if (!am.vertex_alive[v]) return CavityStatus::kStale;
  if (am.kind[v] == VertexKind::kRidge || am.kind[v] == VertexKind::kCorner) {
    return CavityStatus::kFeature;
  }
  if (am.kind[v] == VertexKind::kSurface) {
    const auto patches = vertex_patches(am, v);
    if (patches.size() != 1) return CavityStatus::kFeature;
    const double gap = (project_to_patch(am, patches[0], position) - position).norm();
    if (gap > tol::kAdaptOnSurface * (1.0 + position.cwiseAbs().maxCoeff())) {
      return CavityStatus::kSurface;
    }
  }
  CavityRequest& req = *out;
  req = CavityRequest{};
  req.tets = am.ball[v];
  req.point = v;
  req.position = position;
  req.metric = metric;
  req.log_metric = log_metric ? *log_metric : metric_log(metric);
  req.max_corrections = 0;
  return CavityStatus::kOk;
}

CavityStatus move_vertex(AdaptMesh& am, std::int32_t v, const Vec3& position, const Mat3& metric,
                         const AcceptCriteria& c, const Mat3* log_metric) {
  CavityRequest req;
  const CavityStatus s = move_request(am, v, position, metric, log_metric, &req);
  if (s != CavityStatus::kOk) return s;
  return run_request(am, req, c);
}

CavityStatus swap_edge(AdaptMesh& am, std::int32_t a, std::int32_t b, const AcceptCriteria& c) {
  if (!am.vertex_alive[a] || !am.vertex_alive[b]) return CavityStatus::kStale;
  const auto shell = edge_shell(am, a, b);
  if (shell.empty()) return CavityStatus::kStale;
  if (shell.size() > kMaxSwapShell) return CavityStatus::kTooLarge;
  if (is_boundary_edge(am, a, b)) return CavityStatus::kFeature;
  std::vector<std::int32_t> ring;
  for (auto t : shell) {
    for (auto x : am.tets[t]) {
      if (x != a && x != b && !has(ring, x)) ring.push_back(x);
    }
  }
  // Screen the fans by quality first (cheap), then check only the best one fully.
  CavityRequest probe;
  probe.tets = shell;
  probe.point = a;
  probe.position = am.points[a];
  probe.metric = am.metric[a];
  probe.log_metric = am.log_metric[a];
  std::vector<CavityFace> faces;
  collect_faces(am, probe, shell, -4, &faces);
  double old_q = 1e300;
  for (auto t : shell) old_q = std::min(old_q, tet_quality(am, t));
  double best_q = -1e300;
  std::int32_t best_r = -1;
  for (auto r : ring) {
    double q = 1e300;
    for (const auto& f : faces) {
      if (face_has(f.v, r)) continue;
      q = std::min(q, tet_quality(am, {f.v[0], f.v[2], f.v[1], r}));
      if (q <= best_q) break;
    }
    if (q > best_q) {
      best_q = q;
      best_r = r;
    }
  }
  if (best_r < 0) return CavityStatus::kQuality;
  if (best_q < std::min(c.min_quality, c.relative * old_q)) return CavityStatus::kQuality;
  if (c.improve && best_q <= old_q + c.improve_by) return CavityStatus::kQuality;
  CavityRequest req;
  req.tets = shell;
  req.point = best_r;
  req.position = am.points[best_r];
  req.metric = am.metric[best_r];
  req.log_metric = am.log_metric[best_r];
  req.removed_edge = {a, b};
  req.max_corrections = 0;
  CavityPlan plan;
  const CavityStatus s = plan_cavity(am, req, &plan);
  if (s != CavityStatus::kOk) return s;
  apply_cavity(am, req, plan);
  return CavityStatus::kOk;
}

CavityStatus swap_face(AdaptMesh& am, std::int32_t t, int f, const AcceptCriteria& c) {
  if (t < 0 || t >= static_cast<std::int32_t>(am.tets.size()) || !am.tet_alive(t)) {
    return CavityStatus::kStale;
  }
  const std::int32_t n = face_neighbor(am, t, f);
  if (n < 0) return CavityStatus::kFeature;
  // kTetFaces[f] is the face opposite local vertex (f + 3) % 4... find the apex explicitly.
  const auto& v = am.tets[t];
  const auto& lf = kTetFaces[f];
  std::int32_t apex = -1;
  for (int i = 0; i < 4; ++i) {
    if (i != lf[0] && i != lf[1] && i != lf[2]) apex = v[i];
  }
  CavityRequest req;
  req.tets = {t, n};
  req.point = apex;
  req.position = am.points[apex];
  req.metric = am.metric[apex];
  req.log_metric = am.log_metric[apex];
  req.max_corrections = 0;
  return run_request(am, req, c);
}

}  // namespace octomesh
