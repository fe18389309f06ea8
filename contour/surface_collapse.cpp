#include "contour/surface_collapse.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <queue>

#include "contour/surface_error.h"
#include "quality/self_intersection.h"

namespace octomesh {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr float kInfF = std::numeric_limits<float>::infinity();
// A face may turn by at most this much in one collapse (cosine, about 70 degrees).
constexpr double kMaxTurnCos = 0.34;
// 4 sqrt(3) area / sum of squared edge lengths: 1 for an equilateral triangle.
constexpr double kMinShape = 0.1;
// Refit: distances are measured up to this many tolerances (a split must bring its face's
// centroids within the tolerance or closer than the face's).
constexpr double kRefitReach = 4.0;
// Cell of the spatial grid of faces (voxels).
constexpr double kGridCell = 4.0;

using Tri = std::array<std::int32_t, 3>;

// The field minus iso, -infinity beyond half a voxel past the grid.
class Signed {
 public:
  Signed(const GridField& f, double iso) : f_(f), iso_(iso) {
    for (int a = 0; a < 3; ++a)
      hi_[a] = static_cast<double>(f.geometry().dims[static_cast<std::size_t>(a)]) - 0.5;
  }
  bool on_grid(const Vec3& p) const {
    for (int a = 0; a < 3; ++a)
      if (!(p[a] >= -0.5 && p[a] <= hi_[a])) return false;
    return true;
  }
  double operator()(const Vec3& p) const { return on_grid(p) ? f_.value(p) - iso_ : -kInf; }
  Vec3 gradient(const Vec3& p) const { return f_.gradient(p); }

 private:
  const GridField& f_;
  double iso_;
  Vec3 hi_;
};

// An upper bound of the distance from p to the isosurface: the distance to the first crossing on
// the line through p along grad f (either way, the far end of a bisected bracket); +infinity when
// that line does not cross within `limit`.
double line_distance(const Signed& g, const Vec3& p, double limit) {
  const double v = g(p);
  if (v == 0.0) return 0.0;
  const bool in = v >= 0.0;
  Vec3 dirs[6];
  int n = 0;
  const Vec3 grad = g.on_grid(p) ? g.gradient(p) : Vec3::Zero();
  const double s = grad.norm();
  // Far by the first-order estimate: not worth marching (a refusal is always safe).
  if (std::fabs(v) > 2.0 * limit * s) return kInf;
  if (s > 0.0 && std::isfinite(s)) {
    dirs[n++] = (in ? -1.0 : 1.0) * grad / s;  // towards the surface first
    dirs[n++] = -dirs[0];
  } else {
    for (int a = 0; a < 3; ++a) {
      dirs[n] = Vec3::Zero();
      dirs[n++][a] = 1.0;
      dirs[n] = Vec3::Zero();
      dirs[n++][a] = -1.0;
    }
  }
  const double step = std::min(0.125, 0.25 * limit);
  double best = kInf;
  auto march = [&](const Vec3& dir) {
    double lo = 0.0;
    // Finer first steps: an other-sign region near p may be thinner than a step.
    for (double t = step / 8; t <= std::min(limit, best) + 1e-12; t += t < step ? t : step) {
      if ((g(p + t * dir) >= 0.0) != in) {
        double hi = t;
        for (int k = 0; k < 8; ++k) {
          const double mid = 0.5 * (lo + hi);
          ((g(p + mid * dir) >= 0.0) == in ? lo : hi) = mid;
        }
        best = std::min(best, hi);
        return;
      }
      lo = t;
    }
  };
  for (int d = 0; d < n; ++d) march(dirs[d]);
  if (best > limit) {
    // The gradient of the trilinear interpolant can point away from a surface that is near (at
    // voxel faces, in saddles): the corners of p's voxel (a corner of the other sign bounds the
    // distance too), then the 26 lattice directions.
    const Vec3 base(std::floor(p.x()), std::floor(p.y()), std::floor(p.z()));
    for (int c = 0; c < 8; ++c) {
      const Vec3 q = base + Vec3(c & 1, c >> 1 & 1, c >> 2 & 1);
      const double d = (q - p).norm();
      if (d < best && (g(q) >= 0.0) != in) best = d;
    }
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0 && dz == 0) continue;
          march(Vec3(dx, dy, dz).normalized());
        }
  }
  return best <= limit ? best : kInf;
}

// True when line_distance(g, p, tol) <= tol, decided by the two ends of the gradient line's
// segments of length tol first (the other sign at an end: a crossing within tol on that segment,
// by continuity), so that most samples near the surface cost one value and one gradient; the
// full search only when neither end is across.
bool within_tolerance(const Signed& g, const Vec3& p, double tol) {
  const double v = g(p);
  if (v == 0.0) return true;
  if (!g.on_grid(p)) return false;  // p itself counts as outside and far: as line_distance
  const Vec3 grad = g.gradient(p);
  const double s = grad.norm();
  if (std::fabs(v) > 2.0 * tol * s) return false;  // line_distance's first-order refusal
  if (s > 0.0 && std::isfinite(s)) {
    const bool in = v >= 0.0;
    const Vec3 u = (in ? -tol : tol) / s * grad;  // towards the surface first
    if ((g(p + u) >= 0.0) != in || (g(p - u) >= 0.0) != in) return true;
  }
  return line_distance(g, p, tol) <= tol;
}

// p moved onto the isosurface by Newton steps along the gradient, at most `reach` from p; p itself
// when the steps do not get closer.
Vec3 project(const Signed& g, const Vec3& p, double reach) {
  Vec3 x = p;
  double gap = g(x);
  if (!std::isfinite(gap)) return p;
  for (int step = 0; step < 8 && gap != 0.0; ++step) {
    const Vec3 grad = g.gradient(x);
    const double g2 = grad.squaredNorm();
    if (!(g2 > 0.0)) break;
    Vec3 q = x - (gap / g2) * grad;
    if ((q - p).norm() > reach) break;
    const double next = g(q);
    if (!(std::fabs(next) < std::fabs(gap))) break;
    x = q;
    gap = next;
  }
  return x;
}

// Garland-Heckbert quadric: sum of w (n . x + d)^2 as a symmetric 4x4 matrix (10 entries).
struct Quadric {
  double a[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};  // xx xy xz xd yy yz yd zz zd dd
  void add_plane(const Vec3& n, double d, double w) {
    a[0] += w * n.x() * n.x();
    a[1] += w * n.x() * n.y();
    a[2] += w * n.x() * n.z();
    a[3] += w * n.x() * d;
    a[4] += w * n.y() * n.y();
    a[5] += w * n.y() * n.z();
    a[6] += w * n.y() * d;
    a[7] += w * n.z() * n.z();
    a[8] += w * n.z() * d;
    a[9] += w * d * d;
  }
  void add(const Quadric& q) {
    for (int i = 0; i < 10; ++i) a[i] += q.a[i];
  }
  double eval(const Vec3& x) const {
    const double X = x.x(), Y = x.y(), Z = x.z();
    return a[0] * X * X + 2 * a[1] * X * Y + 2 * a[2] * X * Z + 2 * a[3] * X + a[4] * Y * Y +
           2 * a[5] * Y * Z + 2 * a[6] * Y + a[7] * Z * Z + 2 * a[8] * Z + a[9];
  }
  bool minimiser(Vec3* x) const {
    Eigen::Matrix3d m;
    m << a[0], a[1], a[2], a[1], a[4], a[5], a[2], a[5], a[7];
    const Eigen::Vector3d b(-a[3], -a[6], -a[8]);
    const double scale = m.cwiseAbs().maxCoeff();
    if (!(scale > 0.0) || std::fabs(m.determinant()) < 1e-6 * scale * scale * scale) return false;
    *x = m.ldlt().solve(b);
    return x->allFinite();
  }
};

double shape(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double l = (b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm();
  if (!(l > 0.0)) return 0.0;
  return 2.0 * std::sqrt(3.0) * (b - a).cross(c - a).norm() / l;
}

// ---- the surface being simplified -------------------------------------------------------------

// A face's bounding box in floats, rounded outwards (so it contains the face); lo > hi: a dead
// face. Kept per face so the grid's scan rejects far faces without reading their corners.
struct Box {
  float lo[3] = {1.0f, 1.0f, 1.0f}, hi[3] = {0.0f, 0.0f, 0.0f};
  bool dead() const { return lo[0] > hi[0]; }
  // True when the box is apart from [a, b] (doubles) along some axis.
  bool apart(const Vec3& a, const Vec3& b) const {
    for (int k = 0; k < 3; ++k)
      if (static_cast<double>(lo[k]) > b[k] || static_cast<double>(hi[k]) < a[k]) return true;
    return false;
  }
};

struct Candidate {
  double cost;
  std::int32_t u, v;
  std::uint32_t stamp_u, stamp_v;
  bool operator<(const Candidate& o) const { return cost > o.cost; }  // min-heap
};

class Collapser {
 public:
  Collapser(const GridField& field, double iso, const CollapseOptions& options,
            std::vector<Vec3>& points, std::vector<Tri>& tris, CollapseStats& stats)
      : field_(field), iso_(iso), g_(field, iso), options_(options), x_(points), tris_(tris), stats_(stats) {
    const std::size_t nv = x_.size();
    faces_of_.assign(nv, {});
    for (std::size_t f = 0; f < tris_.size(); ++f)
      for (std::int32_t v : tris_[f]) faces_of_[static_cast<size_t>(v)].push_back(static_cast<std::int32_t>(f));
    face_alive_.assign(tris_.size(), 1);
    vertex_alive_.assign(nv, 1);
    stamp_.assign(nv, 0);
    quadric_.assign(nv, Quadric());
    for (const Tri& t : tris_) {
      const Vec3& a = x_[static_cast<size_t>(t[0])];
      const Vec3 n = (x_[static_cast<size_t>(t[1])] - a).cross(x_[static_cast<size_t>(t[2])] - a);
      const double area2 = n.norm();
      if (!(area2 > 0.0)) continue;
      const Vec3 u = n / area2;
      for (std::int32_t v : t) quadric_[static_cast<size_t>(v)].add_plane(u, -u.dot(a), 0.5 * area2);
    }
    // Spatial grid of faces.
    const Index3 dims = field.geometry().dims;
    for (int a = 0; a < 3; ++a)
      cells_[a] = static_cast<std::int64_t>(std::ceil((static_cast<double>(dims[static_cast<size_t>(a)]) + 2.0) / kGridCell)) + 1;
    grid_.assign(static_cast<size_t>(cells_[0] * cells_[1] * cells_[2]), {});
    in_cells_.assign(tris_.size(), {-1, -1, -1, -1, -1, -1});
    box_.assign(tris_.size(), Box());
    for (std::size_t f = 0; f < tris_.size(); ++f) insert_face(static_cast<std::int32_t>(f));
    seen_.assign(tris_.size(), 0);
  }

  // Vertices beyond the tolerance are moved onto the isosurface (or part of the way, within the
  // tolerance) where no face's centroid gets further than the tolerance and than before, and
  // faces whose centroid lies beyond it are split at an edge (its middle moved onto the
  // isosurface), where the same shape and intersection tests allow; a few passes.
  void refit() {
    const double tol = options_.tolerance;
    for (std::size_t u = 0; u < x_.size(); ++u) {
      if (within_tolerance(g_, x_[u], tol)) continue;
      Vec3 x = project(g_, x_[u], 1.0);
      if (!within_tolerance(g_, x, tol) &&
          !(nearest_isosurface_point(field_, iso_, x_[u], &x) && within_tolerance(g_, x, tol)))
        continue;
      // All the way onto the surface, or (when that turns or crosses faces) part of the way, as
      // long as the point is within the tolerance.
      const Vec3 from = x_[u];
      for (const double t : {1.0, 0.75, 0.5, 0.3}) {
        const Vec3 y = from + t * (x - from);
        if (t < 1.0 && !within_tolerance(g_, y, tol)) break;
        if (!centroids_no_further(static_cast<std::int32_t>(u), y)) continue;
        if (move_vertex(static_cast<std::int32_t>(u), y)) {
          ++stats_.refitted_vertices;
          break;
        }
      }
    }
    for (int pass = 0; pass < 8; ++pass) {
      std::int64_t split = 0;
      const std::size_t faces = tris_.size();
      for (std::size_t f = 0; f < faces; ++f) {
        if (!face_alive_[f]) continue;
        const Tri& t = tris_[f];
        const Vec3 c = (x_[static_cast<size_t>(t[0])] + x_[static_cast<size_t>(t[1])] +
                        x_[static_cast<size_t>(t[2])]) / 3.0;
        if (within_tolerance(g_, c, tol)) continue;
        if (split_face(static_cast<std::int32_t>(f))) ++split;
      }
      stats_.split_faces += split;
      if (split == 0) break;
    }
  }

  // The smaller of the two upper bounds of the distance to the isosurface (the lines of
  // line_distance up to kRefitReach tolerances, and surface_error's search).
  double distance(const Vec3& p) const {
    const double d = line_distance(g_, p, kRefitReach * options_.tolerance);
    return d <= options_.tolerance ? d : std::min(d, distance_to_isosurface(field_, iso_, p));
  }

  // True when moving vertex u to y leaves each of its faces' centroids within the tolerance or
  // nearer the isosurface than the furthest of u and those centroids was before: a refit never
  // makes the worst of the samples it changes worse.
  bool centroids_no_further(std::int32_t u, const Vec3& y) const {
    const double tol = options_.tolerance;
    double worst_before = distance(x_[static_cast<size_t>(u)]);
    std::vector<Vec3> after;
    for (const std::int32_t k : faces_of_[static_cast<size_t>(u)]) {
      Vec3 b = Vec3::Zero(), a = Vec3::Zero();
      for (const std::int32_t w : tris_[static_cast<size_t>(k)]) {
        b += x_[static_cast<size_t>(w)];
        a += w == u ? y : x_[static_cast<size_t>(w)];
      }
      worst_before = std::max(worst_before, distance(b / 3.0));
      after.push_back(a / 3.0);
    }
    for (const Vec3& c : after) {
      const double d = distance(c);
      if (!(d <= tol) && !(d < worst_before)) return false;
    }
    return true;
  }

  // Vertices of faces that intersect another face are moved (onto the isosurface near the mean
  // of their neighbours, or to that mean) where the point and its faces' centroids stay within
  // the tolerance and the moved faces intersect nothing (no turn limit: the faces being mended
  // are folded).
  void untangle(const std::vector<std::pair<int, int>>& pairs) {
    const double tol = options_.tolerance;
    for (const auto& [f, g] : pairs)
      for (const int h : {f, g})
        for (const std::int32_t u : tris_[static_cast<size_t>(h)]) {
          neighbours(u, nu_);
          if (nu_.empty()) continue;
          Vec3 mean = Vec3::Zero();
          for (const std::int32_t w : nu_) mean += x_[static_cast<size_t>(w)];
          mean /= static_cast<double>(nu_.size());
          for (const Vec3& y : {project(g_, mean, 1.0), mean}) {
            if (!within_tolerance(g_, y, tol)) continue;
            bool within = true;
            for (const std::int32_t k : faces_of_[static_cast<size_t>(u)]) {
              Vec3 c = Vec3::Zero();
              for (const std::int32_t w : tris_[static_cast<size_t>(k)])
                c += w == u ? y : x_[static_cast<size_t>(w)];
              within = within && within_tolerance(g_, c / 3.0, tol);
            }
            if (within && move_vertex(u, y, false)) {
              ++stats_.untangled_vertices;
              break;
            }
          }
        }
  }

  std::vector<std::pair<int, int>> intersecting_pairs() const {
    Mesh m;
    m.points = x_;
    for (std::size_t f = 0; f < tris_.size(); ++f)
      m.tris.cells.push_back(face_alive_[f] ? tris_[f] : Tri{0, 0, 0});
    return find_self_intersections(m, std::size_t{1} << 20).examples;
  }

  void run() {
    // Faces that intersect another one (left by the surface's construction): their vertices are
    // moved where that mends them, and the edges of those still intersecting are tried first,
    // since a collapse replaces the faces at the edge by ones that intersect nothing.
    {
      const auto pairs = intersecting_pairs();
      stats_.intersecting_pairs = static_cast<std::int64_t>(pairs.size());
      if (!pairs.empty()) untangle(pairs);
    }
    refit();
    {
      const auto pairs = intersecting_pairs();
      for (const auto& [f, g] : pairs)
        for (const int h : {f, g}) {
          const Tri& t = tris_[static_cast<size_t>(h)];
          for (int k = 0; k < 3; ++k) {
            const std::int32_t a = t[static_cast<size_t>(k)], b = t[static_cast<size_t>((k + 1) % 3)];
            push(std::min(a, b), std::max(a, b), true);
          }
        }
    }
    for (std::size_t f = 0; f < tris_.size(); ++f) {
      const Tri& t = tris_[f];
      for (int k = 0; k < 3; ++k) {
        const std::int32_t a = t[static_cast<size_t>(k)], b = t[static_cast<size_t>((k + 1) % 3)];
        if (a < b) push(a, b);
      }
    }
    while (!heap_.empty()) {
      const Candidate c = heap_.top();
      heap_.pop();
      if (!vertex_alive_[static_cast<size_t>(c.u)] || !vertex_alive_[static_cast<size_t>(c.v)])
        continue;
      if (stamp_[static_cast<size_t>(c.u)] != c.stamp_u || stamp_[static_cast<size_t>(c.v)] != c.stamp_v)
        continue;
      try_collapse(c.u, c.v);
    }
    compact();
  }

 private:
  Vec3 cell_of(const Vec3& p) const {
    return ((p + Vec3::Constant(1.0)) / kGridCell).cwiseMax(Vec3::Zero());
  }
  template <typename F>
  void for_cells(const Vec3& lo, const Vec3& hi, F&& f) {
    const Vec3 a = cell_of(lo), b = cell_of(hi);
    std::int64_t i0[3], i1[3];
    for (int k = 0; k < 3; ++k) {
      i0[k] = std::min<std::int64_t>(static_cast<std::int64_t>(a[k]), cells_[k] - 1);
      i1[k] = std::min<std::int64_t>(static_cast<std::int64_t>(b[k]), cells_[k] - 1);
    }
    for (std::int64_t z = i0[2]; z <= i1[2]; ++z)
      for (std::int64_t y = i0[1]; y <= i1[1]; ++y)
        for (std::int64_t x = i0[0]; x <= i1[0]; ++x)
          f(static_cast<size_t>(x + cells_[0] * (y + cells_[1] * z)));
  }
  void cell_range(const Vec3& lo, const Vec3& hi, std::array<std::int32_t, 6>& r) const {
    const Vec3 a = cell_of(lo), b = cell_of(hi);
    for (int k = 0; k < 3; ++k) {
      r[static_cast<size_t>(k)] = static_cast<std::int32_t>(
          std::min<std::int64_t>(static_cast<std::int64_t>(a[k]), cells_[k] - 1));
      r[static_cast<size_t>(k + 3)] = static_cast<std::int32_t>(
          std::min<std::int64_t>(static_cast<std::int64_t>(b[k]), cells_[k] - 1));
    }
  }
  // Adds face f to the grid cells its box overlaps that do not list it yet (the cells it was
  // added to form one box, kept per face; entries of dead faces are dropped when scanned).
  void insert_face(std::int32_t f) {
    const Tri& t = tris_[static_cast<size_t>(f)];
    Vec3 lo = x_[static_cast<size_t>(t[0])], hi = lo;
    for (int k = 1; k < 3; ++k) {
      lo = lo.cwiseMin(x_[static_cast<size_t>(t[static_cast<size_t>(k)])]);
      hi = hi.cwiseMax(x_[static_cast<size_t>(t[static_cast<size_t>(k)])]);
    }
    Box& box = box_[static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k) {
      box.lo[k] = static_cast<float>(lo[k]);
      if (static_cast<double>(box.lo[k]) > lo[k]) box.lo[k] = std::nextafter(box.lo[k], -kInfF);
      box.hi[k] = static_cast<float>(hi[k]);
      if (static_cast<double>(box.hi[k]) < hi[k]) box.hi[k] = std::nextafter(box.hi[k], kInfF);
    }
    std::array<std::int32_t, 6> r;
    cell_range(lo, hi, r);
    std::array<std::int32_t, 6>& old = in_cells_[static_cast<size_t>(f)];
    const bool fresh = old[0] < 0;
    for (std::int32_t z = r[2]; z <= r[5]; ++z)
      for (std::int32_t y = r[1]; y <= r[4]; ++y)
        for (std::int32_t x = r[0]; x <= r[3]; ++x) {
          if (!fresh && x >= old[0] && x <= old[3] && y >= old[1] && y <= old[4] && z >= old[2] &&
              z <= old[5])
            continue;
          grid_[static_cast<size_t>(x + cells_[0] * (y + cells_[1] * std::int64_t{z}))].push_back(f);
        }
    if (fresh) {
      old = r;
    } else {
      for (int k = 0; k < 3; ++k) {
        old[static_cast<size_t>(k)] = std::min(old[static_cast<size_t>(k)], r[static_cast<size_t>(k)]);
        old[static_cast<size_t>(k + 3)] =
            std::max(old[static_cast<size_t>(k + 3)], r[static_cast<size_t>(k + 3)]);
      }
    }
  }

  // Moves vertex u to x when its faces pass the shape (the turn limit only when check_turn) and
  // intersection tests.
  bool move_vertex(std::int32_t u, const Vec3& x, bool check_turn = true) {
    changed_ = faces_of_[static_cast<size_t>(u)];
    auto corner = [&](std::int32_t w) -> Vec3 { return w == u ? x : x_[static_cast<size_t>(w)]; };
    ++visit_;
    new_faces_.clear();
    for (std::int32_t f : changed_) {
      const Tri& t = tris_[static_cast<size_t>(f)];
      const Vec3 p0 = x_[static_cast<size_t>(t[0])], p1 = x_[static_cast<size_t>(t[1])],
                 p2 = x_[static_cast<size_t>(t[2])];
      NewFace nf;
      for (int k = 0; k < 3; ++k) {
        nf.id[static_cast<size_t>(k)] = t[static_cast<size_t>(k)];
        nf.c[k] = corner(t[static_cast<size_t>(k)]);
      }
      if (check_turn ? !acceptable_shape(p0, p1, p2, nf.c[0], nf.c[1], nf.c[2])
                     : shape(nf.c[0], nf.c[1], nf.c[2]) < std::min(kMinShape, shape(p0, p1, p2)))
        return false;
      seen_[static_cast<size_t>(f)] = visit_;
      new_faces_.push_back(nf);
    }
    if (new_faces_.empty()) return false;
    const Vec3 old = x_[static_cast<size_t>(u)];
    x_[static_cast<size_t>(u)] = x;  // the candidate, for the exact test
    if (crosses_nearby()) {
      x_[static_cast<size_t>(u)] = old;
      return false;
    }
    for (std::int32_t f : changed_) insert_face(f);
    return true;
  }

  static bool acceptable_shape(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& c0,
                               const Vec3& c1, const Vec3& c2) {
    const Vec3 n_old = (p1 - p0).cross(p2 - p0), n_new = (c1 - c0).cross(c2 - c0);
    const double lo = n_old.norm(), ln = n_new.norm();
    if (!(ln > 0.0) || n_old.dot(n_new) < kMaxTurnCos * lo * ln) return false;
    const double s_new = shape(c0, c1, c2);
    return !(s_new < kMinShape && s_new < shape(p0, p1, p2));
  }

  // Splits face f at one of its edges (split_edge): the longest edge first, then the others.
  bool split_face(std::int32_t f) {
    const Tri t = tris_[static_cast<size_t>(f)];
    std::array<std::pair<double, int>, 3> order;
    for (int i = 0; i < 3; ++i)
      order[static_cast<size_t>(i)] = {
          -(x_[static_cast<size_t>(t[static_cast<size_t>((i + 1) % 3)])] -
            x_[static_cast<size_t>(t[static_cast<size_t>(i)])]).norm(), i};
    std::sort(order.begin(), order.end());
    const double d = line_distance(
        g_,
        (x_[static_cast<size_t>(t[0])] + x_[static_cast<size_t>(t[1])] +
         x_[static_cast<size_t>(t[2])]) / 3.0,
        kRefitReach * options_.tolerance);
    for (const auto& e : order)
      if (split_edge(f, e.second, d)) return true;
    return false;
  }

  // Splits edge k (from corner k to k + 1) of face f and the face across it at the edge's middle
  // moved onto the isosurface, when the four faces pass the turn and intersection tests and each
  // face's two halves have their centroids within the tolerance or closer than 0.9 times their
  // parent's distance (f_distance for f; distances measured up to kRefitReach tolerances).
  bool split_edge(std::int32_t f, int k, double f_distance) {
    const Tri t = tris_[static_cast<size_t>(f)];
    const double longest = (x_[static_cast<size_t>(t[static_cast<size_t>((k + 1) % 3)])] -
                            x_[static_cast<size_t>(t[static_cast<size_t>(k)])]).norm();
    const std::int32_t a = t[static_cast<size_t>(k)], b = t[static_cast<size_t>((k + 1) % 3)],
                       c = t[static_cast<size_t>((k + 2) % 3)];
    std::int32_t g = -1, d = -1;
    for (std::int32_t h : faces_of_[static_cast<size_t>(a)]) {
      if (h == f) continue;
      const Tri& o = tris_[static_cast<size_t>(h)];
      for (int i = 0; i < 3; ++i)
        if (o[static_cast<size_t>(i)] == b && o[static_cast<size_t>((i + 1) % 3)] == a) {
          g = h;
          d = o[static_cast<size_t>((i + 2) % 3)];
        }
    }
    if (g < 0) return false;
    const Vec3 pa = x_[static_cast<size_t>(a)], pb = x_[static_cast<size_t>(b)],
               pc = x_[static_cast<size_t>(c)], pd = x_[static_cast<size_t>(d)];
    const double tol = options_.tolerance;
    // The face across the edge: its halves as for f, against its own distance (so a face within
    // the tolerance stays within it, and one beyond it gets no further).
    const double g_distance = line_distance(g_, (pa + pb + pd) / 3.0, kRefitReach * tol);
    Vec3 m = project(g_, 0.5 * (pa + pb), 0.5 * longest);
    if (!within_tolerance(g_, m, tol) &&
        !(nearest_isosurface_point(field_, iso_, 0.5 * (pa + pb), &m) &&
          (m - 0.5 * (pa + pb)).norm() <= 0.5 * longest && within_tolerance(g_, m, tol)))
      return false;
    const std::int32_t mid = static_cast<std::int32_t>(x_.size());
    const Tri nt[4] = {{a, mid, c}, {mid, b, c}, {b, mid, d}, {mid, a, d}};
    const Vec3 parent_f = (pb - pa).cross(pc - pa), parent_g = (pa - pb).cross(pd - pb);
    ++visit_;
    seen_[static_cast<size_t>(f)] = visit_;
    seen_[static_cast<size_t>(g)] = visit_;
    new_faces_.clear();
    for (int i = 0; i < 4; ++i) {
      NewFace nf;
      nf.id = nt[i];
      for (int j = 0; j < 3; ++j) {
        const std::int32_t w = nt[i][static_cast<size_t>(j)];
        nf.c[j] = w == mid ? m : x_[static_cast<size_t>(w)];
      }
      const Vec3 n = (nf.c[1] - nf.c[0]).cross(nf.c[2] - nf.c[0]);
      const Vec3& parent = i < 2 ? parent_f : parent_g;
      if (!(n.norm() > 0.0) || n.dot(parent) < kMaxTurnCos * n.norm() * parent.norm()) return false;
      const double dc =
          line_distance(g_, (nf.c[0] + nf.c[1] + nf.c[2]) / 3.0, kRefitReach * tol);
      if (!(dc <= tol) && !(dc < 0.9 * (i >= 2 ? g_distance : f_distance))) return false;
      new_faces_.push_back(nf);
    }
    x_.push_back(m);  // the candidate, for the exact test
    if (crosses_nearby()) {
      x_.pop_back();
      return false;
    }
    // Apply.
    vertex_alive_.push_back(1);
    stamp_.push_back(0);
    Quadric q;
    for (const Vec3* n : {&parent_f, &parent_g}) {
      const double l = n->norm();
      const Vec3 unit = *n / l;
      q.add_plane(unit, -unit.dot(m), 0.5 * l);
    }
    quadric_.push_back(q);
    const std::int32_t f2 = static_cast<std::int32_t>(tris_.size()), g2 = f2 + 1;
    tris_[static_cast<size_t>(f)] = nt[0];
    tris_.push_back(nt[1]);
    tris_[static_cast<size_t>(g)] = nt[2];
    tris_.push_back(nt[3]);
    for (int i = 0; i < 2; ++i) {
      face_alive_.push_back(1);
      seen_.push_back(0);
      in_cells_.push_back({-1, -1, -1, -1, -1, -1});
      box_.push_back(Box());
    }
    // Face lists: b loses f (now f2), a loses g (now g2); c gains f2, d gains g2.
    for (std::int32_t& h : faces_of_[static_cast<size_t>(b)])
      if (h == f) h = f2;
    for (std::int32_t& h : faces_of_[static_cast<size_t>(a)])
      if (h == g) h = g2;
    faces_of_[static_cast<size_t>(c)].push_back(f2);
    faces_of_[static_cast<size_t>(d)].push_back(g2);
    faces_of_.push_back({f, f2, g, g2});
    for (std::int32_t h : {f, f2, g, g2}) insert_face(h);
    return true;
  }

  struct NewFace {
    std::array<std::int32_t, 3> id;
    Vec3 c[3];
  };
  // True when a face of new_faces_ intersects a live face not marked in seen_ with visit_ or
  // another face of new_faces_, by the exact test of quality/self_intersection.h (what two faces
  // share by vertex index decides what counts). The ids of new_faces_ refer to x_, which the
  // caller has set to the candidate positions (nf.c are the same points).
  bool crosses_nearby() {
    Vec3 lo_all = new_faces_[0].c[0], hi_all = lo_all;
    for (const NewFace& nf : new_faces_)
      for (const Vec3& c : nf.c) {
        lo_all = lo_all.cwiseMin(c);
        hi_all = hi_all.cwiseMax(c);
      }
    for (size_t i = 0; i < new_faces_.size(); ++i)
      for (size_t j = i + 1; j < new_faces_.size(); ++j)
        if (triangles_intersect(x_, new_faces_[i].id, new_faces_[j].id)) return true;
    bool hit = false;
    for_cells(lo_all, hi_all, [&](size_t cell) {
      auto& list = grid_[cell];
      for (size_t e = 0; e < list.size() && !hit;) {
        const std::int32_t h = list[e];
        const Box& box = box_[static_cast<size_t>(h)];
        if (box.dead()) {
          list[e] = list.back();
          list.pop_back();
          continue;
        }
        ++e;
        if (box.apart(lo_all, hi_all) || seen_[static_cast<size_t>(h)] == visit_) continue;
        seen_[static_cast<size_t>(h)] = visit_;
        const Tri& o = tris_[static_cast<size_t>(h)];
        for (const NewFace& nf : new_faces_) {
          const Vec3* c = nf.c;
          const Vec3 lo = c[0].cwiseMin(c[1]).cwiseMin(c[2]), hi = c[0].cwiseMax(c[1]).cwiseMax(c[2]);
          if (box.apart(lo, hi)) continue;
          if (triangles_intersect(x_, nf.id, o)) {
            hit = true;
            break;
          }
        }
      }
    });
    return hit;
  }

  // Queues the edge uv at its quadric cost, or before every other edge when `first`.
  void push(std::int32_t u, std::int32_t v, bool first = false) {
    Quadric q = quadric_[static_cast<size_t>(u)];
    q.add(quadric_[static_cast<size_t>(v)]);
    const Vec3 x = place(u, v, q);
    heap_.push({first ? -1.0 : std::max(q.eval(x), 0.0), u, v, stamp_[static_cast<size_t>(u)],
                stamp_[static_cast<size_t>(v)]});
  }

  // The merged vertex's position before the projection: the quadric minimiser when it lies near
  // the edge, otherwise the best of the edge's ends and middle.
  Vec3 place(std::int32_t u, std::int32_t v, const Quadric& q) const {
    const Vec3& a = x_[static_cast<size_t>(u)];
    const Vec3& b = x_[static_cast<size_t>(v)];
    const Vec3 mid = 0.5 * (a + b);
    Vec3 x;
    if (q.minimiser(&x) && (x - mid).norm() <= 0.5 * (b - a).norm()) return x;
    Vec3 best = mid;
    double e = q.eval(mid);
    for (const Vec3& c : {a, b}) {
      const double ec = q.eval(c);
      if (ec < e) {
        e = ec;
        best = c;
      }
    }
    return best;
  }

  void try_collapse(std::int32_t u, std::int32_t v) {
    const auto& fu = faces_of_[static_cast<size_t>(u)];
    const auto& fv = faces_of_[static_cast<size_t>(v)];
    // The two faces of the edge and their opposite vertices.
    std::int32_t shared[2], opposite[2];
    int ns = 0;
    for (std::int32_t f : fu) {
      const Tri& t = tris_[static_cast<size_t>(f)];
      if (t[0] != v && t[1] != v && t[2] != v) continue;
      if (ns == 2) {
        ++stats_.refused_topology;
        return;
      }
      shared[ns] = f;
      opposite[ns] = t[0] != u && t[0] != v ? t[0] : t[1] != u && t[1] != v ? t[1] : t[2];
      ++ns;
    }
    if (ns != 2 || opposite[0] == opposite[1]) {
      ++stats_.refused_topology;
      return;
    }
    // Degrees: the opposite vertices lose a face, the merged vertex has |fu| + |fv| - 4.
    if (faces_of_[static_cast<size_t>(opposite[0])].size() <= 3 ||
        faces_of_[static_cast<size_t>(opposite[1])].size() <= 3 || fu.size() + fv.size() < 7) {
      ++stats_.refused_topology;
      return;
    }
    // Link condition: the ends share no neighbour but the two opposite vertices.
    neighbours(u, nu_);
    neighbours(v, nv_);
    for (std::int32_t w : nu_) {
      if (w == v || w == opposite[0] || w == opposite[1]) continue;
      if (std::binary_search(nv_.begin(), nv_.end(), w)) {
        ++stats_.refused_topology;
        return;
      }
    }

    Quadric q = quadric_[static_cast<size_t>(u)];
    q.add(quadric_[static_cast<size_t>(v)]);
    const Vec3& a = x_[static_cast<size_t>(u)];
    const Vec3& b = x_[static_cast<size_t>(v)];
    const double len = (b - a).norm();
    const Vec3 x = project(g_, place(u, v, q), std::max(len, 0.5));
    const double tol = options_.tolerance;
    if (!within_tolerance(g_, x, tol)) {
      ++stats_.refused_error;
      return;
    }

    // The faces that stay, with u or v replaced by x.
    changed_.clear();
    for (int side = 0; side < 2; ++side)
      for (std::int32_t f : side == 0 ? fu : fv) {
        if (f == shared[0] || f == shared[1]) continue;
        changed_.push_back(f);
      }
    auto corner = [&](std::int32_t w) -> Vec3 {
      return w == u || w == v ? x : x_[static_cast<size_t>(w)];
    };
    for (std::int32_t f : changed_) {
      const Tri& t = tris_[static_cast<size_t>(f)];
      const Vec3 p0 = x_[static_cast<size_t>(t[0])], p1 = x_[static_cast<size_t>(t[1])],
                 p2 = x_[static_cast<size_t>(t[2])];
      const Vec3 c0 = corner(t[0]), c1 = corner(t[1]), c2 = corner(t[2]);
      const Vec3 n_old = (p1 - p0).cross(p2 - p0), n_new = (c1 - c0).cross(c2 - c0);
      const double lo = n_old.norm(), ln = n_new.norm();
      if (!(ln > 0.0) || n_old.dot(n_new) < kMaxTurnCos * lo * ln) {
        ++stats_.refused_shape;
        return;
      }
      const double s_new = shape(c0, c1, c2);
      if (s_new < kMinShape && s_new < shape(p0, p1, p2)) {
        ++stats_.refused_shape;
        return;
      }
    }
    for (std::int32_t f : changed_) {
      const Tri& t = tris_[static_cast<size_t>(f)];
      const Vec3 c0 = corner(t[0]), c1 = corner(t[1]), c2 = corner(t[2]);
      if (!within_tolerance(g_, (c0 + c1 + c2) / 3.0, tol)) {
        ++stats_.refused_error;
        return;
      }
    }
    // The midpoint of each edge from the merged vertex: the neighbours of u and v but u and v
    // (each edge once; nu_ and nv_ are sorted).
    for (const auto* list : {&nu_, &nv_})
      for (const std::int32_t w : *list) {
        if (w == u || w == v || (list == &nv_ && std::binary_search(nu_.begin(), nu_.end(), w)))
          continue;
        if (!within_tolerance(g_, 0.5 * (x + x_[static_cast<size_t>(w)]), tol)) {
          ++stats_.refused_error;
          return;
        }
      }
    // No new face may cross a face it shares no vertex with.
    ++visit_;
    for (std::int32_t f : changed_) seen_[static_cast<size_t>(f)] = visit_;
    seen_[static_cast<size_t>(shared[0])] = visit_;
    seen_[static_cast<size_t>(shared[1])] = visit_;
    new_faces_.clear();
    for (std::int32_t f : changed_) {
      NewFace nf;
      const Tri& t = tris_[static_cast<size_t>(f)];
      for (int k = 0; k < 3; ++k) {
        const std::int32_t w = t[static_cast<size_t>(k)];
        nf.id[static_cast<size_t>(k)] = w == v ? u : w;
        nf.c[k] = corner(w);
      }
      new_faces_.push_back(nf);
    }
    const Vec3 old_u = x_[static_cast<size_t>(u)];
    x_[static_cast<size_t>(u)] = x;  // the candidate, for the exact test
    if (crosses_nearby()) {
      x_[static_cast<size_t>(u)] = old_u;
      ++stats_.refused_intersection;
      return;
    }

    // Apply: v merges into u at x.
    for (int k = 0; k < 2; ++k) {
      face_alive_[static_cast<size_t>(shared[k])] = 0;
      box_[static_cast<size_t>(shared[k])] = Box();
      for (std::int32_t w : tris_[static_cast<size_t>(shared[k])])
        if (w != u && w != v) erase(faces_of_[static_cast<size_t>(w)], shared[k]);
    }
    std::vector<std::int32_t> merged;
    merged.reserve(changed_.size());
    for (std::int32_t f : changed_) {
      for (std::int32_t& w : tris_[static_cast<size_t>(f)])
        if (w == v) w = u;
      merged.push_back(f);
      insert_face(f);
    }
    faces_of_[static_cast<size_t>(u)] = std::move(merged);
    std::vector<std::int32_t>().swap(faces_of_[static_cast<size_t>(v)]);
    vertex_alive_[static_cast<size_t>(v)] = 0;
    quadric_[static_cast<size_t>(u)] = q;
    ++stamp_[static_cast<size_t>(u)];
    ++stamp_[static_cast<size_t>(v)];
    ++stats_.collapses;
    // The edges at u changed cost; the others are re-checked when they come up.
    neighbours(u, nu_);
    for (std::int32_t w : nu_) push(std::min(u, w), std::max(u, w));
  }

  static void erase(std::vector<std::int32_t>& list, std::int32_t f) {
    const auto it = std::find(list.begin(), list.end(), f);
    if (it != list.end()) {
      *it = list.back();
      list.pop_back();
    }
  }

  void neighbours(std::int32_t u, std::vector<std::int32_t>& out) const {
    out.clear();
    for (std::int32_t f : faces_of_[static_cast<size_t>(u)])
      for (std::int32_t w : tris_[static_cast<size_t>(f)])
        if (w != u) out.push_back(w);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

  void compact() {
    std::vector<std::int32_t> id(x_.size(), -1);
    std::vector<Vec3> points;
    for (std::size_t v = 0; v < x_.size(); ++v)
      if (vertex_alive_[v] && !faces_of_[v].empty()) {
        id[v] = static_cast<std::int32_t>(points.size());
        points.push_back(x_[v]);
      }
    std::vector<Tri> tris;
    for (std::size_t f = 0; f < tris_.size(); ++f) {
      if (!face_alive_[f]) continue;
      const Tri& t = tris_[f];
      tris.push_back({id[static_cast<size_t>(t[0])], id[static_cast<size_t>(t[1])],
                      id[static_cast<size_t>(t[2])]});
    }
    x_.swap(points);
    tris_.swap(tris);
  }

  const GridField& field_;
  double iso_;
  Signed g_;
  const CollapseOptions& options_;
  std::vector<Vec3>& x_;
  std::vector<Tri>& tris_;
  CollapseStats& stats_;
  std::vector<std::vector<std::int32_t>> faces_of_;
  std::vector<char> face_alive_, vertex_alive_;
  std::vector<std::uint32_t> stamp_;
  std::vector<Quadric> quadric_;
  std::priority_queue<Candidate> heap_;
  std::int64_t cells_[3] = {0, 0, 0};
  std::vector<std::vector<std::int32_t>> grid_;
  std::vector<std::array<std::int32_t, 6>> in_cells_;  // per face: the box of cells listing it
  std::vector<Box> box_;  // per face: its bounding box (set by insert_face; empty when dead)
  std::vector<NewFace> new_faces_;
  std::vector<std::uint32_t> seen_;
  std::uint32_t visit_ = 0;
  std::vector<std::int32_t> nu_, nv_, changed_;
};

}  // namespace

double isosurface_distance_bound(const GridField& field, double iso, const Vec3& p, double limit) {
  return line_distance(Signed(field, iso), p, limit);
}

void collapse_edges(const GridField& field, double iso, const CollapseOptions& options,
                    std::vector<Vec3>& points, std::vector<std::array<std::int32_t, 3>>& tris,
                    CollapseStats* stats) {
  const auto t0 = std::chrono::steady_clock::now();
  CollapseStats local;
  if (options.tolerance > 0.0 && !tris.empty()) {
    Collapser c(field, iso, options, points, tris, local);
    c.run();
  }
  local.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (stats != nullptr) *stats = local;
}

}  // namespace octomesh
