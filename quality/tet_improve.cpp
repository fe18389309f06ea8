#include "quality/tet_improve.h"

#include <Eigen/Geometry>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "common/errors.h"
#include "quality/predicates.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

using Tet = std::array<std::int32_t, 4>;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

// The chosen measure (min dihedral, degrees) and the guard (mean ratio) of one tet.
struct Quality {
  double dihedral = -kInf;
  double mean_ratio = -kInf;
};

Quality tet_quality(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  Quality q;
  if (orient3d(a, b, c, d) <= 0) return q;
  const std::array<const Vec3*, 4> p = {&a, &b, &c, &d};
  // Outward area vectors of the faces opposite each corner (kTetFaces order is per face; here
  // face k is the one opposite corner k).
  std::array<Vec3, 4> n;
  n[0] = (c - b).cross(d - b);
  n[1] = (d - a).cross(c - a);
  n[2] = (b - a).cross(d - a);
  n[3] = (c - a).cross(b - a);
  std::array<double, 4> len;
  for (int k = 0; k < 4; ++k) len[static_cast<size_t>(k)] = n[static_cast<size_t>(k)].norm();
  double worst_cos = -1.0;
  for (int k = 0; k < 4; ++k)
    for (int l = k + 1; l < 4; ++l) {
      const double den = len[static_cast<size_t>(k)] * len[static_cast<size_t>(l)];
      const double cs =
          den > 0.0 ? -n[static_cast<size_t>(k)].dot(n[static_cast<size_t>(l)]) / den : 1.0;
      worst_cos = std::max(worst_cos, cs);
    }
  q.dihedral = std::acos(std::clamp(worst_cos, -1.0, 1.0)) * (180.0 / kPi);
  const double v = (b - a).cross(c - a).dot(d - a) / 6.0;
  double l2 = 0.0;
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j)
      l2 += (*p[static_cast<size_t>(i)] - *p[static_cast<size_t>(j)]).squaredNorm();
  q.mean_ratio = l2 > 0.0 ? 12.0 * std::cbrt(9.0 * v * v) / l2 : 0.0;
  if (v <= 0.0) q.mean_ratio = 0.0;  // exactly positive but rounded to zero volume
  return q;
}

// The parity of the permutation that takes (0, 1, 2, 3) to (i0, i1, i2, i3): true when even.
bool even_permutation(std::array<int, 4> p) {
  int swaps = 0;
  for (int i = 0; i < 4; ++i)
    while (p[static_cast<size_t>(i)] != i) {
      std::swap(p[static_cast<size_t>(i)], p[static_cast<size_t>(p[static_cast<size_t>(i)])]);
      ++swaps;
    }
  return swaps % 2 == 0;
}

int index_in(const Tet& t, std::int32_t v) {
  for (int k = 0; k < 4; ++k)
    if (t[static_cast<size_t>(k)] == v) return k;
  return -1;
}

// The other two vertices (x, y) of tet t containing a and b, ordered so that (a, b, x, y) has the
// orientation of t.
std::pair<std::int32_t, std::int32_t> opposite_edge(const Tet& t, std::int32_t a, std::int32_t b) {
  const int ia = index_in(t, a), ib = index_in(t, b);
  std::array<int, 4> perm = {ia, ib, -1, -1};
  int k = 2;
  for (int i = 0; i < 4; ++i)
    if (i != ia && i != ib) perm[static_cast<size_t>(k++)] = i;
  if (!even_permutation(perm)) std::swap(perm[2], perm[3]);
  return {t[static_cast<size_t>(perm[2])], t[static_cast<size_t>(perm[3])]};
}

// A face of a vertex star keyed by its two vertices other than the centre.
struct FaceEntry {
  std::int64_t key;
  std::array<std::int32_t, 3> face;
};

// The cosines of the 6 dihedral angles of a tet at its edges, in kEdges order.
constexpr int kEdges[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
std::array<double, 6> dihedral_cosines(const std::array<Vec3, 4>& p) {
  std::array<Vec3, 4> n;  // outward area vectors of the faces opposite each corner (positive tet)
  n[0] = (p[2] - p[1]).cross(p[3] - p[1]);
  n[1] = (p[3] - p[0]).cross(p[2] - p[0]);
  n[2] = (p[1] - p[0]).cross(p[3] - p[0]);
  n[3] = (p[2] - p[0]).cross(p[1] - p[0]);
  std::array<double, 6> c;
  for (int e = 0; e < 6; ++e) {
    // The faces at edge (i, j) are those opposite the two other corners k, l.
    int k = -1, l = -1;
    for (int x = 0; x < 4; ++x)
      if (x != kEdges[e][0] && x != kEdges[e][1]) (k < 0 ? k : l) = x;
    const Vec3 &a = n[static_cast<size_t>(k)], &b = n[static_cast<size_t>(l)];
    const double den = a.norm() * b.norm();
    c[static_cast<size_t>(e)] = den > 0.0 ? -a.dot(b) / den : 1.0;
  }
  return c;
}

// The sub-mesh: the star of the active vertices, copied out of the mesh.
class Work {
 public:
  // `original`: the positions of the mesh's points before improvement (boundary triangles are
  // compared with their original normals).
  Work(const TetImproveOptions& o, TetImproveStats& s, const std::vector<Vec3>& original)
      : opt_(o), stats_(s), original_(original) {}

  std::vector<std::int32_t> gid;  // local vertex -> global
  std::vector<Vec3> P;
  std::vector<char> active, boundary, fixed, removed, far;  // far: to be fitted onto the surface
  std::vector<char> unboundary;  // boundary vertices that became interior (a void filled in)
  std::vector<Tet> T;
  std::vector<std::int32_t> mat;
  std::vector<char> alive;
  std::vector<Quality> q;
  std::vector<std::vector<std::int32_t>> vt;  // vertex -> alive tets

  std::int32_t add_vertex(std::int32_t global, const Vec3& p) {
    gid.push_back(global);
    P.push_back(p);
    active.push_back(0);
    boundary.push_back(0);
    fixed.push_back(0);
    removed.push_back(0);
    far.push_back(0);
    unboundary.push_back(0);
    vt.emplace_back();
    return static_cast<std::int32_t>(P.size() - 1);
  }

  std::int32_t add_tet(const Tet& t, std::int32_t m, const Quality& qt) {
    const auto id = static_cast<std::int32_t>(T.size());
    T.push_back(t);
    mat.push_back(m);
    alive.push_back(1);
    q.push_back(qt);
    for (std::int32_t v : t) vt[static_cast<size_t>(v)].push_back(id);
    return id;
  }

  void kill_tet(std::int32_t id) {
    alive[static_cast<size_t>(id)] = 0;
    for (std::int32_t v : T[static_cast<size_t>(id)]) {
      auto& l = vt[static_cast<size_t>(v)];
      l.erase(std::find(l.begin(), l.end(), id));
    }
  }

  std::array<Vec3, 4> corners_of(const Tet& t) const {
    return {P[static_cast<size_t>(t[0])], P[static_cast<size_t>(t[1])], P[static_cast<size_t>(t[2])],
            P[static_cast<size_t>(t[3])]};
  }

  Quality quality_of(const Tet& t) const {
    return tet_quality(P[static_cast<size_t>(t[0])], P[static_cast<size_t>(t[1])],
                       P[static_cast<size_t>(t[2])], P[static_cast<size_t>(t[3])]);
  }

  // Boundary flags of the active vertices: on a face that only one tet of the star has (the star
  // of an active vertex is complete, so such a face is on the mesh boundary).
  void find_boundary() {
    std::vector<std::array<std::int32_t, 3>> faces;
    for (size_t v = 0; v < P.size(); ++v) {
      if (!active[v]) continue;
      boundary_faces(static_cast<std::int32_t>(v), &faces);
      boundary[v] = !faces.empty();
    }
  }

  // The tet other than `except` that has face {a, b, c}, or -1. Searched in the star of an
  // active corner when there is one (complete); otherwise a tet outside the sub-mesh may be
  // missed, which only makes a face look like a boundary face (and operations skip it).
  std::int32_t face_tets(std::int32_t a, std::int32_t b, std::int32_t c, std::int32_t except) const {
    const std::int32_t s = active[static_cast<size_t>(a)]   ? a
                           : active[static_cast<size_t>(b)] ? b
                                                            : c;
    for (std::int32_t t : vt[static_cast<size_t>(s)]) {
      if (t == except) continue;
      const Tet& tt = T[static_cast<size_t>(t)];
      if (index_in(tt, a) >= 0 && index_in(tt, b) >= 0 && index_in(tt, c) >= 0) return t;
    }
    return -1;
  }

  // True when x-y is an edge of some tet, or when that cannot be told from the sub-mesh (neither
  // end active): a new edge must be neither (in a mesh with inverted tets an existing edge can
  // lie anywhere, so this is not implied by the positive orientations).
  bool edge_may_exist(std::int32_t x, std::int32_t y) const {
    if (!active[static_cast<size_t>(x)] && !active[static_cast<size_t>(y)]) return true;
    const std::int32_t s = active[static_cast<size_t>(x)] ? x : y, o = s == x ? y : x;
    for (std::int32_t t : vt[static_cast<size_t>(s)])
      if (index_in(T[static_cast<size_t>(t)], o) >= 0) return true;
    return false;
  }

  bool one_material(const std::vector<std::int32_t>& tets) const {
    for (std::int32_t t : tets)
      if (mat[static_cast<size_t>(t)] != mat[static_cast<size_t>(tets[0])]) return false;
    return true;
  }

  static void worst_of(const Quality& x, Quality* w) {
    w->dihedral = std::min(w->dihedral, x.dihedral);
    w->mean_ratio = std::min(w->mean_ratio, x.mean_ratio);
  }
  // Neither measure drops and one of them rises.
  static bool better(const Quality& now, const Quality& old) {
    return now.dihedral >= old.dihedral && now.mean_ratio >= old.mean_ratio &&
           (now.dihedral > old.dihedral || now.mean_ratio > old.mean_ratio);
  }
  bool bad(const Quality& x) const {
    return x.dihedral < opt_.target_dihedral || x.mean_ratio < opt_.target_mean_ratio;
  }

  bool all_boundary(std::int32_t a, std::int32_t b, std::int32_t c, std::int32_t d) const {
    return boundary[static_cast<size_t>(a)] && boundary[static_cast<size_t>(b)] &&
           boundary[static_cast<size_t>(c)] && boundary[static_cast<size_t>(d)];
  }

  // Edge removal of (a, b): false when not applicable or refused.
  bool remove_edge(std::int32_t a, std::int32_t b) {
    if (!active[static_cast<size_t>(a)] && !active[static_cast<size_t>(b)]) return false;
    std::vector<std::int32_t> ring_tets;
    const std::int32_t s = active[static_cast<size_t>(a)] ? a : b;
    for (std::int32_t t : vt[static_cast<size_t>(s)])
      if (index_in(T[static_cast<size_t>(t)], a) >= 0 && index_in(T[static_cast<size_t>(t)], b) >= 0)
        ring_tets.push_back(t);
    const int n = static_cast<int>(ring_tets.size());
    if (n < 3 || n > opt_.max_ring || !one_material(ring_tets)) return false;
    std::vector<std::pair<std::int32_t, std::int32_t>> link;
    Quality old{kInf, kInf};
    for (std::int32_t t : ring_tets) {
      link.push_back(opposite_edge(T[static_cast<size_t>(t)], a, b));
      worst_of(q[static_cast<size_t>(t)], &old);
    }
    // Chain the ring: x -> y, closed over all n tets (else the edge is on the boundary).
    std::vector<std::int32_t> ring;
    ring.push_back(link[0].first);
    std::int32_t cur = link[0].second;
    while (static_cast<int>(ring.size()) < n) {
      if (cur == ring[0]) return false;
      ring.push_back(cur);
      bool found = false;
      for (const auto& e : link)
        if (e.first == cur) {
          cur = e.second;
          found = true;
          break;
        }
      if (!found) return false;
    }
    if (cur != ring[0]) return false;
    // Best triangulation of the ring polygon: best[i][j] over the sub-polygon i..j.
    const auto tri_quality = [&](int i, int k, int j) {
      Quality w{kInf, kInf};
      const std::int32_t ri = ring[static_cast<size_t>(i)], rk = ring[static_cast<size_t>(k)],
                         rj = ring[static_cast<size_t>(j)];
      worst_of(quality_of({ri, rk, rj, b}), &w);
      worst_of(quality_of({ri, rj, rk, a}), &w);
      // No new tet with four boundary vertices under min_flat_dihedral (see contract()).
      if (w.dihedral < opt_.min_flat_dihedral &&
          (all_boundary(ri, rk, rj, a) || all_boundary(ri, rk, rj, b)))
        w = Quality{};
      return w;
    };
    constexpr int kMax = 16;
    std::array<std::array<Quality, kMax>, kMax> best;
    std::array<std::array<int, kMax>, kMax> split;
    for (int len = 2; len < n; ++len)
      for (int i = 0; i + len < n; ++i) {
        const int j = i + len;
        Quality bq{-kInf, -kInf};
        int bk = -1;
        for (int k = i + 1; k < j; ++k) {
          Quality w = tri_quality(i, k, j);
          if (k - i >= 2) worst_of(best[static_cast<size_t>(i)][static_cast<size_t>(k)], &w);
          if (j - k >= 2) worst_of(best[static_cast<size_t>(k)][static_cast<size_t>(j)], &w);
          if (bk < 0 || w.dihedral > bq.dihedral) {
            bq = w;
            bk = k;
          }
        }
        best[static_cast<size_t>(i)][static_cast<size_t>(j)] = bq;
        split[static_cast<size_t>(i)][static_cast<size_t>(j)] = bk;
      }
    const Quality now = best[0][static_cast<size_t>(n - 1)];
    if (!better(now, old)) return false;
    // The new edges (diagonals of the ring polygon) must not exist yet.
    {
      std::vector<std::array<int, 2>> todo = {{0, n - 1}};
      while (!todo.empty()) {
        const auto [i, j] = todo.back();
        todo.pop_back();
        if (j - i < 2) continue;
        const int k = split[static_cast<size_t>(i)][static_cast<size_t>(j)];
        for (const auto& [x, y] : {std::pair<int, int>{i, k}, {k, j}, {i, j}})
          if (y - x >= 2 && !(x == 0 && y == n - 1) &&
              edge_may_exist(ring[static_cast<size_t>(x)], ring[static_cast<size_t>(y)]))
            return false;
        todo.push_back({i, k});
        todo.push_back({k, j});
      }
    }
    const std::int32_t m = mat[static_cast<size_t>(ring_tets[0])];
    for (std::int32_t t : ring_tets) kill_tet(t);
    std::vector<std::array<int, 2>> stack = {{0, n - 1}};
    while (!stack.empty()) {
      const auto [i, j] = stack.back();
      stack.pop_back();
      if (j - i < 2) continue;
      const int k = split[static_cast<size_t>(i)][static_cast<size_t>(j)];
      const std::int32_t ri = ring[static_cast<size_t>(i)], rk = ring[static_cast<size_t>(k)],
                         rj = ring[static_cast<size_t>(j)];
      const Tet t1 = {ri, rk, rj, b}, t2 = {ri, rj, rk, a};
      add_tet(t1, m, quality_of(t1));
      add_tet(t2, m, quality_of(t2));
      stack.push_back({i, k});
      stack.push_back({k, j});
    }
    ++stats_.edge_removals;
    return true;
  }

  // 2-3 swap of face `f` (kTetFaces index) of tet t.
  bool swap_face(std::int32_t t, int f) {
    const Tet& tt = T[static_cast<size_t>(t)];
    // (a, b, c, d) with the orientation of t: face (a, b, c) seen from d counter-clockwise means
    // the kTetFaces face reversed.
    const auto& face = kTetFaces[static_cast<size_t>(f)];
    const std::int32_t a = tt[static_cast<size_t>(face[0])], b = tt[static_cast<size_t>(face[2])],
                       c = tt[static_cast<size_t>(face[1])];
    std::int32_t d = -1;
    for (std::int32_t v : tt)
      if (v != a && v != b && v != c) d = v;
    const std::int32_t other = face_tets(a, b, c, t);
    if (other < 0 || mat[static_cast<size_t>(other)] != mat[static_cast<size_t>(t)]) return false;
    std::int32_t e = -1;
    for (std::int32_t v : T[static_cast<size_t>(other)])
      if (v != a && v != b && v != c) e = v;
    if (edge_may_exist(d, e)) return false;
    Quality old = q[static_cast<size_t>(t)];
    worst_of(q[static_cast<size_t>(other)], &old);
    const std::array<Tet, 3> nt = {{{a, b, e, d}, {b, c, e, d}, {c, a, e, d}}};
    std::array<Quality, 3> nq;
    Quality now{kInf, kInf};
    for (size_t k = 0; k < 3; ++k) {
      nq[k] = quality_of(nt[k]);
      worst_of(nq[k], &now);
      if (!better(now, old)) return false;
    }
    const std::int32_t m = mat[static_cast<size_t>(t)];
    kill_tet(t);
    kill_tet(other);
    for (size_t k = 0; k < 3; ++k) add_tet(nt[k], m, nq[k]);
    ++stats_.face_swaps;
    return true;
  }

  // Contraction of the interior vertex u into its neighbour v (v keeps its position).
  bool contract(std::int32_t u, std::int32_t v) {
    const auto us = static_cast<size_t>(u), vs = static_cast<size_t>(v);
    if (!active[us] || !active[vs] || fixed[us] || removed[us]) return false;
    // A boundary vertex only along a boundary edge no longer than surface_tolerance (the
    // surface moves by at most that).
    const bool on_surface = boundary[us];
    if (on_surface && (!(opt_.surface_tolerance > 0.0) || !boundary[vs] ||
                       (P[us] - P[vs]).norm() > opt_.surface_tolerance))
      return false;
    const std::vector<std::int32_t>& su = vt[us];
    if (su.empty() || !one_material(su)) return false;
    // Geometry and quality first (cheap, and what refuses most).
    Quality old{kInf, kInf}, now{kInf, kInf};
    std::vector<Tet>& nt = scratch_tets_;
    std::vector<Quality>& nq = scratch_quality_;
    nt.clear();
    nq.clear();
    bool shares = false;
    for (std::int32_t t : su) {
      worst_of(q[static_cast<size_t>(t)], &old);
      Tet tt = T[static_cast<size_t>(t)];
      if (index_in(tt, v) >= 0) {
        shares = true;
        continue;
      }
      tt[static_cast<size_t>(index_in(tt, u))] = v;
      nt.push_back(tt);
    }
    if (!shares) return false;
    for (const Tet& t : nt) {
      nq.push_back(quality_of(t));
      worst_of(nq.back(), &now);
      if (!better(now, old)) return false;
      // No new tet with four boundary vertices under min_flat_dihedral: flat on the surface,
      // moves of its vertices along the surface cannot repair it.
      if (nq.back().dihedral < opt_.min_flat_dihedral && all_boundary(t[0], t[1], t[2], t[3]))
        return false;
    }
    // Link condition: Lk(u) n Lk(v) = Lk(uv), for vertices and edges.
    std::vector<std::int32_t> nu, nv, luv;
    std::vector<std::pair<std::int32_t, std::int32_t>> eu, ev, euv;
    const auto pairs_of = [](const Tet& t, std::int32_t x,
                             std::vector<std::pair<std::int32_t, std::int32_t>>* out,
                             std::vector<std::int32_t>* verts) {
      std::array<std::int32_t, 3> o;
      int k = 0;
      for (std::int32_t w : t)
        if (w != x) o[static_cast<size_t>(k++)] = w;
      for (int i = 0; i < 3; ++i) {
        verts->push_back(o[static_cast<size_t>(i)]);
        for (int j = i + 1; j < 3; ++j)
          out->push_back(std::minmax(o[static_cast<size_t>(i)], o[static_cast<size_t>(j)]));
      }
    };
    for (std::int32_t t : su) {
      const Tet& tt = T[static_cast<size_t>(t)];
      if (index_in(tt, v) >= 0) {
        const auto [x, y] = opposite_edge(tt, u, v);
        luv.push_back(x);
        luv.push_back(y);
        euv.push_back(std::minmax(x, y));
      }
      pairs_of(tt, u, &eu, &nu);
    }
    for (std::int32_t t : vt[vs]) pairs_of(T[static_cast<size_t>(t)], v, &ev, &nv);
    if (on_surface) {
      // The boundary coned to a virtual vertex (kOmega): u-v must be a boundary edge, the
      // boundary faces of u that change must not fold or turn by more than max_normal_turn.
      constexpr std::int32_t kOmega = -1;
      std::vector<std::array<std::int32_t, 3>> fu, fv;
      boundary_faces(u, &fu);
      boundary_faces(v, &fv);
      bool edge = false;
      const double cos_turn = std::cos(opt_.max_normal_turn * kPi / 180.0);
      for (const auto& f : fu) {
        const bool has_v = std::find(f.begin(), f.end(), v) != f.end();
        for (std::int32_t x : f) {
          if (x == u) continue;
          eu.push_back(std::minmax(x, kOmega));
          if (has_v && x != v) {
            luv.push_back(x);
            euv.push_back(std::minmax(x, kOmega));
          }
        }
        edge = edge || has_v;
        if (!has_v) {
          std::array<std::int32_t, 3> g = f;
          *std::find(g.begin(), g.end(), u) = v;
          const Vec3 n0 = normal(f);
          const Vec3 n1 = (P[static_cast<size_t>(g[1])] - P[static_cast<size_t>(g[0])])
                              .cross(P[static_cast<size_t>(g[2])] - P[static_cast<size_t>(g[0])]);
          const double den = n0.norm() * n1.norm();
          if (!(den > 0.0 && n0.dot(n1) > cos_turn * den)) return false;
        }
      }
      if (!edge) return false;
      for (const auto& f : fv)
        for (std::int32_t x : f)
          if (x != v) ev.push_back(std::minmax(x, kOmega));
      nu.push_back(kOmega);
      nv.push_back(kOmega);
      luv.push_back(kOmega);
    }
    const auto uniq = [](auto& x) {
      std::sort(x.begin(), x.end());
      x.erase(std::unique(x.begin(), x.end()), x.end());
    };
    uniq(nu);
    uniq(nv);
    uniq(luv);
    uniq(eu);
    uniq(ev);
    uniq(euv);
    std::vector<std::int32_t> common;
    std::set_intersection(nu.begin(), nu.end(), nv.begin(), nv.end(), std::back_inserter(common));
    for (std::int32_t w : common)
      if (w != u && w != v && !std::binary_search(luv.begin(), luv.end(), w)) return false;
    std::vector<std::pair<std::int32_t, std::int32_t>> ecommon;
    std::set_intersection(eu.begin(), eu.end(), ev.begin(), ev.end(), std::back_inserter(ecommon));
    for (const auto& e : ecommon) {
      if (e.first == u || e.second == u || e.first == v || e.second == v) continue;
      if (!std::binary_search(euv.begin(), euv.end(), e)) return false;
    }
    const std::int32_t m = mat[static_cast<size_t>(su[0])];
    const std::vector<std::int32_t> dead = su;
    for (std::int32_t t : dead) kill_tet(t);
    for (size_t k = 0; k < nt.size(); ++k) add_tet(nt[k], m, nq[k]);
    removed[us] = 1;
    ++stats_.contractions;
    if (on_surface) ++stats_.boundary_contractions;
    return true;
  }

  // Collapse of a cluster of almost coincident vertices (seed and the vertices joined to it by
  // edges no longer than cluster_length, at most kMaxCluster) into one of them, r, which keeps
  // its position: tets with two or more members vanish, the others get r for their member. With
  // boundary members r is one of them (the surface moves by at most the cluster's diameter, which
  // must stay within surface_tolerance; the member nearest its projection is tried first).
  // Committed when every new tet is positive (exact), the
  // minimum dihedral angle of the new tets is larger than that of the tets they replace, their
  // mean ratio at least max(the mesh minimum before improvement, kClusterMeanRatioDrop times the
  // old minimum) (removing a cluster turns its flat tets into needles first), the link of r is a
  // 2-sphere (r interior, or a boundary r whose cluster's boundary faces all had two members: a
  // void no larger than the cluster, which fills in, r then interior) or a disk with one boundary
  // cycle (r on the boundary), and no boundary triangle turns by more than max_normal_turn. Single edge contraction cannot do this when the
  // members lie in one plane with an interior vertex among them (a sample with value exactly iso
  // and the dual-contouring vertices of its cells pressed against it).
  bool collapse_cluster(std::int32_t seed) {
    constexpr size_t kMaxCluster = 8;
    constexpr double kClusterMeanRatioDrop = 0.25;
    if (!(opt_.cluster_length > 0.0)) return false;
    std::vector<std::int32_t> members = {seed};
    for (size_t i = 0; i < members.size(); ++i) {
      const std::int32_t x = members[i];
      const auto xs = static_cast<size_t>(x);
      if (!active[xs] || fixed[xs] || removed[xs]) return false;
      for (std::int32_t t : vt[xs])
        for (std::int32_t w : T[static_cast<size_t>(t)])
          if (w != x && std::find(members.begin(), members.end(), w) == members.end() &&
              (P[static_cast<size_t>(w)] - P[xs]).norm() <= opt_.cluster_length) {
            members.push_back(w);
            if (members.size() > kMaxCluster) return false;
          }
    }
    if (members.size() < 2) return false;
    bool any_boundary = false;
    double diameter = 0.0;
    for (std::int32_t x : members) {
      any_boundary = any_boundary || boundary[static_cast<size_t>(x)];
      for (std::int32_t y : members)
        diameter = std::max(diameter, (P[static_cast<size_t>(x)] - P[static_cast<size_t>(y)]).norm());
    }
    if (any_boundary && (!(opt_.surface_tolerance > 0.0) || diameter > opt_.surface_tolerance))
      return false;
    const auto member = [&](std::int32_t w) {
      return std::find(members.begin(), members.end(), w) != members.end();
    };
    std::vector<std::int32_t> affected;
    for (std::int32_t x : members)
      for (std::int32_t t : vt[static_cast<size_t>(x)])
        if (std::find(affected.begin(), affected.end(), t) == affected.end()) affected.push_back(t);
    if (!one_material(affected)) return false;
    Quality old{kInf, kInf};
    for (std::int32_t t : affected) worst_of(q[static_cast<size_t>(t)], &old);
    // Boundary faces of the members before (for the turn of the new ones), by their other edge.
    std::vector<std::array<std::int32_t, 3>> old_faces;
    if (any_boundary) {
      std::vector<std::array<std::int32_t, 3>> f;
      for (std::int32_t x : members) {
        if (!boundary[static_cast<size_t>(x)]) continue;
        boundary_faces(x, &f);
        old_faces.insert(old_faces.end(), f.begin(), f.end());
      }
    }
    const double cos_turn = std::cos(opt_.max_normal_turn * kPi / 180.0);
    // Candidates for r: with boundary members, those nearest the surface first.
    std::vector<std::pair<double, std::int32_t>> order;
    for (std::int32_t x : members) {
      if (any_boundary && !boundary[static_cast<size_t>(x)]) continue;
      double d = 0.0;
      if (any_boundary && opt_.project) {
        const Vec3& p = P[static_cast<size_t>(x)];
        const Vec3 y = opt_.project(p);
        d = y.allFinite() && !(y == p) ? (y - p).norm() : (y == p ? 0.0 : kInf);
      }
      order.push_back({d, x});
    }
    std::sort(order.begin(), order.end());
    for (const auto& [dist, r] : order) {
      std::vector<Tet> nt;
      std::vector<Quality> nq;
      Quality now{kInf, kInf};
      bool ok = true;
      for (std::int32_t t : affected) {
        Tet tt = T[static_cast<size_t>(t)];
        int k = 0;
        for (std::int32_t& w : tt)
          if (member(w)) {
            w = r;
            ++k;
          }
        if (k >= 2) continue;
        nt.push_back(tt);
        nq.push_back(quality_of(tt));
        worst_of(nq.back(), &now);
        if (!(now.dihedral > old.dihedral) ||
            !(now.mean_ratio >= std::max(stats_.min_mean_ratio_before,
                                         std::min(old.mean_ratio,
                                                  kClusterMeanRatioDrop * old.mean_ratio)))) {
          ok = false;
          break;
        }
      }
      if (!ok || nt.empty() || !link_is_ball(r, nt, any_boundary)) continue;
      if (any_boundary && link_closed_ && !opt_.fill_voids) {
        ++stats_.void_refusals;  // the boundary would lose a component
        continue;
      }
      if (any_boundary) {
        // The new boundary faces (r, a, b): each replaces the old boundary face (m, a, b) of a
        // member; no turn beyond max_normal_turn from its normal before improvement.
        for (const auto& f : link_boundary_faces_) {
          const Vec3 n1 = (P[static_cast<size_t>(f[1])] - P[static_cast<size_t>(f[0])])
                              .cross(P[static_cast<size_t>(f[2])] - P[static_cast<size_t>(f[0])]);
          bool found = false;
          for (const auto& g : old_faces) {
            const int at = member(g[0]) ? 0 : member(g[1]) ? 1 : 2;
            // Same rotation: (r, a, b) ~ (m, a, b) with m at g[at].
            const std::int32_t a = g[static_cast<size_t>((at + 1) % 3)],
                               b = g[static_cast<size_t>((at + 2) % 3)];
            if (member(a) || member(b)) continue;
            const int rf = f[0] == r ? 0 : f[1] == r ? 1 : 2;
            if (f[static_cast<size_t>((rf + 1) % 3)] != a || f[static_cast<size_t>((rf + 2) % 3)] != b)
              continue;
            const Vec3 n0 = original_normal(g);
            const double den = n0.norm() * n1.norm();
            found = den > 0.0 && n0.dot(n1) > cos_turn * den;
            break;
          }
          if (!found) {
            ok = false;
            break;
          }
        }
        if (!ok) continue;
      }
      // A void filled in: the other vertices of its faces must be active (complete stars) so
      // that those left without boundary faces are told and become interior.
      std::vector<std::int32_t> others;
      if (any_boundary && link_closed_) {
        for (const auto& f : old_faces)
          for (std::int32_t x : f)
            if (!member(x)) others.push_back(x);
        bool complete = true;
        for (std::int32_t x : others) complete = complete && active[static_cast<size_t>(x)];
        if (!complete) continue;
      }
      const std::int32_t m = mat[static_cast<size_t>(affected[0])];
      for (std::int32_t t : affected) kill_tet(t);
      for (size_t k = 0; k < nt.size(); ++k) add_tet(nt[k], m, nq[k]);
      {
        std::vector<std::array<std::int32_t, 3>> f;
        for (std::int32_t x : others) {
          boundary_faces(x, &f);
          if (f.empty() && boundary[static_cast<size_t>(x)]) {
            boundary[static_cast<size_t>(x)] = 0;
            unboundary[static_cast<size_t>(x)] = 1;
          }
        }
      }
      for (std::int32_t x : members)
        if (x != r) {
          removed[static_cast<size_t>(x)] = 1;
          ++stats_.contractions;
          if (boundary[static_cast<size_t>(x)]) ++stats_.boundary_contractions;
        }
      if (any_boundary && link_closed_) {
        boundary[static_cast<size_t>(r)] = 0;
        unboundary[static_cast<size_t>(r)] = 1;
        ++stats_.voids_filled;
      }
      ++stats_.clusters;
      return true;
    }
    return false;
  }

  // The link of r in the tets `nt` (the triangles opposite r; at least one, four for a sphere):
  // a 2-sphere, or with `on_boundary`
  // a 2-sphere (link_closed_) or a disk with one boundary cycle (each edge in one or two triangles, each vertex with zero or
  // two boundary edges and one fan, connected, Euler characteristic 2 or 1). Fills
  // link_boundary_faces_ with the boundary faces (r, a, b), outward, of the tets at the disk's
  // boundary edges.
  bool link_is_ball(std::int32_t r, const std::vector<Tet>& nt, bool on_boundary) {
    link_boundary_faces_.clear();
    std::vector<std::array<std::int32_t, 3>> tris;  // opposite r, oriented as seen from r's tet
    for (const Tet& t : nt) {
      const int at = index_in(t, r);
      if (at < 0) continue;
      // Face opposite corner `at`, outward for the tet: kTetFaces face whose corners exclude at.
      for (const auto& f : kTetFaces) {
        if (f[0] == at || f[1] == at || f[2] == at) continue;
        tris.push_back({t[static_cast<size_t>(f[0])], t[static_cast<size_t>(f[1])],
                        t[static_cast<size_t>(f[2])]});
      }
    }
    if (tris.empty() || (!on_boundary && tris.size() < 4)) return false;
    // Undirected edges with their directed uses.
    std::vector<std::pair<std::pair<std::int32_t, std::int32_t>, int>> edges;  // (lo, hi), +-1
    std::vector<std::int32_t> verts;
    for (const auto& f : tris) {
      auto sf = f;
      std::sort(sf.begin(), sf.end());
      for (int k = 0; k < 3; ++k) {
        verts.push_back(f[static_cast<size_t>(k)]);
        const std::int32_t a = f[static_cast<size_t>(k)], b = f[static_cast<size_t>((k + 1) % 3)];
        edges.push_back({std::minmax(a, b), a < b ? 1 : -1});
      }
    }
    {
      std::vector<std::array<std::int32_t, 3>> st = tris;
      for (auto& f : st) std::sort(f.begin(), f.end());
      std::sort(st.begin(), st.end());
      if (std::adjacent_find(st.begin(), st.end()) != st.end()) return false;  // duplicate
    }
    std::sort(edges.begin(), edges.end());
    std::sort(verts.begin(), verts.end());
    verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
    std::vector<std::pair<std::int32_t, std::int32_t>> open;  // boundary edges of the link
    std::int64_t e_count = 0;
    for (size_t i = 0; i < edges.size();) {
      size_t j = i;
      int sum = 0;
      while (j < edges.size() && edges[j].first == edges[i].first) sum += edges[j++].second;
      const size_t uses = j - i;
      if (uses > 2) return false;
      if (uses == 2 && sum != 0) return false;  // inconsistent orientation
      if (uses == 1) open.push_back(edges[i].first);
      ++e_count;
      i = j;
    }
    if (!on_boundary && !open.empty()) return false;
    // A boundary r whose link closes: the cluster's boundary faces all had two members (a void
    // of the cluster's size, which fills in); r becomes an interior vertex.
    link_closed_ = open.empty();
    // Each vertex: zero or two open edges.
    {
      std::vector<std::int32_t> ends;
      for (const auto& e : open) {
        ends.push_back(e.first);
        ends.push_back(e.second);
      }
      std::sort(ends.begin(), ends.end());
      for (size_t i = 0; i < ends.size();) {
        size_t j = i;
        while (j < ends.size() && ends[j] == ends[i]) ++j;
        if (j - i != 2) return false;
        i = j;
      }
    }
    const std::int64_t chi = static_cast<std::int64_t>(verts.size()) - e_count +
                             static_cast<std::int64_t>(tris.size());
    if (chi != (open.empty() ? 2 : 1)) return false;
    // Connected (triangles through shared edges) and one fan per vertex: every vertex's triangles
    // connected through edges at that vertex.
    const auto shares_edge = [](const std::array<std::int32_t, 3>& a,
                                const std::array<std::int32_t, 3>& b, std::int32_t at) {
      int common = 0;
      bool has_at = false;
      for (std::int32_t x : a)
        if (std::find(b.begin(), b.end(), x) != b.end()) {
          ++common;
          has_at = has_at || x == at;
        }
      return common == 2 && (at < 0 || has_at);
    };
    const auto connected = [&](const std::vector<size_t>& ids, std::int32_t at) {
      if (ids.empty()) return false;
      std::vector<char> seen(ids.size(), 0);
      std::vector<size_t> stack = {0};
      seen[0] = 1;
      size_t n = 1;
      while (!stack.empty()) {
        const size_t i = stack.back();
        stack.pop_back();
        for (size_t j = 0; j < ids.size(); ++j)
          if (!seen[j] && shares_edge(tris[ids[i]], tris[ids[j]], at)) {
            seen[j] = 1;
            ++n;
            stack.push_back(j);
          }
      }
      return n == ids.size();
    };
    std::vector<size_t> all(tris.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    if (!connected(all, -1)) return false;
    for (std::int32_t w : verts) {
      std::vector<size_t> around;
      for (size_t i = 0; i < tris.size(); ++i)
        if (std::find(tris[i].begin(), tris[i].end(), w) != tris[i].end()) around.push_back(i);
      if (!connected(around, w)) return false;
    }
    // One boundary cycle: walk the open edges from one end.
    if (on_boundary && !open.empty()) {
      std::vector<char> used(open.size(), 0);
      std::int32_t cur = open[0].second;
      used[0] = 1;
      size_t walked = 1;
      for (bool stepped = true; stepped;) {
        stepped = false;
        for (size_t i = 0; i < open.size(); ++i) {
          if (used[i] || (open[i].first != cur && open[i].second != cur)) continue;
          cur = open[i].first == cur ? open[i].second : open[i].first;
          used[i] = 1;
          ++walked;
          stepped = true;
          break;
        }
      }
      if (walked != open.size()) return false;
      // The boundary faces (r, a, b): for a link triangle (a, b, c) with the open edge a-b
      // (directed as in the triangle), the face (r, b, a) is outward (the tet's faces are
      // outward and the face (r, a, b) is shared with no other tet).
      for (const auto& f : tris)
        for (int k = 0; k < 3; ++k) {
          const std::int32_t a = f[static_cast<size_t>(k)], b = f[static_cast<size_t>((k + 1) % 3)];
          if (std::binary_search(open.begin(), open.end(), std::pair<std::int32_t, std::int32_t>(std::minmax(a, b))))
            link_boundary_faces_.push_back({r, b, a});
        }
    }
    return true;
  }

  // Checks the star of v at the position P[v]: the worst quality, stopping early below `old`.
  Quality star_quality(std::int32_t v, const Quality& old, std::vector<Quality>* trial) const {
    Quality now{kInf, kInf};
    trial->clear();
    for (std::int32_t t : vt[static_cast<size_t>(v)]) {
      trial->push_back(quality_of(T[static_cast<size_t>(t)]));
      worst_of(trial->back(), &now);
      if (!better(now, old)) break;
    }
    return now;
  }

  // fn(key, face, t) for each face of each tet t of v's star that contains v, in the tet's
  // orientation; key identifies the face by its two other vertices (lower id in the high word).
  template <typename Fn>
  void for_each_star_face(std::int32_t v, Fn&& fn) const {
    for (std::int32_t t : vt[static_cast<size_t>(v)]) {
      const Tet& tt = T[static_cast<size_t>(t)];
      for (const auto& f : kTetFaces) {
        const std::array<std::int32_t, 3> fc = {tt[static_cast<size_t>(f[0])],
                                                tt[static_cast<size_t>(f[1])],
                                                tt[static_cast<size_t>(f[2])]};
        const int at = fc[0] == v ? 0 : fc[1] == v ? 1 : fc[2] == v ? 2 : -1;
        if (at < 0) continue;
        const auto [lo, hi] = std::minmax(fc[static_cast<size_t>((at + 1) % 3)],
                                          fc[static_cast<size_t>((at + 2) % 3)]);
        fn((static_cast<std::int64_t>(lo) << 32) | static_cast<std::uint32_t>(hi), fc, t);
      }
    }
  }

  // The boundary faces of v, outward (counter-clockwise seen from outside).
  void boundary_faces(std::int32_t v, std::vector<std::array<std::int32_t, 3>>* out) const {
    out->clear();
    // The faces of the star that contain v, keyed by their other two vertices: a key seen once
    // is a boundary face.
    std::vector<FaceEntry>& e = scratch_faces_;
    e.clear();
    for_each_star_face(v, [&](std::int64_t key, const std::array<std::int32_t, 3>& fc,
                              std::int32_t) { e.push_back({key, fc}); });
    std::sort(e.begin(), e.end(), [](const FaceEntry& a, const FaceEntry& b) { return a.key < b.key; });
    for (size_t i = 0; i < e.size();) {
      size_t j = i;
      while (j < e.size() && e[j].key == e[i].key) ++j;
      if (j - i == 1) out->push_back(e[i].face);
      i = j;
    }
  }

  // The faces of v's one surface sheet, for a vertex whose star has several materials
  // (move_interfaces): its boundary faces (outward) and the faces between two materials
  // (outward from the lower material id). False when they do not all separate the same two
  // sides (outside counts as one), or there is none: v is on no sheet or on a junction.
  bool interface_faces(std::int32_t v, std::vector<std::array<std::int32_t, 3>>* out) const {
    out->clear();
    struct Entry {
      std::int64_t key;
      std::array<std::int32_t, 3> face;
      std::int32_t material;
    };
    std::vector<Entry> e;
    for_each_star_face(v, [&](std::int64_t key, const std::array<std::int32_t, 3>& fc,
                              std::int32_t t) {
      e.push_back({key, fc, mat[static_cast<size_t>(t)]});
    });
    std::sort(e.begin(), e.end(), [](const Entry& a, const Entry& b) {
      return a.key < b.key || (a.key == b.key && a.material < b.material);
    });
    bool have_sides = false;
    std::pair<std::int64_t, std::int64_t> sides{0, 0};
    for (size_t i = 0; i < e.size();) {
      size_t j = i;
      while (j < e.size() && e[j].key == e[i].key) ++j;
      std::pair<std::int64_t, std::int64_t> s;
      if (j - i == 1) {
        s = {e[i].material, std::numeric_limits<std::int64_t>::max()};  // the outside
      } else if (j - i == 2 && e[i].material != e[i + 1].material) {
        s = {e[i].material, e[i + 1].material};
      } else {
        if (j - i > 2) return false;
        i = j;
        continue;
      }
      if (have_sides && s != sides) return false;
      have_sides = true;
      sides = s;
      out->push_back(e[i].face);
      i = j;
    }
    return !out->empty();
  }

  bool can_project() const { return static_cast<bool>(opt_.project) || static_cast<bool>(opt_.project_vertex); }

  // x mapped onto the surface of v: by the per-vertex projector when given, else by `project`
  // (failed when it returns x itself: the projection did not reach the surface).
  bool project_point(std::int32_t v, const Vec3& x, Vec3* out) const {
    if (opt_.project_vertex) return opt_.project_vertex(gid[static_cast<size_t>(v)], x, out);
    *out = opt_.project(x);
    return !(*out == x);
  }

  // Whether v may move and along what: false when it may not; *on_surface when it moves along
  // a surface sheet. For a vertex on an interface (move_interfaces) the sheet's faces are put in
  // *faces; for one on the boundary only they are left to surface_faces().
  bool movable(std::int32_t v, bool* on_surface, std::vector<std::array<std::int32_t, 3>>* faces) const {
    const auto vs = static_cast<size_t>(v);
    faces->clear();
    if (!one_material(vt[vs])) {
      if (!opt_.move_interfaces || !interface_faces(v, faces)) return false;
      *on_surface = true;
    } else {
      *on_surface = boundary[vs];
    }
    return !*on_surface || can_project();
  }
  // The faces of the sheet of a movable vertex on a surface (outward normals, consistent).
  void surface_faces(std::int32_t v, std::vector<std::array<std::int32_t, 3>>* faces) const {
    if (faces->empty()) boundary_faces(v, faces);
  }

  Vec3 normal(const std::array<std::int32_t, 3>& f) const {
    const Vec3& a = P[static_cast<size_t>(f[0])];
    return (P[static_cast<size_t>(f[1])] - a).cross(P[static_cast<size_t>(f[2])] - a);
  }
  Vec3 original_normal(const std::array<std::int32_t, 3>& f) const {
    const auto at = [&](int k) -> const Vec3& {
      return original_[static_cast<size_t>(gid[static_cast<size_t>(f[static_cast<size_t>(k)])])];
    };
    return (at(1) - at(0)).cross(at(2) - at(0));
  }

  // One smoothing attempt of vertex v; true when a move was committed.
  bool smooth(std::int32_t v) {
    const auto vs = static_cast<size_t>(v);
    if (!active[vs] || fixed[vs] || removed[vs] || vt[vs].empty()) return false;
    bool on_boundary = false;
    std::vector<std::array<std::int32_t, 3>> faces;
    if (!movable(v, &on_boundary, &faces)) return false;
    Quality old{kInf, kInf};
    for (std::int32_t t : vt[vs]) worst_of(q[static_cast<size_t>(t)], &old);
    if (!bad(old)) return false;
    const Vec3 start = P[vs];
    Vec3 target = Vec3::Zero();
    std::vector<Vec3> normals;
    if (!on_boundary) {
      double weight = 0.0;
      for (std::int32_t t : vt[vs]) {
        const Tet& tt = T[static_cast<size_t>(t)];
        const Vec3 &p0 = P[static_cast<size_t>(tt[0])], &p1 = P[static_cast<size_t>(tt[1])],
                   &p2 = P[static_cast<size_t>(tt[2])], &p3 = P[static_cast<size_t>(tt[3])];
        const double vol = std::max((p1 - p0).cross(p2 - p0).dot(p3 - p0), 0.0);
        target += vol * 0.25 * (p0 + p1 + p2 + p3);
        weight += vol;
      }
      if (!(weight > 0.0)) return false;
      target /= weight;
    } else {
      surface_faces(v, &faces);
      if (faces.empty()) return false;
      Vec3 centre = Vec3::Zero(), nsum = Vec3::Zero();
      double area = 0.0;
      for (const auto& f : faces) {
        const Vec3 n = normal(f);
        normals.push_back(original_normal(f));
        const double a = n.norm();
        centre += a * (P[static_cast<size_t>(f[0])] + P[static_cast<size_t>(f[1])] +
                       P[static_cast<size_t>(f[2])]) /
                  3.0;
        area += a;
        nsum += n;
      }
      if (!(area > 0.0) || !(nsum.norm() > 0.0)) return false;
      centre /= area;
      const Vec3 nn = nsum.normalized();
      Vec3 d = centre - start;
      d -= d.dot(nn) * nn;  // tangential part of the Laplace-Beltrami step
      target = start + d;
    }
    const double cos_turn = std::cos(opt_.max_normal_turn * kPi / 180.0);
    std::vector<Quality> trial;
    double step = opt_.step;
    for (int attempt = 0; attempt < 3; ++attempt, step *= 0.5) {
      Vec3 p = start + step * (target - start);
      if (on_boundary) {
        const Vec3 flat = p;
        if (!project_point(v, flat, &p)) continue;  // the projection did not reach the surface
      }
      if (!p.allFinite() || p == start) continue;
      P[vs] = p;
      bool ok = true;
      for (size_t k = 0; k < faces.size() && ok; ++k) {
        const Vec3 n = normal(faces[k]);
        const double den = n.norm() * normals[k].norm();
        ok = den > 0.0 && n.dot(normals[k]) > cos_turn * den;
      }
      if (ok && better(star_quality(v, old, &trial), old)) {
        const auto& st = vt[vs];
        for (size_t k = 0; k < st.size(); ++k) q[static_cast<size_t>(st[k])] = trial[k];
        if (on_boundary)
          ++stats_.boundary_moves;
        else
          ++stats_.moves;
        return true;
      }
      P[vs] = start;
    }
    ++stats_.refused;
    return false;
  }

  // The minimum dihedral angle (degrees) of the star tet t with v at p, for the search only
  // (floating-point sign; every committed position is checked exactly by quality_of).
  double search_dihedral(std::int32_t t, std::int32_t v, const Vec3& p) const {
    std::array<Vec3, 4> c = corners_of(T[static_cast<size_t>(t)]);
    c[static_cast<size_t>(index_in(T[static_cast<size_t>(t)], v))] = p;
    if (!((c[1] - c[0]).cross(c[2] - c[0]).dot(c[3] - c[0]) > 0.0)) return -90.0;
    const std::array<double, 6> cs = dihedral_cosines(c);
    return std::acos(std::clamp(*std::max_element(cs.begin(), cs.end()), -1.0, 1.0)) *
           (180.0 / kPi);
  }

  // The boundary triangles of v turn by at most max_normal_turn from their original normals.
  bool normals_kept(const std::vector<std::array<std::int32_t, 3>>& faces,
                    const std::vector<Vec3>& normals) const {
    const double cos_turn = std::cos(opt_.max_normal_turn * kPi / 180.0);
    for (size_t k = 0; k < faces.size(); ++k) {
      const Vec3 n = normal(faces[k]);
      const double den = n.norm() * normals[k].norm();
      if (!(den > 0.0 && n.dot(normals[k]) > cos_turn * den)) return false;
    }
    return true;
  }

  // Sliver-specific smoothing of v (non-smooth ascent of the worst dihedral angle of its star):
  // the gradients of the tets within kActive degrees of the worst one (central differences)
  // give candidate directions (each gradient, their normalised sum, the min-norm point of their
  // convex hull); the one whose smallest directional derivative is largest is searched with
  // halving steps. A boundary vertex moves in the plane of its boundary triangles and is then
  // projected onto the surface. Every accepted step raises the star's worst dihedral angle and
  // passes the exact check (better() on the star); true when v moved.
  bool optimise(std::int32_t v) {
    const auto vs = static_cast<size_t>(v);
    if (!active[vs] || fixed[vs] || removed[vs] || vt[vs].empty()) return false;
    bool on_boundary = false;
    std::vector<std::array<std::int32_t, 3>> faces;
    if (!movable(v, &on_boundary, &faces)) return false;
    Quality cur{kInf, kInf};
    for (std::int32_t t : vt[vs]) worst_of(q[static_cast<size_t>(t)], &cur);
    if (!(cur.dihedral < opt_.optimise_below)) return false;
    const Vec3 start = P[vs];
    double scale = kInf;  // the shortest edge at v
    for (std::int32_t t : vt[vs])
      for (std::int32_t w : T[static_cast<size_t>(t)])
        if (w != v) scale = std::min(scale, (P[static_cast<size_t>(w)] - start).norm());
    if (!(scale > 0.0) || !std::isfinite(scale)) return false;
    std::vector<Vec3> normals;
    if (on_boundary) {
      surface_faces(v, &faces);
      if (faces.empty()) return false;
      for (const auto& f : faces) normals.push_back(original_normal(f));
    }
    constexpr double kActive = 0.05;  // degrees
    constexpr int kIterations = 12, kHalvings = 8;
    const double h = 1e-6 * scale;
    const auto& star = vt[vs];
    std::vector<double> val(star.size());
    std::vector<Vec3> grads;
    std::vector<Quality> trial;
    bool moved = false;
    for (int it = 0; it < kIterations; ++it) {
      const Vec3 p = P[vs];
      double worst = kInf;
      for (size_t k = 0; k < star.size(); ++k) {
        val[k] = search_dihedral(star[k], v, p);
        worst = std::min(worst, val[k]);
      }
      Vec3 tangent_normal = Vec3::Zero();
      if (on_boundary) {
        for (const auto& f : faces) tangent_normal += normal(f);
        if (!(tangent_normal.norm() > 0.0)) break;
        tangent_normal.normalize();
      }
      grads.clear();
      for (size_t k = 0; k < star.size() && grads.size() < 6; ++k) {
        if (val[k] > worst + kActive) continue;
        Vec3 g;
        for (int a = 0; a < 3; ++a) {
          Vec3 e = Vec3::Zero();
          e[a] = h;
          g[a] = (search_dihedral(star[k], v, p + e) - search_dihedral(star[k], v, p - e)) /
                 (2.0 * h);
        }
        if (on_boundary) g -= g.dot(tangent_normal) * tangent_normal;
        if (g.allFinite()) grads.push_back(g);
      }
      if (grads.empty()) break;
      // Candidate directions; the min-norm point of the hull by a few Frank-Wolfe steps.
      std::vector<Vec3> dirs = grads;
      Vec3 sum = Vec3::Zero();
      for (const Vec3& g : grads)
        if (g.norm() > 0.0) sum += g.normalized();
      dirs.push_back(sum);
      Vec3 m = grads[0];
      for (int k = 0; k < 32 && grads.size() > 1; ++k) {
        size_t best = 0;
        for (size_t i = 1; i < grads.size(); ++i)
          if (grads[i].dot(m) < grads[best].dot(m)) best = i;
        const Vec3 dlt = grads[best] - m;
        const double dd = dlt.squaredNorm();
        if (!(dd > 0.0)) break;
        const double lambda = std::clamp(-m.dot(dlt) / dd, 0.0, 1.0);
        m += lambda * dlt;
      }
      dirs.push_back(m);
      Vec3 dir = Vec3::Zero();
      double rate = 0.0;
      for (const Vec3& d : dirs) {
        if (!(d.norm() > 0.0)) continue;
        const Vec3 u = d.normalized();
        double r = kInf;
        for (const Vec3& g : grads) r = std::min(r, g.dot(u));
        if (r > rate) {
          rate = r;
          dir = u;
        }
      }
      if (!(rate > 0.0)) break;
      bool stepped = false;
      double s = std::min(0.5 * scale, 2.0 * std::max(worst, 1.0) / rate);
      for (int k = 0; k < kHalvings && !stepped; ++k, s *= 0.5) {
        Vec3 x = p + s * dir;
        if (on_boundary) {
          const Vec3 flat = x;
          if (!project_point(v, flat, &x)) continue;
        }
        if (!x.allFinite() || x == p) continue;
        double w = kInf;
        for (size_t i = 0; i < star.size() && w > worst; ++i)
          w = std::min(w, search_dihedral(star[i], v, x));
        if (!(w > worst)) continue;
        P[vs] = x;
        if ((on_boundary && !normals_kept(faces, normals)) ||
            !better(star_quality(v, cur, &trial), cur)) {
          P[vs] = p;
          continue;
        }
        for (size_t i = 0; i < star.size(); ++i) q[static_cast<size_t>(star[i])] = trial[i];
        cur = Quality{kInf, kInf};
        for (const Quality& t : trial) worst_of(t, &cur);
        stepped = true;
        moved = true;
      }
      if (!stepped) break;
    }
    if (moved) {
      if (on_boundary)
        ++stats_.boundary_moves;
      else
        ++stats_.moves;
      ++stats_.optimised;
    }
    return moved;
  }

  // Fitting of the boundary vertex v onto the surface (P[v] -> project(P[v])). Unlike the other
  // operations it may lower the star's quality, but never below the floor (fit_min_dihedral and
  // fit_min_mean_ratio, raised to the mesh's minima before improvement): so the mesh minimum
  // never drops. No inverted tet (exact), normals kept.
  bool fit(std::int32_t v) {
    const auto vs = static_cast<size_t>(v);
    if (!active[vs] || !far[vs] || fixed[vs] || removed[vs] || vt[vs].empty() || !can_project())
      return false;
    bool on_surface = false;
    std::vector<std::array<std::int32_t, 3>> faces;
    if (!movable(v, &on_surface, &faces) || !on_surface) return false;
    const Vec3 start = P[vs];
    Vec3 p;
    if (!project_point(v, start, &p) || p == start || !p.allFinite()) return false;
    Quality old{kInf, kInf};
    for (std::int32_t t : vt[vs]) worst_of(q[static_cast<size_t>(t)], &old);
    const Quality floor{std::min(old.dihedral, std::max(opt_.fit_min_dihedral,
                                                        stats_.min_dihedral_before)),
                        std::min(old.mean_ratio, std::max(opt_.fit_min_mean_ratio,
                                                          stats_.min_mean_ratio_before))};
    surface_faces(v, &faces);
    std::vector<Vec3> normals;
    for (const auto& f : faces) normals.push_back(original_normal(f));
    P[vs] = p;
    std::vector<Quality> trial;
    Quality now{kInf, kInf};
    for (std::int32_t t : vt[vs]) {
      trial.push_back(quality_of(T[static_cast<size_t>(t)]));
      worst_of(trial.back(), &now);
    }
    if (now.dihedral < floor.dihedral || now.mean_ratio < floor.mean_ratio ||
        !(now.dihedral > -kInf) || !normals_kept(faces, normals)) {
      P[vs] = start;
      ++stats_.fits_refused;
      return false;
    }
    const auto& st = vt[vs];
    for (size_t k = 0; k < st.size(); ++k) q[static_cast<size_t>(st[k])] = trial[k];
    far[vs] = 0;
    ++stats_.fits;
    return true;
  }

  // Removal of the boundary tet t with exactly two boundary faces (a cap on the surface edge
  // a-b): its two other faces become boundary faces. Only when the surface stays a manifold (the
  // new boundary edge c-d is not a boundary edge yet, a-b is in no other tet, a and b keep other
  // tets), stays within surface_tolerance (the distance between the edges a-b and c-d, and of the
  // new faces' centres to their projection) and does not fold (each new face's normal within 90
  // degrees of both old ones). No tet is created, so no quality drops.
  bool remove_cap(std::int32_t t) {
    if (!(opt_.surface_tolerance > 0.0) || !opt_.project) return false;
    const Tet tt = T[static_cast<size_t>(t)];
    for (std::int32_t v : tt)
      if (!active[static_cast<size_t>(v)] || fixed[static_cast<size_t>(v)]) return false;
    std::array<int, 4> open_face{};
    int nb = 0;
    for (int f = 0; f < 4; ++f) {
      const auto& fc = kTetFaces[static_cast<size_t>(f)];
      const std::int32_t o = face_tets(tt[static_cast<size_t>(fc[0])], tt[static_cast<size_t>(fc[1])],
                                       tt[static_cast<size_t>(fc[2])], t);
      // A face shared with another material stays an interface.
      if (o >= 0 && mat[static_cast<size_t>(o)] != mat[static_cast<size_t>(t)]) return false;
      open_face[static_cast<size_t>(f)] = o < 0;
      nb += open_face[static_cast<size_t>(f)];
    }
    if (nb != 2) return false;
    // The corners: a, b on both boundary faces, c, d on one each.
    std::array<int, 4> count{};
    for (int f = 0; f < 4; ++f)
      if (open_face[static_cast<size_t>(f)])
        for (int k : kTetFaces[static_cast<size_t>(f)]) ++count[static_cast<size_t>(k)];
    std::vector<std::int32_t> ab, cd;
    for (int k = 0; k < 4; ++k) (count[static_cast<size_t>(k)] == 2 ? ab : cd).push_back(tt[static_cast<size_t>(k)]);
    if (ab.size() != 2 || cd.size() != 2) return false;
    const std::int32_t a = ab[0], b = ab[1], c = cd[0], d = cd[1];
    if (vt[static_cast<size_t>(a)].size() < 2 || vt[static_cast<size_t>(b)].size() < 2) return false;
    for (std::int32_t o : vt[static_cast<size_t>(a)])
      if (o != t && index_in(T[static_cast<size_t>(o)], b) >= 0) return false;
    std::vector<std::array<std::int32_t, 3>> faces;
    boundary_faces(c, &faces);
    for (const auto& f : faces)
      if (std::find(f.begin(), f.end(), d) != f.end()) return false;
    // Geometry: the old and new boundary faces (outward).
    std::vector<Vec3> old_n, new_n;
    std::vector<std::array<std::int32_t, 3>> new_faces;
    for (int f = 0; f < 4; ++f) {
      const auto& fc = kTetFaces[static_cast<size_t>(f)];
      const std::array<std::int32_t, 3> face = {tt[static_cast<size_t>(fc[0])],
                                                tt[static_cast<size_t>(fc[1])],
                                                tt[static_cast<size_t>(fc[2])]};
      if (open_face[static_cast<size_t>(f)]) {
        old_n.push_back(normal(face));
      } else {
        // Seen from the remaining neighbour the face is reversed: outward is -normal.
        new_faces.push_back({face[0], face[2], face[1]});
        new_n.push_back(normal(new_faces.back()));
      }
    }
    // Not folded: each new face within 90 degrees of both old ones (the surface there may be
    // creased; its distance to the surface is bounded below).
    for (const Vec3& n : new_n)
      for (const Vec3& o : old_n)
        if (!(n.dot(o) > 0.0)) return false;
    const Vec3 &pa = P[static_cast<size_t>(a)], &pb = P[static_cast<size_t>(b)],
               &pc = P[static_cast<size_t>(c)], &pd = P[static_cast<size_t>(d)];
    if (segment_distance(pa, pb, pc, pd) > opt_.surface_tolerance) return false;
    for (const auto& f : new_faces) {
      const Vec3 x = (P[static_cast<size_t>(f[0])] + P[static_cast<size_t>(f[1])] +
                      P[static_cast<size_t>(f[2])]) /
                     3.0;
      const Vec3 y = opt_.project(x);
      if (!y.allFinite() || (y - x).norm() > opt_.surface_tolerance) return false;
    }
    kill_tet(t);
    ++stats_.caps_removed;
    return true;
  }

  // Removal of the boundary tet t with exactly three boundary faces (a corner d of the surface
  // whose only tet is t): its fourth face a-b-c becomes a boundary face and d is removed. Only
  // when d is in no other tet (the surface stays a manifold: the fans of a, b, c lose d's two
  // faces each and gain a-b-c), d is within surface_tolerance of the triangle a-b-c, the centre
  // of a-b-c within it of its projection, and a-b-c is not folded (its outward normal within 90
  // degrees of each of d's three faces). The boundary's components and Euler characteristic are
  // kept (one vertex, three edges and two faces fewer). No tet is created.
  bool remove_corner(std::int32_t t) {
    if (!(opt_.surface_tolerance > 0.0) || !opt_.project) return false;
    const Tet tt = T[static_cast<size_t>(t)];
    for (std::int32_t v : tt)
      if (!active[static_cast<size_t>(v)] || fixed[static_cast<size_t>(v)]) return false;
    int inner = -1;  // the face shared with another tet
    for (int f = 0; f < 4; ++f) {
      const auto& fc = kTetFaces[static_cast<size_t>(f)];
      const std::int32_t o = face_tets(tt[static_cast<size_t>(fc[0])], tt[static_cast<size_t>(fc[1])],
                                       tt[static_cast<size_t>(fc[2])], t);
      if (o < 0) continue;
      if (inner >= 0 || mat[static_cast<size_t>(o)] != mat[static_cast<size_t>(t)]) return false;
      inner = f;
    }
    if (inner < 0) return false;  // a tet alone: a component of its own
    const auto& fc = kTetFaces[static_cast<size_t>(inner)];
    std::int32_t d = -1;
    for (std::int32_t v : tt)
      if (v != tt[static_cast<size_t>(fc[0])] && v != tt[static_cast<size_t>(fc[1])] &&
          v != tt[static_cast<size_t>(fc[2])])
        d = v;
    if (vt[static_cast<size_t>(d)].size() != 1) return false;
    // Outward for the remaining neighbour: t's face reversed.
    const std::array<std::int32_t, 3> face = {tt[static_cast<size_t>(fc[0])],
                                              tt[static_cast<size_t>(fc[2])],
                                              tt[static_cast<size_t>(fc[1])]};
    const Vec3 n = normal(face);
    for (int f = 0; f < 4; ++f) {
      if (f == inner) continue;
      const auto& gc = kTetFaces[static_cast<size_t>(f)];
      const Vec3 o = normal({tt[static_cast<size_t>(gc[0])], tt[static_cast<size_t>(gc[1])],
                             tt[static_cast<size_t>(gc[2])]});
      if (!(n.dot(o) > 0.0)) return false;
    }
    const Vec3 &pa = P[static_cast<size_t>(face[0])], &pb = P[static_cast<size_t>(face[1])],
               &pc = P[static_cast<size_t>(face[2])], &pd = P[static_cast<size_t>(d)];
    if (point_triangle_distance(pd, pa, pb, pc) > opt_.surface_tolerance) return false;
    const Vec3 x = (pa + pb + pc) / 3.0;
    const Vec3 y = opt_.project(x);
    if (!y.allFinite() || (y - x).norm() > opt_.surface_tolerance) return false;
    kill_tet(t);
    removed[static_cast<size_t>(d)] = 1;
    ++stats_.corners_removed;
    return true;
  }

  // The distance from p to the triangle a-b-c (the nearest of its plane's foot inside it, and its
  // three edges).
  static double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 n = (b - a).cross(c - a);
    const double nn = n.squaredNorm();
    if (nn > 0.0) {
      const Vec3 foot = p - (p - a).dot(n) / nn * n;
      const auto side = [&](const Vec3& u, const Vec3& v) { return (v - u).cross(foot - u).dot(n) >= 0.0; };
      if (side(a, b) && side(b, c) && side(c, a)) return (p - foot).norm();
    }
    const auto to_segment = [&](const Vec3& u, const Vec3& v) {
      const Vec3 e = v - u;
      const double ee = e.squaredNorm();
      const double s = ee > 0.0 ? std::clamp((p - u).dot(e) / ee, 0.0, 1.0) : 0.0;
      return (p - (u + s * e)).norm();
    };
    return std::min({to_segment(a, b), to_segment(b, c), to_segment(c, a)});
  }

  // The distance between the segments p0-p1 and q0-q1 (sampled closest pair, then clamped).
  static double segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
    const Vec3 u = p1 - p0, v = q1 - q0, w = p0 - q0;
    const double a = u.dot(u), b = u.dot(v), c = v.dot(v), d = u.dot(w), e = v.dot(w);
    const double den = a * c - b * b;
    double s = den > 1e-300 ? std::clamp((b * e - c * d) / den, 0.0, 1.0) : 0.0;
    double t = c > 0.0 ? std::clamp((b * s + e) / c, 0.0, 1.0) : 0.0;
    s = a > 0.0 ? std::clamp((b * t - d) / a, 0.0, 1.0) : 0.0;
    return (p0 + s * u - (q0 + t * v)).norm();
  }

  // One round on the sub-mesh.
  void run() {
    find_boundary();
    for (size_t v = 0; v < P.size(); ++v) fit(static_cast<std::int32_t>(v));
    if (opt_.swaps) {
      for (size_t t = 0; t < T.size(); ++t) {
        if (!alive[t] || !bad(q[t])) continue;
        bool done = false;
        // Edge removal where the tet is flat: at its obtuse dihedral angles, largest first.
        const Tet tt = T[t];
        const std::array<double, 6> cs = dihedral_cosines(corners_of(tt));
        std::array<int, 6> order = {0, 1, 2, 3, 4, 5};
        std::sort(order.begin(), order.end(), [&](int x, int y) {
          return cs[static_cast<size_t>(x)] < cs[static_cast<size_t>(y)];
        });
        // All six for the worst tets (under a third of the target).
        const double last = q[t].dihedral < opt_.target_dihedral / 3.0 ? 2.0 : 0.0;
        for (int e : order) {
          if (done || cs[static_cast<size_t>(e)] > last) break;
          done = remove_edge(tt[static_cast<size_t>(kEdges[e][0])],
                             tt[static_cast<size_t>(kEdges[e][1])]);
        }
        for (int f = 0; f < 4 && !done; ++f) done = swap_face(static_cast<std::int32_t>(t), f);
      }
    }
    if (opt_.surface_tolerance > 0.0)
      for (size_t t = 0; t < T.size(); ++t)
        if (alive[t] && bad(q[t]) && !remove_cap(static_cast<std::int32_t>(t)))
          remove_corner(static_cast<std::int32_t>(t));
    if (opt_.contraction && opt_.cluster_length > 0.0) {
      // Clusters of almost coincident vertices at the bad tets' short edges.
      for (size_t t = 0; t < T.size(); ++t) {
        if (!alive[t] || !bad(q[t])) continue;
        const Tet tt = T[t];
        for (int e = 0; e < 6; ++e) {
          const std::int32_t a = tt[static_cast<size_t>(kEdges[e][0])],
                             b = tt[static_cast<size_t>(kEdges[e][1])];
          if ((P[static_cast<size_t>(a)] - P[static_cast<size_t>(b)]).norm() <= opt_.cluster_length &&
              collapse_cluster(a))
            break;
        }
      }
    }
    if (opt_.contraction) {
      for (size_t t = 0; t < T.size(); ++t) {
        if (!alive[t] || !bad(q[t])) continue;
        // Its short edges (under 0.6 times the longest), shortest first.
        std::array<std::pair<double, int>, 6> edges;
        const Tet tt = T[t];
        for (int e = 0; e < 6; ++e)
          edges[static_cast<size_t>(e)] = {
              (P[static_cast<size_t>(tt[static_cast<size_t>(kEdges[e][0])])] -
               P[static_cast<size_t>(tt[static_cast<size_t>(kEdges[e][1])])])
                  .squaredNorm(),
              e};
        std::sort(edges.begin(), edges.end());
        for (const auto& [len, e] : edges) {
          if (len > 0.36 * edges[5].first) break;
          const std::int32_t a = tt[static_cast<size_t>(kEdges[e][0])],
                             b = tt[static_cast<size_t>(kEdges[e][1])];
          if (contract(a, b) || contract(b, a)) break;
        }
      }
    }
    if (opt_.smoothing) {
      for (int pass = 0; pass < opt_.smoothing_passes; ++pass) {
        std::int64_t moved = 0;
        for (size_t v = 0; v < P.size(); ++v) moved += smooth(static_cast<std::int32_t>(v));
        if (moved == 0) break;
      }
    }
    if (opt_.optimisation) {
      // The worst tets first: their vertices by the ascent of the star's worst dihedral angle.
      std::vector<std::pair<double, std::int32_t>> order;
      for (size_t t = 0; t < T.size(); ++t)
        if (alive[t] && q[t].dihedral < opt_.optimise_below)
          order.push_back({q[t].dihedral, static_cast<std::int32_t>(t)});
      std::sort(order.begin(), order.end());
      for (const auto& [d, t] : order) {
        if (!alive[static_cast<size_t>(t)]) continue;
        const Tet tt = T[static_cast<size_t>(t)];
        for (std::int32_t v : tt) optimise(v);
      }
    }
  }

 private:
  const TetImproveOptions& opt_;
  TetImproveStats& stats_;
  const std::vector<Vec3>& original_;
  mutable std::vector<FaceEntry> scratch_faces_;
  std::vector<Tet> scratch_tets_;
  std::vector<Quality> scratch_quality_;
  std::vector<std::array<std::int32_t, 3>> link_boundary_faces_;
  bool link_closed_ = false;
};

void check_options(const TetImproveOptions& o) {
  const auto fail = [](const std::string& what) { throw InputError("improve_tets: " + what); };
  if (!(o.target_dihedral > 0.0 && o.target_dihedral <= 70.5))
    fail("target_dihedral must be in (0, 70.5] degrees");
  if (!(o.target_mean_ratio >= 0.0 && o.target_mean_ratio <= 1.0))
    fail("target_mean_ratio must be in [0, 1]");
  if (o.rounds < 0 || o.smoothing_passes < 0) fail("rounds and smoothing_passes must be >= 0");
  if (!(o.step > 0.0 && o.step <= 1.0)) fail("step must be in (0, 1]");
  if (o.max_ring < 3 || o.max_ring > 12) fail("max_ring must be in [3, 12]");
  if (!(o.min_flat_dihedral >= 0.0 && o.min_flat_dihedral <= 70.5))
    fail("min_flat_dihedral must be in [0, 70.5] degrees");
  if (!(o.fit_distance >= 0.0) || !(o.surface_tolerance >= 0.0))
    fail("fit_distance and surface_tolerance must be >= 0");
  if (!(o.cluster_length >= 0.0)) fail("cluster_length must be >= 0");
  if (!(o.fit_min_dihedral >= 0.0 && o.fit_min_dihedral <= 70.5) ||
      !(o.fit_min_mean_ratio >= 0.0 && o.fit_min_mean_ratio <= 1.0))
    fail("fit_min_dihedral must be in [0, 70.5] degrees and fit_min_mean_ratio in [0, 1]");
  if (!(o.max_normal_turn > 0.0 && o.max_normal_turn < 90.0))
    fail("max_normal_turn must be in (0, 90) degrees");
}

}  // namespace

double tet_min_dihedral_checked(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return tet_quality(a, b, c, d).dihedral;
}

TetImproveStats improve_tets(Mesh& mesh, const TetImproveOptions& options) {
  check_vertex_ids(mesh);
  check_options(options);
  TetImproveStats stats;
  auto& cells = mesh.tets.cells;
  stats.tets_before = static_cast<std::int64_t>(cells.size());
  const auto quality_of = [&](const Tet& t) {
    return tet_quality(mesh.points[static_cast<size_t>(t[0])], mesh.points[static_cast<size_t>(t[1])],
                       mesh.points[static_cast<size_t>(t[2])], mesh.points[static_cast<size_t>(t[3])]);
  };
  const auto is_bad = [&](const Quality& x) {
    return x.dihedral < options.target_dihedral || x.mean_ratio < options.target_mean_ratio;
  };
  std::vector<Quality> quality(cells.size());
  tbb::parallel_for(size_t{0}, cells.size(), [&](size_t t) { quality[t] = quality_of(cells[t]); });
  const auto minima = [&](double* mr, double* dih, std::int64_t* bad, std::int64_t* inverted,
                          double* positive_mr, double* positive_dih) {
    *mr = kInf;
    *dih = 180.0;
    *bad = 0;
    *inverted = 0;
    *positive_mr = kInf;
    *positive_dih = 180.0;
    for (const Quality& qq : quality) {
      *mr = std::min(*mr, qq.mean_ratio);
      *dih = std::min(*dih, qq.dihedral);
      *bad += is_bad(qq);
      if (qq.dihedral > -kInf) {
        *positive_mr = std::min(*positive_mr, qq.mean_ratio);
        *positive_dih = std::min(*positive_dih, qq.dihedral);
      } else {
        ++*inverted;
      }
    }
    if (quality.empty()) *mr = 0.0;
    if (!(*positive_mr < kInf)) {
      *positive_mr = 0.0;
      *positive_dih = 0.0;
    }
  };
  minima(&stats.min_mean_ratio_before, &stats.min_dihedral_before, &stats.bad_before,
         &stats.inverted_before, &stats.min_positive_mean_ratio_before,
         &stats.min_positive_dihedral_before);
  const size_t n = mesh.points.size();
  std::vector<char> fixed(n, 0), removed(n, 0);
  for (size_t v = 0; v < mesh.point_tags.size() && v < n; ++v)
    if (mesh.point_tags[v] & (kTagFeature | (options.move_interfaces ? 0u : kTagInterface)))
      fixed[v] = 1;
  const bool has_material = !mesh.tets.material.empty();
  // Boundary triangles are named by global ids (removed vertices keep their slot until the end):
  // their original normals bound the turn of every boundary move.
  const std::vector<Vec3> original =
      options.project || options.project_vertex ? mesh.points : std::vector<Vec3>{};
  std::vector<char> in_a(n, 0);
  std::vector<std::int32_t> local(n, -1);
  // Boundary vertices (tagged kTagBoundary) farther than fit_distance from their projection.
  std::vector<char> far(n, 0);
  std::int64_t far_count = 0;
  if (options.fit_distance > 0.0 && (options.project || options.project_vertex)) {
    const std::uint32_t surface_tags =
        kTagBoundary | (options.move_interfaces ? kTagInterface : 0u);
    tbb::parallel_for(size_t{0}, std::min(n, mesh.point_tags.size()), [&](size_t v) {
      if (!(mesh.point_tags[v] & surface_tags) || fixed[v]) return;
      const Vec3& x = mesh.points[v];
      Vec3 p;
      if (options.project_vertex) {
        if (!options.project_vertex(static_cast<std::int32_t>(v), x, &p)) return;
      } else {
        p = options.project(x);
      }
      far[v] = p.allFinite() && (p - x).norm() > options.fit_distance;
    });
    far_count = std::count(far.begin(), far.end(), 1);
  }
  stats.far_before = far_count;
  std::int64_t bad_prev = stats.bad_before;
  for (int round = 0; round < options.rounds && (bad_prev > 0 || far_count > 0); ++round) {
    ++stats.rounds;
    std::fill(in_a.begin(), in_a.end(), 0);
    for (size_t t = 0; t < cells.size(); ++t)
      if (is_bad(quality[t]))
        for (std::int32_t v : cells[t]) in_a[static_cast<size_t>(v)] = 1;
    if (far_count > 0)
      for (size_t v = 0; v < n; ++v) in_a[v] |= far[v];
    Work w(options, stats, original);
    std::vector<size_t> slots;  // global tets copied out
    for (size_t t = 0; t < cells.size(); ++t) {
      const Tet& c = cells[t];
      if (!(in_a[static_cast<size_t>(c[0])] || in_a[static_cast<size_t>(c[1])] ||
            in_a[static_cast<size_t>(c[2])] || in_a[static_cast<size_t>(c[3])]))
        continue;
      slots.push_back(t);
      Tet lt;
      for (size_t k = 0; k < 4; ++k) {
        const auto g = static_cast<size_t>(c[k]);
        if (local[g] < 0) {
          local[g] = w.add_vertex(c[k], mesh.points[g]);
          w.active.back() = in_a[g];
          w.fixed.back() = fixed[g];
          w.far.back() = far[g];
        }
        lt[k] = local[g];
      }
      w.add_tet(lt, has_material ? mesh.tets.material[t] : 0, quality[t]);
    }
    w.run();
    // Write back: positions, removed vertices, and the alive tets into the slots (then appended,
    // or the unused slots dropped).
    for (size_t v = 0; v < w.P.size(); ++v) {
      const auto g = static_cast<size_t>(w.gid[v]);
      mesh.points[g] = w.P[v];
      if (w.removed[v]) removed[g] = 1;
      if (w.unboundary[v] && g < mesh.point_tags.size())
        mesh.point_tags[g] &= ~static_cast<std::uint32_t>(kTagBoundary);
      far[g] = w.far[v];
      local[g] = -1;
    }
    std::vector<std::pair<Tet, std::int32_t>> out;
    std::vector<Quality> out_q;
    for (size_t t = 0; t < w.T.size(); ++t) {
      if (!w.alive[t]) continue;
      Tet g;
      for (size_t k = 0; k < 4; ++k) g[k] = w.gid[static_cast<size_t>(w.T[t][k])];
      out.push_back({g, w.mat[t]});
      out_q.push_back(w.q[t]);
    }
    // A moved vertex changes the quality of tets outside the sub-mesh only if it is not active;
    // only active vertices move, and their stars are all in the sub-mesh, so `quality` stays
    // exact for the tets left in place.
    std::vector<char> drop;
    const size_t common = std::min(out.size(), slots.size());
    for (size_t k = 0; k < common; ++k) {
      cells[slots[k]] = out[k].first;
      if (has_material) mesh.tets.material[slots[k]] = out[k].second;
      quality[slots[k]] = out_q[k];
    }
    for (size_t k = common; k < out.size(); ++k) {
      cells.push_back(out[k].first);
      if (has_material) mesh.tets.material.push_back(out[k].second);
      quality.push_back(out_q[k]);
    }
    if (slots.size() > out.size()) {
      drop.assign(cells.size(), 0);
      for (size_t k = common; k < slots.size(); ++k) drop[slots[k]] = 1;
      size_t j = 0;
      for (size_t t = 0; t < cells.size(); ++t) {
        if (drop[t]) continue;
        cells[j] = cells[t];
        if (has_material) mesh.tets.material[j] = mesh.tets.material[t];
        quality[j] = quality[t];
        ++j;
      }
      cells.resize(j);
      if (has_material) mesh.tets.material.resize(j);
      quality.resize(j);
    }
    std::int64_t bad = 0;
    for (const Quality& qq : quality) bad += is_bad(qq);
    const std::int64_t far_now = std::count(far.begin(), far.end(), 1);
    const bool fitted = far_now < far_count;
    far_count = far_now;
    if (bad >= bad_prev && round > 0 && !fitted) {
      bad_prev = bad;
      break;
    }
    bad_prev = bad;
  }
  // Remove the contracted vertices (order kept).
  if (std::find(removed.begin(), removed.end(), 1) != removed.end()) {
    std::vector<std::int32_t> map(n, -1);
    std::int32_t next = 0;
    for (size_t v = 0; v < n; ++v) {
      if (removed[v]) continue;
      map[v] = next;
      mesh.points[static_cast<size_t>(next)] = mesh.points[v];
      if (v < mesh.point_tags.size())
        mesh.point_tags[static_cast<size_t>(next)] = mesh.point_tags[v];
      ++next;
    }
    mesh.points.resize(static_cast<size_t>(next));
    if (mesh.point_tags.size() > static_cast<size_t>(next))
      mesh.point_tags.resize(static_cast<size_t>(next));
    for (Tet& t : cells)
      for (std::int32_t& v : t) v = map[static_cast<size_t>(v)];
    stats.point_map = std::move(map);
  }
  stats.far_after = far_count;
  stats.tets_after = static_cast<std::int64_t>(cells.size());
  minima(&stats.min_mean_ratio_after, &stats.min_dihedral_after, &stats.bad_after,
         &stats.inverted_after, &stats.min_positive_mean_ratio_after,
         &stats.min_positive_dihedral_after);
  return stats;
}

}  // namespace octomesh
