// Adaptive quad surfaces: 9-trees over the quads of a coarse uniform quad surface, leaves split
// by the 2-D 3-refinement templates.
#include "hexmesh/adaptive_quads.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/errors.h"
#include "hexmesh/hex_templates.h"
#include "hexmesh/hexahedralize.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

constexpr int kMaxRefinements = 4;
constexpr int kPullBackRounds = 6;

// A cell of the 9-tree of coarse quad q: level j, index (i, k) among the 3^j x 3^j cells.
struct Cell {
  std::int64_t q;
  int j;
  std::int64_t i, k;
};

class QuadTrees {
 public:
  QuadTrees(const GridField& field, double iso, std::vector<Vec3> coarse_starts,
            std::vector<Vec3> coarse_points,
            std::vector<std::array<std::int32_t, 4>> coarse_quads, int levels)
      : field_(field),
        geom_(field.geometry()),
        project_(hex_isosurface_projector(field, iso)),
        distance_(hex_isosurface_distance(field, iso)),
        voxel_(geom_.spacing.minCoeff()),
        m_(levels),
        coarse_starts_(std::move(coarse_starts)),
        coarse_points_(std::move(coarse_points)),
        quads_(std::move(coarse_quads)),
        refined_(static_cast<size_t>(levels)),
        marked_(static_cast<size_t>(levels)) {
    pow3_.push_back(1);
    for (int j = 0; j < m_; ++j) pow3_.push_back(3 * pow3_.back());
    n_ = pow3_[static_cast<size_t>(m_)];
    // Coarse edges by their end points.
    std::unordered_map<std::uint64_t, std::int64_t> edge_of;
    edges_.resize(quads_.size());
    for (size_t q = 0; q < quads_.size(); ++q)
      for (int e = 0; e < 4; ++e) {
        const std::int64_t a = quads_[q][static_cast<size_t>(e)],
                           b = quads_[q][static_cast<size_t>((e + 1) % 4)];
        const std::uint64_t key = static_cast<std::uint64_t>(std::min(a, b)) << 32 |
                                  static_cast<std::uint64_t>(std::max(a, b));
        const auto it = edge_of.emplace(key, static_cast<std::int64_t>(edge_of.size())).first;
        edges_[q][static_cast<size_t>(e)] = it->second;
      }
  }

  int levels() const { return m_; }
  std::int64_t side(int j) const { return pow3_[static_cast<size_t>(m_ - j)]; }

  // The canonical key of lattice point (a, b) (finest units, 0..n) of quad q: the coarse vertex,
  // the coarse edge and the distance from its smaller-id end, or the quad and (a, b).
  std::uint64_t point_key(std::int64_t q, std::int64_t a, std::int64_t b) const {
    const auto& c = quads_[static_cast<size_t>(q)];
    const bool ea = a == 0 || a == n_, eb = b == 0 || b == n_;
    if (ea && eb) {
      const int corner = a == 0 ? (b == 0 ? 0 : 3) : (b == 0 ? 1 : 2);
      return static_cast<std::uint64_t>(c[static_cast<size_t>(corner)]);
    }
    if (ea || eb) {
      int e;
      std::int64_t t;
      if (b == 0) {
        e = 0, t = a;
      } else if (a == n_) {
        e = 1, t = b;
      } else if (b == n_) {
        e = 2, t = n_ - a;
      } else {
        e = 3, t = n_ - b;
      }
      if (c[static_cast<size_t>(e)] > c[static_cast<size_t>((e + 1) % 4)]) t = n_ - t;
      return 1ull << 62 | static_cast<std::uint64_t>(edges_[static_cast<size_t>(q)][static_cast<size_t>(e)] * (n_ + 1) + t);
    }
    return 2ull << 62 | static_cast<std::uint64_t>((q * (n_ + 1) + a) * (n_ + 1) + b);
  }

  // The point of lattice point (a, b) of quad q (index into points()), placed on first use.
  std::int32_t point(std::int64_t q, std::int64_t a, std::int64_t b) {
    const std::uint64_t key = point_key(q, a, b);
    const auto it = id_of_.find(key);
    if (it != id_of_.end()) return it->second;
    int j0 = 0;
    while (a % side(j0) != 0 || b % side(j0) != 0) ++j0;
    Vec3 x;
    if (j0 == 0) {
      x = coarse_points_[static_cast<size_t>(key)];
    } else {
      const std::int64_t s = side(j0 - 1), last = pow3_[static_cast<size_t>(j0 - 1)] - 1;
      const std::int64_t i = std::min(a / s, last), k = std::min(b / s, last);
      const std::array<Vec3, 4> p = corners({q, j0 - 1, i, k});
      const double u = static_cast<double>(a - i * s) / static_cast<double>(s),
                   v = static_cast<double>(b - k * s) / static_cast<double>(s);
      x = bilinear(p, u, v);
    }
    const std::int32_t id = static_cast<std::int32_t>(points_.size());
    start_.push_back(j0 == 0 ? coarse_starts_[static_cast<size_t>(key)] : x);
    points_.push_back(j0 == 0 ? x : project_(x));
    id_of_.emplace(key, id);
    return id;
  }

  std::array<Vec3, 4> corners(const Cell& c) {
    const std::int64_t s = side(c.j), a = c.i * s, b = c.k * s;
    const std::int32_t ids[4] = {point(c.q, a, b), point(c.q, a + s, b), point(c.q, a + s, b + s),
                                 point(c.q, a, b + s)};
    return {points_[static_cast<size_t>(ids[0])], points_[static_cast<size_t>(ids[1])],
            points_[static_cast<size_t>(ids[2])], points_[static_cast<size_t>(ids[3])]};
  }

  static Vec3 bilinear(const std::array<Vec3, 4>& p, double u, double v) {
    return (1 - u) * (1 - v) * p[0] + u * (1 - v) * p[1] + u * v * p[2] + (1 - u) * v * p[3];
  }

  // Distance (voxels) of the cell's bilinear patch at its centre and edge midpoints.
  double patch_distance(const Cell& c) {
    const std::array<Vec3, 4> p = corners(c);
    static constexpr double kAt[5][2] = {{0.5, 0.5}, {0.5, 0}, {1, 0.5}, {0.5, 1}, {0, 0.5}};
    double worst = 0;
    for (const auto& uv : kAt) worst = std::max(worst, distance_(bilinear(p, uv[0], uv[1])));
    return worst / voxel_;
  }

  std::uint64_t cell_key(const Cell& c) const {
    const std::int64_t w = pow3_[static_cast<size_t>(c.j)];
    return static_cast<std::uint64_t>((c.q * w + c.i) * w + c.k);
  }
  bool refined(const Cell& c) const {
    return c.j < m_ && refined_[static_cast<size_t>(c.j)].count(cell_key(c)) != 0;
  }
  bool refine(const Cell& c) {
    return c.j < m_ && refined_[static_cast<size_t>(c.j)].insert(cell_key(c)).second;
  }

  template <class F>
  void for_each_leaf(F&& f) const {
    std::vector<Cell> stack;
    for (std::int64_t q = 0; q < static_cast<std::int64_t>(quads_.size()); ++q) {
      stack.push_back({q, 0, 0, 0});
      while (!stack.empty()) {
        const Cell c = stack.back();
        stack.pop_back();
        if (!refined(c)) {
          f(c);
          continue;
        }
        for (int d = 8; d >= 0; --d) stack.push_back({c.q, c.j + 1, 3 * c.i + d % 3, 3 * c.k + d / 3});
      }
    }
  }

  // Marks of level j: the corners of the split cells of that level.
  void update_marks() {
    for (int j = 0; j < m_; ++j) {
      auto& marks = marked_[static_cast<size_t>(j)];
      marks.clear();
      const std::int64_t w = pow3_[static_cast<size_t>(j)], s = side(j);
      for (const std::uint64_t key : refined_[static_cast<size_t>(j)]) {
        const std::int64_t k = static_cast<std::int64_t>(key) % w,
                           i = static_cast<std::int64_t>(key) / w % w,
                           q = static_cast<std::int64_t>(key) / w / w;
        for (int c = 0; c < 4; ++c)
          marks.insert(point_key(q, (i + (c & 1)) * s, (k + (c >> 1)) * s));
      }
    }
  }
  bool marked(int j, std::int64_t q, std::int64_t a, std::int64_t b) const {
    return j < m_ && marked_[static_cast<size_t>(j)].count(point_key(q, a, b)) != 0;
  }
  // The template marks of a leaf (corner c at (c & 1, c >> 1)).
  std::uint8_t marks(const Cell& c) const {
    const std::int64_t s = side(c.j);
    std::uint8_t m = 0;
    for (int k = 0; k < 4; ++k)
      if (marked(c.j, c.q, (c.i + (k & 1)) * s, (c.k + (k >> 1)) * s)) m |= static_cast<std::uint8_t>(1 << k);
    return m;
  }
  // Whether a split cell of level j + 1 has a corner on the leaf's boundary.
  bool touches_finer_split(const Cell& c) const {
    if (c.j + 1 >= m_) return false;
    const std::int64_t s = side(c.j), t = s / 3, a = c.i * s, b = c.k * s;
    for (int m = 0; m < 3; ++m) {
      if (marked(c.j + 1, c.q, a + m * t, b) || marked(c.j + 1, c.q, a + s, b + m * t) ||
          marked(c.j + 1, c.q, a + s - m * t, b + s) || marked(c.j + 1, c.q, a, b + s - m * t))
        return true;
    }
    return false;
  }

  // The quads of a leaf (point ids, counter-clockwise in the quad's parameters).
  template <class F>
  void leaf_quads(const Cell& c, F&& f) {
    const std::uint8_t m = c.j < m_ ? marks(c) : 0;
    const std::int64_t s = side(c.j), a = c.i * s, b = c.k * s;
    if (m == 0) {
      f(std::array<std::int32_t, 4>{point(c.q, a, b), point(c.q, a + s, b), point(c.q, a + s, b + s),
                                    point(c.q, a, b + s)});
      return;
    }
    const std::int64_t t = s / 3;
    for (const auto& quad : quad_template(m).quads) {
      std::array<std::int32_t, 4> ids;
      for (int k = 0; k < 4; ++k)
        ids[static_cast<size_t>(k)] =
            point(c.q, a + quad[static_cast<size_t>(k)][0] * t, b + quad[static_cast<size_t>(k)][1] * t);
      f(ids);
    }
  }

  // Whether the quad has a corner whose normal is not on the outward side of the surface
  // normals at its corners (or is zero).
  bool folded(const std::array<std::int32_t, 4>& ids) const {
    std::array<Vec3, 4> p;
    Vec3 out = Vec3::Zero();
    for (size_t k = 0; k < 4; ++k) {
      p[k] = points_[static_cast<size_t>(ids[k])];
      const Vec3 g = geom_.gradient_to_physical(field_.gradient(geom_.to_index(p[k])));
      if (g.norm() > 0) out -= g.normalized();
    }
    if (out.squaredNorm() == 0) return false;
    for (size_t k = 0; k < 4; ++k) {
      const Vec3 n = (p[(k + 1) % 4] - p[k]).cross(p[(k + 3) % 4] - p[k]);
      if (!(n.dot(out) > 0)) return true;
    }
    return false;
  }

  const std::vector<Vec3>& points() const { return points_; }

  // Moves point p halfway back toward where it was before its projection.
  void pull_back(std::int32_t p) {
    const size_t i = static_cast<size_t>(p);
    points_[i] = 0.5 * (points_[i] + start_[i]);
  }

 private:
  const GridField& field_;
  const GridGeometry& geom_;
  SurfaceProjector project_;
  SurfaceDistance distance_;
  double voxel_;
  int m_;
  std::int64_t n_ = 1;
  std::vector<std::int64_t> pow3_;
  std::vector<Vec3> coarse_starts_, coarse_points_;  // before and after the projection
  std::vector<std::array<std::int32_t, 4>> quads_;
  std::vector<std::array<std::int64_t, 4>> edges_;
  std::vector<std::unordered_set<std::uint64_t>> refined_;  // per level < m_: cell keys
  std::vector<std::unordered_set<std::uint64_t>> marked_;   // per level < m_: point keys
  std::unordered_map<std::uint64_t, std::int32_t> id_of_;
  std::vector<Vec3> points_;
  std::vector<Vec3> start_;  // before the projection
};

}  // namespace

Mesh adaptive_quad_surface(const GridField& field, const AdaptiveQuadOptions& options,
                           AdaptiveQuadStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  if (options.refinement_levels < -1 || options.refinement_levels > kMaxRefinements) {
    throw InputError("adaptive quads: refinement levels " +
                     std::to_string(options.refinement_levels) + ": accepted -1 (automatic) to " +
                     std::to_string(kMaxRefinements));
  }
  if (!(options.tolerance > 0)) {
    throw InputError("adaptive quads: tolerance " + std::to_string(options.tolerance) +
                     ": must be positive (voxels)");
  }
  AdaptiveQuadStats local;
  AdaptiveQuadStats& st = stats ? *stats : local;
  st = AdaptiveQuadStats{};

  // The coarse quad surface: the boundary of the uniform hexes of the coarse grid, its used
  // points renumbered and projected onto the isosurface.
  HexOptions ho;
  ho.iso = options.iso;
  ho.level = options.level;
  ho.max_cell_voxels = options.max_cell_voxels;
  HexStats hs;
  const Mesh boundary = boundary_surface(hexahedralize(field, ho, &hs));
  st.level = hs.level;
  st.cell_voxels = hs.cell_voxels;
  int levels = options.refinement_levels;
  if (levels < 0) {
    levels = 0;
    for (std::int64_t w = 1; w < hs.cell_voxels && levels < kMaxRefinements; w *= 3) ++levels;
  }
  st.refinement_levels = levels;
  const SurfaceProjector project = hex_isosurface_projector(field, options.iso);
  std::vector<std::int32_t> renumber(boundary.points.size(), -1);
  std::vector<Vec3> coarse_starts, coarse_points;
  std::vector<std::array<std::int32_t, 4>> coarse_quads;
  for (const auto& q : boundary.quads.cells) {
    std::array<std::int32_t, 4> c;
    for (size_t k = 0; k < 4; ++k) {
      std::int32_t& r = renumber[static_cast<size_t>(q[k])];
      if (r < 0) {
        r = static_cast<std::int32_t>(coarse_points.size());
        coarse_starts.push_back(boundary.points[static_cast<size_t>(q[k])]);
        coarse_points.push_back(project(coarse_starts.back()));
      }
      c[k] = r;
    }
    coarse_quads.push_back(c);
  }
  st.coarse_quads = static_cast<std::int64_t>(coarse_quads.size());

  QuadTrees trees(field, options.iso, std::move(coarse_starts), std::move(coarse_points), std::move(coarse_quads), levels);
  std::unordered_set<std::uint64_t> checked;  // (level, cell) whose distance was measured
  for (;;) {
    // Split the leaves whose patch strays (each leaf measured once).
    std::vector<Cell> split;
    trees.for_each_leaf([&](const Cell& c) {
      if (c.j >= levels) return;
      const std::uint64_t key = trees.cell_key(c) << 3 | static_cast<std::uint64_t>(c.j);
      if (!checked.insert(key).second) return;
      if (trees.patch_distance(c) > options.tolerance) split.push_back(c);
    });
    for (const Cell& c : split) st.split_for_distance += trees.refine(c);
    if (!split.empty()) continue;
    // Closure: until every leaf has a template and no leaf meets a split cell two levels finer.
    bool closed = false;
    for (;;) {
      trees.update_marks();
      split.clear();
      trees.for_each_leaf([&](const Cell& c) {
        if (c.j >= levels) return;
        if (quad_template(trees.marks(c)).kind == HexTemplateKind::kInvalid ||
            trees.touches_finer_split(c))
          split.push_back(c);
      });
      if (split.empty()) break;
      for (const Cell& c : split) st.split_for_closure += trees.refine(c);
      closed = true;
    }
    if (closed) continue;
    // Folds: leaves with a folding quad are split while they can be.
    trees.for_each_leaf([&](const Cell& c) {
      if (c.j >= levels) return;
      bool fold = false;
      trees.leaf_quads(c, [&](const std::array<std::int32_t, 4>& q) { fold = fold || trees.folded(q); });
      if (fold) split.push_back(c);
    });
    for (const Cell& c : split) st.split_for_folds += trees.refine(c);
    if (split.empty()) break;
  }

  // The quads of the leaves; the points of quads that still fold (finest leaves) pulled back
  // toward where they were before the projection, halving the distance up to
  // kPullBackRounds times while the fold stays.
  std::vector<std::array<std::int32_t, 4>> quads;
  trees.for_each_leaf([&](const Cell& c) {
    ++st.leaves_per_level[static_cast<size_t>(c.j)];
    trees.leaf_quads(c, [&](const std::array<std::int32_t, 4>& q) { quads.push_back(q); });
  });
  std::vector<char> pulled(trees.points().size(), 0);
  for (int round = 0; round < kPullBackRounds; ++round) {
    std::vector<std::int32_t> move;
    for (const auto& q : quads)
      if (trees.folded(q)) move.insert(move.end(), q.begin(), q.end());
    if (move.empty()) break;
    std::sort(move.begin(), move.end());
    move.erase(std::unique(move.begin(), move.end()), move.end());
    for (const std::int32_t p : move) {
      trees.pull_back(p);
      pulled[static_cast<size_t>(p)] = 1;
    }
  }
  st.pulled_points = std::count(pulled.begin(), pulled.end(), 1);

  // The mesh: those quads on the points they use.
  Mesh mesh;
  std::vector<std::int32_t> out_id(trees.points().size(), -1);
  {
    for (const auto& q : quads) {
      st.folded_quads += trees.folded(q);
      std::array<std::int32_t, 4> o;
      for (size_t k = 0; k < 4; ++k) {
        const size_t p = static_cast<size_t>(q[k]);
        if (out_id[p] < 0) {
          out_id[p] = static_cast<std::int32_t>(mesh.points.size());
          mesh.points.push_back(trees.points()[p]);
        }
        o[k] = out_id[p];
      }
      mesh.quads.add(o);
    }
  }
  mesh.point_tags.assign(mesh.points.size(), kTagBoundary);
  st.quads = static_cast<std::int64_t>(mesh.quads.size());
  st.points = static_cast<std::int64_t>(mesh.points.size());
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return mesh;
}

}  // namespace octomesh
