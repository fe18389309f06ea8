#include "quality/adapt/adapt_mesh.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common/errors.h"
#include "quality/predicates.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

struct FaceRecord {
  FaceKey key;
  std::int32_t tet;
  int local;
};

Vec3 closest_on_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0) return a;
  const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + t * ab;
}

Vec3 closest_on_triangle(const Vec3& p, const std::array<Vec3, 3>& t) {
  const Vec3 n = (t[1] - t[0]).cross(t[2] - t[0]);
  const double n2 = n.squaredNorm();
  if (n2 > 0) {
    const Vec3 q = p - n * (n.dot(p - t[0]) / n2);
    bool inside = true;
    for (int i = 0; i < 3; ++i) {
      const Vec3& u = t[i];
      const Vec3& v = t[(i + 1) % 3];
      if ((v - u).cross(q - u).dot(n) < 0) inside = false;
    }
    if (inside) return q;
  }
  Vec3 best = closest_on_segment(p, t[0], t[1]);
  for (int i = 1; i < 3; ++i) {
    const Vec3 c = closest_on_segment(p, t[i], t[(i + 1) % 3]);
    if ((c - p).squaredNorm() < (best - p).squaredNorm()) best = c;
  }
  return best;
}

double box_distance2(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  double d = 0;
  for (int i = 0; i < 3; ++i) {
    const double e = std::max({lo[i] - p[i], 0.0, p[i] - hi[i]});
    d += e * e;
  }
  return d;
}

// Builds the subtree over order[first, first + count) and returns its node id.
std::int32_t build_tree(TriangleTree& tree, const std::vector<std::array<Vec3, 3>>& tris,
                        std::int32_t first, std::int32_t count) {
  const auto id = static_cast<std::int32_t>(tree.nodes.size());
  tree.nodes.emplace_back();
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (std::int32_t i = first; i < first + count; ++i) {
    for (const auto& v : tris[tree.order[i]]) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
  }
  tree.nodes[id].lo = lo;
  tree.nodes[id].hi = hi;
  if (count <= TriangleTree::kLeafSize) {
    tree.nodes[id].first = first;
    tree.nodes[id].count = count;
    return id;
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  auto centre = [&](std::int32_t t) { return tris[t][0][axis] + tris[t][1][axis] + tris[t][2][axis]; };
  const std::int32_t half = count / 2;
  std::nth_element(tree.order.begin() + first, tree.order.begin() + first + half,
                   tree.order.begin() + first + count,
                   [&](std::int32_t a, std::int32_t b) { return centre(a) < centre(b); });
  const std::int32_t left = build_tree(tree, tris, first, half);
  const std::int32_t right = build_tree(tree, tris, first + half, count - half);
  tree.nodes[id].first = left;
  tree.nodes[id].count = 0;
  tree.nodes[id].right = right;
  return id;
}

}  // namespace

FaceKey face_key(std::int32_t a, std::int32_t b, std::int32_t c) {
  FaceKey k = {a, b, c};
  if (k[0] > k[1]) std::swap(k[0], k[1]);
  if (k[1] > k[2]) std::swap(k[1], k[2]);
  if (k[0] > k[1]) std::swap(k[0], k[1]);
  return k;
}

EdgeKey edge_key(std::int32_t a, std::int32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
         static_cast<std::uint32_t>(b);
}

AdaptMesh make_adapt_mesh(const Mesh& mesh, const MetricField& field, double ridge_angle_deg) {
  if (mesh.tets.empty()) throw InputError("adapt: the input mesh has no tetrahedra");
  if (field.size() != mesh.points.size()) {
    throw InputError("adapt: the metric has " + std::to_string(field.size()) + " tensors for " +
                     std::to_string(mesh.points.size()) + " points (one per point is accepted)");
  }
  check_vertex_ids(mesh);
  AdaptMesh am;
  const size_t nv = mesh.points.size();
  am.points = mesh.points;
  am.metric = field;
  am.log_metric.resize(nv);
  for (size_t i = 0; i < nv; ++i) {
    if (!is_spd(field[i])) {
      throw InputError("adapt: the metric at point " + std::to_string(i) +
                       " is not symmetric positive definite");
    }
    am.log_metric[i] = metric_log(field[i]);
  }
  am.kind.assign(nv, VertexKind::kInterior);
  am.vertex_alive.assign(nv, 0);
  am.ball.resize(nv);
  am.vertex_stamp.assign(nv, 1);
  am.tets = mesh.tets.cells;
  am.material.resize(am.tets.size());
  std::vector<FaceRecord> faces;
  faces.reserve(am.tets.size() * 4);
  for (size_t t = 0; t < am.tets.size(); ++t) {
    const auto& v = am.tets[t];
    am.material[t] = mesh.tets.material_of(t);
    if (orient3d(am.points[v[0]], am.points[v[1]], am.points[v[2]], am.points[v[3]]) <= 0) {
      throw InputError("adapt: tet " + std::to_string(t) +
                       " is inverted or flat (only positively oriented tets are accepted)");
    }
    for (int i = 0; i < 4; ++i) {
      am.ball[v[i]].push_back(static_cast<std::int32_t>(t));
      am.vertex_alive[v[i]] = 1;
      const auto& lf = kTetFaces[i];
      faces.push_back({face_key(v[lf[0]], v[lf[1]], v[lf[2]]), static_cast<std::int32_t>(t), i});
    }
  }
  std::sort(faces.begin(), faces.end(),
            [](const FaceRecord& x, const FaceRecord& y) { return x.key < y.key; });
  // Boundary faces (outward), and interface vertices.
  std::vector<std::array<std::int32_t, 3>> bfaces;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    if (j - i > 2) {
      throw InputError("adapt: face (" + std::to_string(faces[i].key[0]) + ", " +
                       std::to_string(faces[i].key[1]) + ", " + std::to_string(faces[i].key[2]) +
                       ") is in more than two tets (a conforming tet mesh is accepted)");
    }
    if (j - i == 1) {
      const auto& v = am.tets[faces[i].tet];
      const auto& lf = kTetFaces[faces[i].local];
      bfaces.push_back({v[lf[0]], v[lf[1]], v[lf[2]]});
    } else if (am.material[faces[i].tet] != am.material[faces[i + 1].tet]) {
      for (auto id : faces[i].key) am.kind[id] = VertexKind::kCorner;
    }
    i = j;
  }
  // Patches: flood across boundary edges with two faces whose normals are close.
  const double cos_ridge = std::cos(ridge_angle_deg * M_PI / 180.0);
  std::vector<Vec3> normal(bfaces.size());
  for (size_t f = 0; f < bfaces.size(); ++f) {
    const auto& b = bfaces[f];
    normal[f] = (am.points[b[1]] - am.points[b[0]]).cross(am.points[b[2]] - am.points[b[0]]);
    const double n = normal[f].norm();
    if (n > 0) normal[f] /= n;
  }
  std::vector<std::pair<EdgeKey, std::int32_t>> edge_faces;
  for (size_t f = 0; f < bfaces.size(); ++f) {
    for (int i = 0; i < 3; ++i) {
      edge_faces.emplace_back(edge_key(bfaces[f][i], bfaces[f][(i + 1) % 3]),
                              static_cast<std::int32_t>(f));
    }
  }
  std::sort(edge_faces.begin(), edge_faces.end());
  std::vector<std::vector<std::int32_t>> smooth_nbr(bfaces.size());
  std::vector<std::pair<EdgeKey, std::array<std::int32_t, 2>>> manifold_edges;
  for (size_t i = 0; i < edge_faces.size();) {
    size_t j = i;
    while (j < edge_faces.size() && edge_faces[j].first == edge_faces[i].first) ++j;
    const std::int32_t a = static_cast<std::int32_t>(edge_faces[i].first >> 32);
    const std::int32_t b = static_cast<std::int32_t>(edge_faces[i].first & 0xffffffffu);
    if (j - i == 2) {
      const std::int32_t f0 = edge_faces[i].second, f1 = edge_faces[i + 1].second;
      manifold_edges.push_back({edge_faces[i].first, {f0, f1}});
      if (normal[f0].dot(normal[f1]) >= cos_ridge) {
        smooth_nbr[f0].push_back(f1);
        smooth_nbr[f1].push_back(f0);
      }
    } else {
      am.kind[a] = am.kind[b] = VertexKind::kCorner;
    }
    i = j;
  }
  std::vector<std::int32_t> patch(bfaces.size(), -1);
  std::int32_t patches = 0;
  for (size_t f = 0; f < bfaces.size(); ++f) {
    if (patch[f] >= 0) continue;
    std::vector<std::int32_t> stack = {static_cast<std::int32_t>(f)};
    patch[f] = patches;
    while (!stack.empty()) {
      const std::int32_t g = stack.back();
      stack.pop_back();
      for (auto h : smooth_nbr[g]) {
        if (patch[h] < 0) {
          patch[h] = patches;
          stack.push_back(h);
        }
      }
    }
    ++patches;
  }
  std::vector<int> ridge_count(nv, 0);
  for (const auto& [key, fs] : manifold_edges) {
    if (patch[fs[0]] != patch[fs[1]]) {
      am.ridges.insert(key);
      const auto a = static_cast<std::int32_t>(key >> 32);
      const auto b = static_cast<std::int32_t>(key & 0xffffffffu);
      am.input_ridges.push_back({am.points[a], am.points[b]});
      am.input_ridge_patches.push_back(std::minmax(patch[fs[0]], patch[fs[1]]));
      ++ridge_count[key >> 32];
      ++ridge_count[key & 0xffffffffu];
    }
  }
  for (size_t f = 0; f < bfaces.size(); ++f) {
    const auto& b = bfaces[f];
    am.boundary_patch[face_key(b[0], b[1], b[2])] = patch[f];
    am.input_tris.push_back({am.points[b[0]], am.points[b[1]], am.points[b[2]]});
    am.input_tri_patch.push_back(patch[f]);
    for (auto id : b) {
      if (am.kind[id] == VertexKind::kCorner) continue;
      const int rc = ridge_count[id];
      am.kind[id] = rc == 0   ? VertexKind::kSurface
                    : rc == 2 ? VertexKind::kRidge
                              : VertexKind::kCorner;
    }
  }
  am.patch_tree.resize(static_cast<size_t>(patches));
  for (size_t i = 0; i < am.input_tris.size(); ++i) {
    am.patch_tree[am.input_tri_patch[i]].order.push_back(static_cast<std::int32_t>(i));
  }
  for (auto& tree : am.patch_tree) {
    if (!tree.order.empty()) {
      build_tree(tree, am.input_tris, 0, static_cast<std::int32_t>(tree.order.size()));
    }
  }
  am.quality.resize(am.tets.size());
  for (size_t t = 0; t < am.tets.size(); ++t) am.quality[t] = tet_quality(am, am.tets[t]);
  return am;
}

Mesh to_mesh(const AdaptMesh& am, MetricField* field, bool with_boundary) {
  Mesh out;
  std::vector<std::int32_t> id(am.points.size(), -1);
  for (size_t v = 0; v < am.points.size(); ++v) {
    if (!am.vertex_alive[v] || am.ball[v].empty()) continue;
    id[v] = static_cast<std::int32_t>(out.points.size());
    out.points.push_back(am.points[v]);
    if (field) field->push_back(am.metric[v]);
  }
  if (field) field->shrink_to_fit();
  bool any_material = false;
  for (size_t t = 0; t < am.tets.size(); ++t) {
    if (am.tet_alive(static_cast<std::int32_t>(t)) && am.material[t] != 0) any_material = true;
  }
  for (size_t t = 0; t < am.tets.size(); ++t) {
    const auto& v = am.tets[t];
    if (v[0] < 0) continue;
    out.tets.cells.push_back({id[v[0]], id[v[1]], id[v[2]], id[v[3]]});
    if (any_material) out.tets.material.push_back(am.material[t]);
  }
  if (with_boundary) {
    // Orient each boundary face outward from its tet.
    for (size_t t = 0; t < am.tets.size(); ++t) {
      const auto& v = am.tets[t];
      if (v[0] < 0) continue;
      for (int f = 0; f < 4; ++f) {
        const auto& lf = kTetFaces[f];
        const auto it = am.boundary_patch.find(face_key(v[lf[0]], v[lf[1]], v[lf[2]]));
        if (it == am.boundary_patch.end()) continue;
        out.tris.cells.push_back({id[v[lf[0]]], id[v[lf[1]]], id[v[lf[2]]]});
        out.tris.material.push_back(it->second + 1);
      }
    }
  }
  return out;
}

std::int32_t face_neighbor(const AdaptMesh& am, std::int32_t t, int f) {
  const auto& v = am.tets[t];
  const auto& lf = kTetFaces[f];
  const std::int32_t a = v[lf[0]], b = v[lf[1]], c = v[lf[2]];
  for (auto u : am.ball[a]) {
    if (u == t) continue;
    const auto& w = am.tets[u];
    bool hb = false, hc = false;
    for (int i = 0; i < 4; ++i) {
      hb |= w[i] == b;
      hc |= w[i] == c;
    }
    if (hb && hc) return u;
  }
  return -1;
}

std::vector<std::int32_t> edge_shell(const AdaptMesh& am, std::int32_t a, std::int32_t b) {
  std::vector<std::int32_t> shell;
  for (auto u : am.ball[a]) {
    const auto& w = am.tets[u];
    if (w[0] == b || w[1] == b || w[2] == b || w[3] == b) shell.push_back(u);
  }
  return shell;
}

bool is_boundary_edge(const AdaptMesh& am, std::int32_t a, std::int32_t b) {
  for (auto u : edge_shell(am, a, b)) {
    for (auto x : am.tets[u]) {
      if (x != a && x != b && am.boundary_patch.count(face_key(a, b, x))) return true;
    }
  }
  return false;
}

std::vector<std::int32_t> vertex_patches(const AdaptMesh& am, std::int32_t v) {
  std::vector<std::int32_t> out;
  if (am.kind[v] == VertexKind::kInterior) return out;
  for (auto u : am.ball[v]) {
    const auto& w = am.tets[u];
    for (int f = 0; f < 4; ++f) {
      const auto& lf = kTetFaces[f];
      const FaceKey k = face_key(w[lf[0]], w[lf[1]], w[lf[2]]);
      if (k[0] != v && k[1] != v && k[2] != v) continue;
      const auto it = am.boundary_patch.find(k);
      if (it != am.boundary_patch.end()) out.push_back(it->second);
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

double tet_quality(const AdaptMesh& am, const std::array<std::int32_t, 4>& t) {
  const Mat3 m = metric_exp_fast(0.25 * (am.log_metric[t[0]] + am.log_metric[t[1]] +
                                    am.log_metric[t[2]] + am.log_metric[t[3]]));
  return tet_quality_in_metric({am.points[t[0]], am.points[t[1]], am.points[t[2]], am.points[t[3]]},
                               m);
}

void refresh_quality(AdaptMesh& am, std::int32_t v) {
  for (auto t : am.ball[v]) am.quality[t] = tet_quality(am, am.tets[t]);
}

double edge_length(const AdaptMesh& am, std::int32_t a, std::int32_t b) {
  return edge_length(am.points[a], am.points[b], am.metric[a], am.metric[b]);
}

std::vector<std::pair<std::int32_t, std::int32_t>> live_edges(const AdaptMesh& am) {
  std::vector<std::pair<std::int32_t, std::int32_t>> edges;
  edges.reserve(am.tets.size() * 6);
  for (const auto& t : am.tets) {
    if (t[0] < 0) continue;
    for (int i = 0; i < 4; ++i) {
      for (int j = i + 1; j < 4; ++j) edges.emplace_back(std::minmax(t[i], t[j]));
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

Vec3 project_to_ridge(const AdaptMesh& am, std::int32_t patch_a, std::int32_t patch_b,
                      const Vec3& p) {
  const std::pair<std::int32_t, std::int32_t> key = std::minmax(patch_a, patch_b);
  Vec3 best = p;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < am.input_ridges.size(); ++i) {
    if (am.input_ridge_patches[i] != key) continue;
    const Vec3 c = closest_on_segment(p, am.input_ridges[i][0], am.input_ridges[i][1]);
    const double d = (c - p).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

Vec3 project_to_patch(const AdaptMesh& am, std::int32_t patch, const Vec3& p) {
  if (patch < 0 || static_cast<size_t>(patch) >= am.patch_tree.size()) return p;
  const TriangleTree& tree = am.patch_tree[patch];
  if (tree.nodes.empty()) return p;
  Vec3 best = p;
  double best_d = std::numeric_limits<double>::infinity();
  std::int32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const auto& node = tree.nodes[stack[--top]];
    if (box_distance2(p, node.lo, node.hi) >= best_d) continue;
    if (node.count > 0) {
      for (std::int32_t i = node.first; i < node.first + node.count; ++i) {
        const Vec3 c = closest_on_triangle(p, am.input_tris[tree.order[i]]);
        const double d = (c - p).squaredNorm();
        if (d < best_d) {
          best_d = d;
          best = c;
        }
      }
      continue;
    }
    // Visit the nearer child first (pushed last).
    const auto& l = tree.nodes[node.first];
    const auto& r = tree.nodes[node.right];
    const bool left_first = box_distance2(p, l.lo, l.hi) <= box_distance2(p, r.lo, r.hi);
    stack[top++] = left_first ? node.right : node.first;
    stack[top++] = left_first ? node.first : node.right;
  }
  return best;
}

}  // namespace octomesh
