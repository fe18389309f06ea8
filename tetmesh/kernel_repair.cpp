#include "tetmesh/kernel_repair.h"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "quality/predicates.h"
#include "quality/self_intersection.h"

namespace octomesh {

namespace {

using Tet = std::array<std::int32_t, 4>;
using Tri = std::array<std::int32_t, 3>;

// Rounds of repair (each: moves, then fans of the tets still not positive), and the most faces a
// region's boundary may have (each peeling step searches its faces and solves a kernel LP).
constexpr int kRounds = 6;
constexpr size_t kMaxRegionFaces = 400;
// The most faces of a region filled by the advancing front (fill_cavity) when no fan fills it.
constexpr size_t kMaxCavityFaces = 2000;
// Front vertices tried per face of the advancing front (best tets first).
constexpr size_t kCandidates = 64;

// The face of `t` opposite slot k, ordered so that a point x in slot k makes the tet positive
// exactly when orient3d(face, x) > 0.
Tri face_towards(const Tet& t, int k) {
  switch (k) {
    case 0: return {t[1], t[3], t[2]};
    case 1: return {t[0], t[2], t[3]};
    case 2: return {t[1], t[0], t[3]};
    default: return {t[0], t[1], t[2]};
  }
}

bool positive(const std::vector<Vec3>& p, const Tet& t) {
  return orient3d(p[static_cast<size_t>(t[0])], p[static_cast<size_t>(t[1])],
                  p[static_cast<size_t>(t[2])], p[static_cast<size_t>(t[3])]) > 0;
}

// Vertex -> tets (compressed rows) of the tets alive when built.
struct Incidence {
  std::vector<std::int64_t> first;
  std::vector<std::int32_t> tets;
  Incidence(size_t points, const std::vector<Tet>& all) : first(points + 1, 0) {
    for (const Tet& t : all)
      for (std::int32_t v : t) ++first[static_cast<size_t>(v) + 1];
    for (size_t v = 0; v < points; ++v) first[v + 1] += first[v];
    tets.resize(static_cast<size_t>(first[points]));
    std::vector<std::int64_t> at(first.begin(), first.end() - 1);
    for (size_t t = 0; t < all.size(); ++t)
      for (std::int32_t v : all[t])
        tets[static_cast<size_t>(at[static_cast<size_t>(v)]++)] = static_cast<std::int32_t>(t);
  }
  template <class F>
  void each(std::int32_t v, F f) const {
    for (std::int64_t i = first[static_cast<size_t>(v)]; i < first[static_cast<size_t>(v) + 1]; ++i)
      f(tets[static_cast<size_t>(i)]);
  }
};

// Fills the region inside the closed boundary `faces` (oriented with the region on their
// positive side): from one point of its kernel (point y moved there), after peeling off, sharpest
// first, tets made of the two faces at a boundary edge where the region is convex (the tet of
// their four corners is positive). The peeled tets and the fan in `out`; false (y where it was)
// when the region cannot be filled so.
bool fill_region(std::vector<Vec3>& points, std::vector<Tri> faces, std::int32_t y,
                 std::vector<Tet>* out, std::int64_t* peeled) {
  out->clear();
  const Vec3 old = points[static_cast<size_t>(y)];
  auto try_fan = [&] {
    if (faces.empty()) return true;
    Vec3 at;
    if (!kernel_centre(points, faces, &at)) return false;
    points[static_cast<size_t>(y)] = at;
    for (const Tri& f : faces)
      if (!positive(points, {f[0], f[1], f[2], y})) {
        points[static_cast<size_t>(y)] = old;
        return false;
      }
    for (const Tri& f : faces) out->push_back({f[0], f[1], f[2], y});
    return true;
  };
  if (try_fan()) return true;
  auto key = [](Tri f) {
    std::sort(f.begin(), f.end());
    return f;
  };
  auto unit_normal = [&](const Tri& f) {
    const Vec3& a = points[static_cast<size_t>(f[0])];
    const Vec3 n = (points[static_cast<size_t>(f[1])] - a).cross(points[static_cast<size_t>(f[2])] - a);
    const double len = n.norm();
    return len > 0.0 ? Vec3(n / len) : Vec3(Vec3::Zero());
  };
  const size_t limit = 2 * faces.size();
  std::int64_t peels = 0;
  for (size_t step = 0; step < limit && !faces.empty(); ++step) {
    // Directed edges -> face.
    std::vector<std::pair<std::uint64_t, size_t>> directed;
    for (size_t i = 0; i < faces.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const auto a = static_cast<std::uint32_t>(faces[i][static_cast<size_t>(k)]);
        const auto b = static_cast<std::uint32_t>(faces[i][static_cast<size_t>((k + 1) % 3)]);
        directed.push_back({static_cast<std::uint64_t>(a) << 32 | b, i});
      }
    std::sort(directed.begin(), directed.end());
    auto find_edge = [&](std::uint32_t a, std::uint32_t b, size_t* face) {
      const std::uint64_t k = static_cast<std::uint64_t>(a) << 32 | b;
      auto it = std::lower_bound(directed.begin(), directed.end(), std::make_pair(k, size_t{0}));
      if (it == directed.end() || it->first != k) return 0;
      *face = it->second;
      int n = 0;
      for (; it != directed.end() && it->first == k; ++it) ++n;
      return n;
    };
    std::vector<Tri> keys;
    for (const Tri& f : faces) keys.push_back(key(f));
    std::vector<Tri> sorted_keys = keys;
    std::sort(sorted_keys.begin(), sorted_keys.end());
    double best_sharpness = -std::numeric_limits<double>::infinity();
    size_t best_f1 = 0, best_f2 = 0;
    Tet best_tet{};
    for (size_t i = 0; i < faces.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const Tri& f1 = faces[i];
        const std::int32_t a = f1[static_cast<size_t>(k)], b = f1[static_cast<size_t>((k + 1) % 3)],
                           c = f1[static_cast<size_t>((k + 2) % 3)];
        size_t j = 0;
        size_t self = 0;
        if (find_edge(static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b), &self) != 1) continue;
        if (find_edge(static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(a), &j) != 1) continue;
        const Tri& f2 = faces[j];
        std::int32_t d = -1;
        for (std::int32_t v : f2)
          if (v != a && v != b) d = v;
        if (d < 0 || d == c) continue;
        const Tet t{a, b, c, d};
        if (!positive(points, t)) continue;
        // The two new faces (the tet's faces other than f1, f2) must not be boundary faces
        // already oriented the same way (they may be there reversed: those cancel).
        const Tri n1 = face_towards(t, 1), n2 = face_towards(t, 0);  // opposite b and a
        bool clash = false;
        for (const Tri& nf : {Tri{n1[0], n1[2], n1[1]}, Tri{n2[0], n2[2], n2[1]}}) {
          const Tri nk = key(nf);
          if (!std::binary_search(sorted_keys.begin(), sorted_keys.end(), nk)) continue;
          // Same orientation iff the stored face is a rotation of nf.
          for (size_t q = 0; q < faces.size(); ++q) {
            if (keys[q] != nk) continue;
            const Tri& g = faces[q];
            for (int r = 0; r < 3; ++r)
              if (g[0] == nf[static_cast<size_t>(r)] && g[1] == nf[static_cast<size_t>((r + 1) % 3)]) clash = true;
          }
        }
        if (clash) continue;
        const double sharpness = -unit_normal(f1).dot(unit_normal(f2));
        if (sharpness > best_sharpness) {
          best_sharpness = sharpness;
          best_f1 = i;
          best_f2 = j;
          best_tet = t;
        }
      }
    if (!(best_sharpness > -std::numeric_limits<double>::infinity())) break;
    const Tet t = best_tet;
    out->push_back(t);
    ++peels;
    // Replace f1, f2 by the tet's other two faces, facing away from it; a face that is already
    // there reversed cancels with it.
    std::vector<Tri> next;
    for (size_t q = 0; q < faces.size(); ++q)
      if (q != best_f1 && q != best_f2) next.push_back(faces[q]);
    for (int k : {0, 1}) {
      const Tri f = face_towards(t, k);
      const Tri nf{f[0], f[2], f[1]};
      const Tri nk = key(nf);
      bool cancelled = false;
      for (size_t q = 0; q < next.size() && !cancelled; ++q)
        if (key(next[q]) == nk) {
          next.erase(next.begin() + static_cast<std::ptrdiff_t>(q));
          cancelled = true;
        }
      if (!cancelled) next.push_back(nf);
    }
    faces = std::move(next);
    if (faces.empty() || faces.size() <= kMaxRegionFaces) {
      const size_t before = out->size();
      if (try_fan()) {
        *peeled += peels;
        return true;
      }
      out->resize(before);
    }
  }
  out->clear();
  points[static_cast<size_t>(y)] = old;
  return false;
}


// The mean ratio of a tet (1: regular, -> 0: flat; <= 0 when not positive): 12 (3 V)^(2/3) over
// the sum of the squared edge lengths.
double mean_ratio(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const double v = (b - a).cross(c - a).dot(d - a) / 6.0;
  if (!(v > 0.0)) return 0.0;
  const double l2 = (b - a).squaredNorm() + (c - a).squaredNorm() + (d - a).squaredNorm() +
                    (c - b).squaredNorm() + (d - b).squaredNorm() + (d - c).squaredNorm();
  return 12.0 * std::cbrt(9.0 * v * v) / l2;
}

Tri sorted_key(Tri f) {
  std::sort(f.begin(), f.end());
  return f;
}

// The advancing front of fill_cavity: the faces still to be closed, oriented with the unfilled
// region on their positive side, with their boxes; alive faces by sorted key; front vertex counts.
class Front {
 public:
  Front(const std::vector<Vec3>& points, const std::vector<Tri>& faces) : points_(points) {
    for (const Tri& f : faces) add(f);
  }
  size_t size() const { return by_key_.size(); }
  const std::vector<Tri>& faces() const { return faces_; }
  bool alive(size_t i) const { return alive_[i] != 0; }
  // The alive face with this vertex set, or -1.
  std::int64_t find(const Tri& f) const {
    const auto it = by_key_.find(sorted_key(f));
    return it == by_key_.end() ? -1 : static_cast<std::int64_t>(it->second);
  }
  void add(const Tri& f) {
    by_key_[sorted_key(f)] = faces_.size();
    faces_.push_back(f);
    alive_.push_back(1);
    Vec3 lo = points_[static_cast<size_t>(f[0])], hi = lo;
    for (std::int32_t v : f) {
      lo = lo.cwiseMin(points_[static_cast<size_t>(v)]);
      hi = hi.cwiseMax(points_[static_cast<size_t>(v)]);
      if (static_cast<size_t>(v) >= uses_.size()) uses_.resize(static_cast<size_t>(v) + 1, 0);
      if (uses_[static_cast<size_t>(v)]++ == 0) vertices_.push_back(v);
    }
    lo_.push_back(lo);
    hi_.push_back(hi);
  }
  void remove(size_t i) {
    alive_[i] = 0;
    by_key_.erase(sorted_key(faces_[i]));
    for (std::int32_t v : faces_[i]) --uses_[static_cast<size_t>(v)];
  }
  // The vertices of alive faces (the list is pruned lazily).
  const std::vector<std::int32_t>& vertices() {
    size_t kept = 0;
    for (std::int32_t v : vertices_)
      if (uses_[static_cast<size_t>(v)] > 0) vertices_[kept++] = v;
    vertices_.resize(kept);
    return vertices_;
  }
  bool box_overlaps(size_t i, const Vec3& lo, const Vec3& hi) const {
    return (lo_[i].array() <= hi.array()).all() && (lo.array() <= hi_[i].array()).all();
  }

 private:
  const std::vector<Vec3>& points_;
  std::vector<Tri> faces_;
  std::vector<char> alive_;
  std::vector<Vec3> lo_, hi_;
  std::map<Tri, size_t> by_key_;
  std::vector<int> uses_;
  std::vector<std::int32_t> vertices_;
};

// True when the tet t = (f[0], f[1], f[2], apex), f alive in the front at index `base`, lies in
// the unfilled region: positive, no front vertex inside it, and none of its three other faces
// meets a front face other than in what they share by index (exact, quality/self_intersection.h);
// a face of t that is in the front already must have t on its positive side.
bool fits(const std::vector<Vec3>& points, Front& front, size_t base, const Tet& t) {
  if (!positive(points, t)) return false;
  Vec3 lo = points[static_cast<size_t>(t[0])], hi = lo;
  for (std::int32_t v : t) {
    lo = lo.cwiseMin(points[static_cast<size_t>(v)]);
    hi = hi.cwiseMax(points[static_cast<size_t>(v)]);
  }
  std::array<Tri, 3> sides;
  std::array<std::int64_t, 3> in_front;
  for (int k = 0; k < 3; ++k) {
    const Tri inward = face_towards(t, k);  // t on its positive side
    sides[static_cast<size_t>(k)] = inward;
    in_front[static_cast<size_t>(k)] = front.find(inward);
    if (in_front[static_cast<size_t>(k)] >= 0) {
      const Tri& g = front.faces()[static_cast<size_t>(in_front[static_cast<size_t>(k)])];
      bool same = false;
      for (int r = 0; r < 3; ++r)
        same = same || (g[0] == inward[static_cast<size_t>(r)] && g[1] == inward[static_cast<size_t>((r + 1) % 3)]);
      if (!same) return false;
    }
  }
  for (std::int32_t q : front.vertices()) {
    if (q == t[0] || q == t[1] || q == t[2] || q == t[3]) continue;
    const Vec3& x = points[static_cast<size_t>(q)];
    if (!((x.array() >= lo.array()).all() && (x.array() <= hi.array()).all())) continue;
    bool inside = true;
    for (int k = 0; k < 4 && inside; ++k) {
      const Tri f = face_towards(t, k);
      inside = orient3d(points[static_cast<size_t>(f[0])], points[static_cast<size_t>(f[1])],
                        points[static_cast<size_t>(f[2])], x) > 0;
    }
    if (inside) return false;
  }
  const auto& faces = front.faces();
  for (size_t g = 0; g < faces.size(); ++g) {
    if (g == base || !front.alive(g) || !front.box_overlaps(g, lo, hi)) continue;
    for (int k = 0; k < 3; ++k) {
      if (in_front[static_cast<size_t>(k)] == static_cast<std::int64_t>(g)) continue;
      if (triangles_intersect(points, sides[static_cast<size_t>(k)], faces[g])) return false;
    }
  }
  return true;
}

}  // namespace

bool kernel_centre(const std::vector<Vec3>& points, const std::vector<Tri>& faces, Vec3* at) {
  const size_t m = faces.size();
  if (m < 4) return false;
  std::vector<Vec3> normal(m);
  std::vector<double> offset(m);
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (size_t i = 0; i < m; ++i) {
    const Vec3& a = points[static_cast<size_t>(faces[i][0])];
    const Vec3& b = points[static_cast<size_t>(faces[i][1])];
    const Vec3& c = points[static_cast<size_t>(faces[i][2])];
    const Vec3 n = (b - a).cross(c - a);
    const double len = n.norm();
    if (!(len > 0.0)) return false;  // a flat face: no point sees it
    normal[i] = n / len;
    offset[i] = normal[i].dot(a);
    for (const Vec3* p : {&a, &b, &c}) {
      lo = lo.cwiseMin(*p);
      hi = hi.cwiseMax(*p);
    }
  }
  // The point of largest clearance r (distance to the nearest face plane) as the linear program
  // max r subject to n_i . x - o_i >= r, in coordinates centred on the faces' box and scaled by
  // its diagonal, the box's six planes added so that it is bounded. Solved through its dual
  // (min sum w_i (-o_i) subject to sum w_i (-n_i, 1) = (0, 0, 0, 1), w >= 0: four equality rows)
  // by the two-phase simplex method with Bland's rule; the primal optimum is the dual's simplex
  // multipliers. Linear in the faces per pivot instead of the cubic count of plane triples.
  const Vec3 mid = 0.5 * (lo + hi);
  const double scale = (hi - lo).norm();
  if (!(scale > 0.0)) return false;
  const size_t rows = 4, cols = m + 6, width = cols + rows + 1;  // real, artificial, rhs
  std::vector<double> cost(cols);
  std::vector<double> tab(rows * width, 0.0);
  auto cell = [&](size_t r, size_t c) -> double& { return tab[r * width + c]; };
  auto set_column = [&](size_t j, const Vec3& n, double o) {
    for (int k = 0; k < 3; ++k) cell(static_cast<size_t>(k), j) = -n[k];
    cell(3, j) = 1.0;
    cost[j] = -o;
  };
  for (size_t i = 0; i < m; ++i) set_column(i, normal[i], (offset[i] - normal[i].dot(mid)) / scale);
  for (int k = 0; k < 3; ++k) {
    const Vec3 e = Vec3::Unit(k);
    set_column(m + 2 * static_cast<size_t>(k), e, (lo[k] - mid[k]) / scale);
    set_column(m + 2 * static_cast<size_t>(k) + 1, -e, -(hi[k] - mid[k]) / scale);
  }
  for (size_t r = 0; r < rows; ++r) cell(r, cols + r) = 1.0;
  cell(3, width - 1) = 1.0;
  std::array<size_t, 4> basis{cols, cols + 1, cols + 2, cols + 3};
  std::vector<double> reduced(width);
  constexpr double eps = 1e-12;
  auto pivot = [&](size_t pr, size_t pc) {
    const double inv = 1.0 / cell(pr, pc);
    for (size_t c = 0; c < width; ++c) cell(pr, c) *= inv;
    for (size_t r = 0; r < rows; ++r) {
      if (r == pr) continue;
      const double f = cell(r, pc);
      if (f == 0.0) continue;
      for (size_t c = 0; c < width; ++c) cell(r, c) -= f * cell(pr, c);
    }
    const double f = reduced[pc];
    if (f != 0.0)
      for (size_t c = 0; c < width; ++c) reduced[c] -= f * cell(pr, c);
    basis[pr] = pc;
  };
  // Minimises the objective whose reduced costs are in `reduced` over the columns below `enter_end`.
  auto run = [&](size_t enter_end) {
    for (size_t iter = 0; iter < 64 * width; ++iter) {
      size_t pc = enter_end;
      for (size_t c = 0; c < enter_end; ++c)
        if (reduced[c] < -eps) {
          pc = c;
          break;
        }
      if (pc == enter_end) return true;
      size_t pr = rows;
      double best = 0.0;
      for (size_t r = 0; r < rows; ++r) {
        if (!(cell(r, pc) > eps)) continue;
        const double ratio = cell(r, width - 1) / cell(r, pc);
        if (pr == rows || ratio < best - eps || (ratio <= best + eps && basis[r] < basis[pr])) {
          pr = r;
          best = ratio;
        }
      }
      if (pr == rows) return false;  // unbounded: cannot happen for this dual
      pivot(pr, pc);
    }
    return false;
  };
  // Phase 1: minimise the sum of the artificials.
  std::fill(reduced.begin(), reduced.end(), 0.0);
  for (size_t r = 0; r < rows; ++r)
    for (size_t c = 0; c < width; ++c)
      if (c < cols || c == width - 1) reduced[c] -= cell(r, c);
  if (!run(cols) || -reduced[width - 1] > 1e-9) return false;
  for (size_t r = 0; r < rows; ++r) {
    if (basis[r] < cols) continue;
    for (size_t c = 0; c < cols; ++c)
      if (std::fabs(cell(r, c)) > 1e-9) {
        pivot(r, c);
        break;
      }
  }
  // Phase 2: the dual's cost; artificials never enter again.
  std::fill(reduced.begin(), reduced.end(), 0.0);
  for (size_t c = 0; c < cols; ++c) reduced[c] = cost[c];
  for (size_t r = 0; r < rows; ++r) {
    if (basis[r] >= cols) continue;
    const double cb = cost[basis[r]];
    for (size_t c = 0; c < width; ++c) reduced[c] -= cb * cell(r, c);
  }
  if (!run(cols)) return false;
  // Multipliers y_k = -reduced cost of artificial k: y = (x, r) in scaled coordinates.
  const Vec3 x(-reduced[cols], -reduced[cols + 1], -reduced[cols + 2]);
  const double radius = -reduced[cols + 3];
  if (!(radius > 1e-12) || !x.allFinite()) return false;
  const Vec3 best = mid + scale * x;
  double clearance = std::numeric_limits<double>::infinity();
  for (size_t l = 0; l < m; ++l) clearance = std::min(clearance, normal[l].dot(best) - offset[l]);
  if (!(clearance > 0.0)) return false;
  *at = best;
  return true;
}

bool cavity_is_embedded(const std::vector<Vec3>& points, const std::vector<Tri>& faces) {
  const size_t n = faces.size();
  std::vector<Vec3> lo(n), hi(n);
  for (size_t i = 0; i < n; ++i) {
    lo[i] = hi[i] = points[static_cast<size_t>(faces[i][0])];
    for (std::int32_t v : faces[i]) {
      lo[i] = lo[i].cwiseMin(points[static_cast<size_t>(v)]);
      hi[i] = hi[i].cwiseMax(points[static_cast<size_t>(v)]);
    }
  }
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      if (!((lo[i].array() <= hi[j].array()).all() && (lo[j].array() <= hi[i].array()).all())) continue;
      if (triangles_intersect(points, faces[i], faces[j])) return false;
    }
  return true;
}

bool fill_cavity(std::vector<Vec3>& points, const std::vector<Tri>& faces, std::vector<Tet>* out,
                 std::int64_t* steiner) {
  out->clear();
  if (faces.empty()) return true;
  if (faces.size() < 4 || !cavity_is_embedded(points, faces)) return false;
  const size_t first_new = points.size();
  const size_t max_steps = 40 * faces.size() + 1000, max_new = 4 * faces.size() + 16;
  std::int64_t added = 0;
  Front front(points, faces);
  std::vector<char> failed(faces.size(), 0);
  auto give_up = [&] {
    out->clear();
    points.resize(first_new);
    return false;
  };
  auto commit = [&](size_t base, const Tet& t) {
    out->push_back(t);
    front.remove(base);
    for (int k = 0; k < 3; ++k) {
      const Tri inward = face_towards(t, k);
      const std::int64_t g = front.find(inward);
      if (g >= 0) {
        front.remove(static_cast<size_t>(g));
      } else {
        front.add({inward[0], inward[2], inward[1]});
        failed.push_back(0);
      }
    }
    std::fill(failed.begin(), failed.end(), 0);
  };
  for (size_t step = 0; front.size() > 0; ++step) {
    if (step >= max_steps) return give_up();
    // The smallest alive face not failed since the last commit.
    size_t base = failed.size();
    double best_area = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < front.faces().size(); ++i) {
      if (!front.alive(i) || failed[i]) continue;
      const Tri& f = front.faces()[i];
      const Vec3& a = points[static_cast<size_t>(f[0])];
      const double area =
          (points[static_cast<size_t>(f[1])] - a).cross(points[static_cast<size_t>(f[2])] - a).norm();
      if (area < best_area) {
        best_area = area;
        base = i;
      }
    }
    if (base == failed.size()) return give_up();
    const Tri f = front.faces()[base];
    const Vec3 a = points[static_cast<size_t>(f[0])];  // copies: points grows below
    const Vec3 b = points[static_cast<size_t>(f[1])];
    const Vec3 c = points[static_cast<size_t>(f[2])];
    // Existing front vertices, best tet first.
    std::vector<std::pair<double, std::int32_t>> candidates;
    for (std::int32_t v : front.vertices()) {
      if (v == f[0] || v == f[1] || v == f[2]) continue;
      const double q = mean_ratio(a, b, c, points[static_cast<size_t>(v)]);
      if (q > 0.0) candidates.push_back({-q, v});
    }
    std::sort(candidates.begin(), candidates.end());
    if (candidates.size() > kCandidates) candidates.resize(kCandidates);
    double found_q = 0.0;
    std::int32_t found = -1;
    for (const auto& [q, v] : candidates) {
      if (fits(points, front, base, {f[0], f[1], f[2], v})) {
        found_q = -q;
        found = v;
        break;
      }
    }
    if (found >= 0 && found_q >= 0.2) {
      commit(base, {f[0], f[1], f[2], found});
      continue;
    }
    // A new point above the face's centroid at the height of a regular tet, lowered until the tet
    // fits.
    if (points.size() - first_new < max_new) {
      const Vec3 n = (b - a).cross(c - a);
      const double len = n.norm();
      const double edge = ((b - a).norm() + (c - b).norm() + (a - c).norm()) / 3.0;
      bool placed = false;
      if (len > 0.0) {
        const Vec3 centroid = (a + b + c) / 3.0;
        const auto id = static_cast<std::int32_t>(points.size());
        for (double scale : {1.0, 0.7, 0.5, 0.35, 0.25, 0.15}) {
          points.push_back(centroid + (n / len) * (std::sqrt(2.0 / 3.0) * edge * scale));
          const Tet t{f[0], f[1], f[2], id};
          if (mean_ratio(a, b, c, points.back()) > found_q && fits(points, front, base, t)) {
            commit(base, t);
            ++added;
            placed = true;
            break;
          }
          points.pop_back();
        }
      }
      if (placed) continue;
    }
    if (found >= 0) {
      commit(base, {f[0], f[1], f[2], found});
      continue;
    }
    failed[base] = 1;
  }
  if (steiner != nullptr) *steiner += added;
  return true;
}

KernelRepairStats repair_by_kernels(std::vector<Vec3>& points, std::vector<Tet>& tets,
                                    std::int32_t first_interior, int max_growth) {
  KernelRepairStats stats;
  auto interior = [&](std::int32_t v) { return v >= first_interior; };
  for (int round = 0; round < kRounds; ++round) {
    std::vector<char> bad(tets.size(), 0);
    tbb::parallel_for(size_t{0}, tets.size(), [&](size_t t) { bad[t] = !positive(points, tets[t]); });
    std::vector<std::int32_t> bad_tets;
    for (size_t t = 0; t < tets.size(); ++t)
      if (bad[t]) bad_tets.push_back(static_cast<std::int32_t>(t));
    stats.left = static_cast<std::int64_t>(bad_tets.size());
    if (bad_tets.empty()) break;
    const Incidence inc(points.size(), tets);
    bool progress = false;

    // Moves: each interior vertex of a bad tet to the kernel of its star.
    for (std::int32_t t : bad_tets) {
      if (positive(points, tets[static_cast<size_t>(t)])) continue;
      for (std::int32_t v : tets[static_cast<size_t>(t)]) {
        if (!interior(v)) continue;
        std::vector<Tri> link;
        bool all_positive = true;
        inc.each(v, [&](std::int32_t s) {
          const Tet& st = tets[static_cast<size_t>(s)];
          all_positive = all_positive && positive(points, st);
          for (int k = 0; k < 4; ++k)
            if (st[static_cast<size_t>(k)] == v) link.push_back(face_towards(st, k));
        });
        if (all_positive) continue;
        Vec3 at;
        if (!kernel_centre(points, link, &at)) continue;
        const Vec3 old = points[static_cast<size_t>(v)];
        points[static_cast<size_t>(v)] = at;
        bool ok = true;
        inc.each(v, [&](std::int32_t s) { ok = ok && positive(points, tets[static_cast<size_t>(s)]); });
        if (ok) {
          ++stats.moved;
          progress = true;
        } else {
          points[static_cast<size_t>(v)] = old;
        }
      }
    }

    // Fans: the stars of the interior vertices of a tet still not positive, grown by the interior
    // vertices of their boundary, from one point of the kernel of that boundary.
    std::vector<char> dead(tets.size(), 0);
    std::vector<Tet> added;
    for (std::int32_t t : bad_tets) {
      if (dead[static_cast<size_t>(t)] || positive(points, tets[static_cast<size_t>(t)])) continue;
      std::vector<std::int32_t> removed;
      for (std::int32_t v : tets[static_cast<size_t>(t)])
        if (interior(v)) removed.push_back(v);
      for (int growth = 0; growth <= max_growth && !removed.empty(); ++growth) {
        std::sort(removed.begin(), removed.end());
        removed.erase(std::unique(removed.begin(), removed.end()), removed.end());
        auto is_removed = [&](std::int32_t v) {
          return std::binary_search(removed.begin(), removed.end(), v);
        };
        std::vector<std::int32_t> region;
        for (std::int32_t v : removed) inc.each(v, [&](std::int32_t s) { region.push_back(s); });
        std::sort(region.begin(), region.end());
        region.erase(std::unique(region.begin(), region.end()), region.end());
        bool taken = false;
        for (std::int32_t s : region) taken = taken || dead[static_cast<size_t>(s)];
        if (taken) break;
        // The boundary: faces without a removed vertex that occur once in the region.
        std::vector<std::pair<Tri, Tri>> faces;  // (sorted key, oriented face)
        for (std::int32_t s : region) {
          const Tet& st = tets[static_cast<size_t>(s)];
          for (int k = 0; k < 4; ++k) {
            const Tri f = face_towards(st, k);
            if (is_removed(f[0]) || is_removed(f[1]) || is_removed(f[2])) continue;
            Tri key = f;
            std::sort(key.begin(), key.end());
            faces.push_back({key, f});
          }
        }
        std::sort(faces.begin(), faces.end());
        std::vector<Tri> boundary;
        for (size_t i = 0; i < faces.size();) {
          size_t j = i;
          while (j < faces.size() && faces[j].first == faces[i].first) ++j;
          if (j - i == 1) boundary.push_back(faces[i].second);
          i = j;
        }
        if (boundary.size() > kMaxCavityFaces) break;
        std::vector<Tet> fill;
        bool filled = false;
        if (boundary.size() <= kMaxRegionFaces &&
            fill_region(points, boundary, removed.front(), &fill, &stats.peeled)) {
          ++stats.refanned;
          filled = true;
        } else if (fill_cavity(points, boundary, &fill, &stats.steiner)) {
          ++stats.filled;
          filled = true;
        }
        if (filled) {
          for (std::int32_t s2 : region) dead[static_cast<size_t>(s2)] = 1;
          added.insert(added.end(), fill.begin(), fill.end());
          progress = true;
          break;
        }
        // Grow by the interior vertices of the boundary.
        const size_t before = removed.size();
        for (const Tri& f : boundary)
          for (std::int32_t v : f)
            if (interior(v)) removed.push_back(v);
        if (removed.size() == before) break;
      }
    }
    if (!added.empty()) {
      size_t kept = 0;
      for (size_t t = 0; t < tets.size(); ++t)
        if (!dead[t]) tets[kept++] = tets[t];
      tets.resize(kept);
      tets.insert(tets.end(), added.begin(), added.end());
    }
    if (!progress) break;
  }
  std::int64_t left = 0;
  for (const Tet& t : tets) left += positive(points, t) ? 0 : 1;
  // Interior points no tet uses any more: removed, the ids above them shifted down.
  std::vector<char> used(points.size(), 0);
  for (const Tet& t : tets)
    for (std::int32_t v : t) used[static_cast<size_t>(v)] = 1;
  std::vector<std::int32_t> new_id(points.size(), -1);
  std::int32_t next = 0;
  for (size_t v = 0; v < points.size(); ++v) {
    if (static_cast<std::int32_t>(v) < first_interior || used[v]) {
      new_id[v] = next;
      points[static_cast<size_t>(next)] = points[v];
      ++next;
    } else {
      ++stats.removed;
    }
  }
  points.resize(static_cast<size_t>(next));
  if (stats.removed > 0)
    for (Tet& t : tets)
      for (std::int32_t& v : t) v = new_id[static_cast<size_t>(v)];
  return stats;
}

}  // namespace octomesh
