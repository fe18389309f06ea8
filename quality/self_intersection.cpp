#include "quality/self_intersection.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "common/errors.h"
#include "quality/predicates.h"

namespace octomesh {
namespace {

using Face = std::array<std::int32_t, 3>;

// ---- exact geometric tests on closed sets ---------------------------------------------------
// Faces may be degenerate: a collinear triangle is a segment, a triangle of one repeated point
// is a point. Projections onto a coordinate plane are used only for coplanar configurations,
// along an axis where the projection of a non-degenerate triangle of that plane keeps its
// orientation, so the projection is one-to-one on the plane.

// The first axis along which the normal of the non-degenerate triangle (a, b, c) is non-zero.
int projection_axis(const Vec3& a, const Vec3& b, const Vec3& c) {
  for (int axis = 0; axis < 2; ++axis) {
    if (orient2d_projected(a, b, c, axis) != 0) return axis;
  }
  return 2;
}

// p on the closed segment ab (a may equal b).
bool on_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  for (int k = 0; k < 3; ++k) {
    if (p[k] < std::min(a[k], b[k]) || p[k] > std::max(a[k], b[k])) return false;
  }
  return collinear(a, b, p);
}

// Closed segments ab and cd of one plane (coplanar, projected along `axis` one-to-one), where
// the four points are not all on one line.
bool coplanar_segments_meet(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, int axis) {
  const int o1 = orient2d_projected(a, b, c, axis);
  const int o2 = orient2d_projected(a, b, d, axis);
  if (o1 * o2 > 0) return false;
  const int o3 = orient2d_projected(c, d, a, axis);
  const int o4 = orient2d_projected(c, d, b, axis);
  if (o3 * o4 > 0) return false;
  if (o1 == 0 && o2 == 0) return on_segment(c, a, b) || on_segment(d, a, b) || on_segment(a, c, d);
  if (o3 == 0 && o4 == 0) return on_segment(a, c, d) || on_segment(b, c, d) || on_segment(c, a, b);
  return true;
}

// Closed segments ab and cd in space (either may be a point).
bool segments_meet(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  if (a == b) return on_segment(a, c, d);
  if (c == d) return on_segment(c, a, b);
  for (int k = 0; k < 3; ++k) {
    if (std::max(a[k], b[k]) < std::min(c[k], d[k]) || std::max(c[k], d[k]) < std::min(a[k], b[k]))
      return false;
  }
  if (orient3d(a, b, c, d) != 0) return false;
  const bool c_on_line = collinear(a, b, c);
  const bool d_on_line = collinear(a, b, d);
  if (c_on_line && d_on_line) {
    // One line: the boxes overlap (checked above), so along an axis where a != b the intervals
    // overlap, and on one line that means the segments do.
    return true;
  }
  const int axis = c_on_line ? projection_axis(a, b, d) : projection_axis(a, b, c);
  return coplanar_segments_meet(a, b, c, d, axis);
}

// p in the closed triangle abc of the same plane, projected along `axis` (non-degenerate).
bool coplanar_point_in_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                                int axis) {
  const int o1 = orient2d_projected(a, b, p, axis);
  const int o2 = orient2d_projected(b, c, p, axis);
  const int o3 = orient2d_projected(c, a, p, axis);
  const bool has_pos = o1 > 0 || o2 > 0 || o3 > 0;
  const bool has_neg = o1 < 0 || o2 < 0 || o3 < 0;
  return !(has_pos && has_neg);
}

// Closed segment pq against the closed triangle abc (either may be degenerate).
bool segment_meets_triangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b,
                            const Vec3& c) {
  if (collinear(a, b, c)) {
    return segments_meet(p, q, a, b) || segments_meet(p, q, b, c) || segments_meet(p, q, c, a);
  }
  const int sp = orient3d(a, b, c, p);
  const int sq = orient3d(a, b, c, q);
  if (sp * sq > 0) return false;
  if (sp == 0 && sq == 0) {
    const int axis = projection_axis(a, b, c);
    if (coplanar_point_in_triangle(p, a, b, c, axis)) return true;
    if (p == q) return false;
    // p is outside; the segment meets the triangle iff it crosses its boundary.
    return coplanar_segments_meet(p, q, a, b, axis) || coplanar_segments_meet(p, q, b, c, axis) ||
           coplanar_segments_meet(p, q, c, a, axis);
  }
  // The segment meets the plane in one point; it is in the triangle iff the line pq passes
  // through the closed triangle, i.e. the line's orientations against the edges agree.
  const int s1 = orient3d(p, q, a, b);
  const int s2 = orient3d(p, q, b, c);
  const int s3 = orient3d(p, q, c, a);
  const bool has_pos = s1 > 0 || s2 > 0 || s3 > 0;
  const bool has_neg = s1 < 0 || s2 < 0 || s3 < 0;
  return !(has_pos && has_neg);
}

// All three points strictly on one side of the plane of the non-degenerate triangle t.
bool strictly_one_side(const Vec3* const t[3], const Vec3& p, const Vec3& q, const Vec3& r) {
  const int s = orient3d(*t[0], *t[1], *t[2], p);
  if (s == 0) return false;
  return orient3d(*t[0], *t[1], *t[2], q) == s && orient3d(*t[0], *t[1], *t[2], r) == s;
}

// Closed triangles with no common vertex index.
bool triangles_meet(const Vec3* const x[3], const Vec3* const y[3]) {
  const bool x_flat = collinear(*x[0], *x[1], *x[2]);
  const bool y_flat = collinear(*y[0], *y[1], *y[2]);
  if (!y_flat && strictly_one_side(y, *x[0], *x[1], *x[2])) return false;
  if (!x_flat && strictly_one_side(x, *y[0], *y[1], *y[2])) return false;
  // An extreme point of the (convex) intersection lies on an edge of one face inside the other.
  for (int e = 0; e < 3; ++e) {
    if (segment_meets_triangle(*x[e], *x[(e + 1) % 3], *y[0], *y[1], *y[2])) return true;
  }
  for (int e = 0; e < 3; ++e) {
    if (segment_meets_triangle(*y[e], *y[(e + 1) % 3], *x[0], *x[1], *x[2])) return true;
  }
  return false;
}

// The direction p - v lies in the closed cone spanned by c - v and d - v (p != v).
bool direction_in_cone(const Vec3& v, const Vec3& p, const Vec3& c, const Vec3& d) {
  if (collinear(v, c, d)) {
    // The cone is {0}, a ray, or a line: p must lie on the ray from v through c or through d.
    for (const Vec3* g : {&c, &d}) {
      if (*g == v || !collinear(v, *g, p)) continue;
      int axis = 0;
      while ((*g)[axis] == v[axis]) ++axis;
      if ((p[axis] > v[axis]) == ((*g)[axis] > v[axis]) && p[axis] != v[axis]) return true;
    }
    return false;
  }
  if (orient3d(v, c, d, p) != 0) return false;
  const int axis = projection_axis(v, c, d);
  const int o = orient2d_projected(v, c, d, axis);
  return orient2d_projected(v, c, p, axis) * o >= 0 && orient2d_projected(v, d, p, axis) * o <= 0;
}

// Faces (v, a1, a2) and (v, b1, b2) sharing the vertex v by index: do they meet other than at v?
// Their intersection is convex and contains v, so it is more than v iff it has an extreme point
// other than v; such a point lies on an edge of one face inside the other. An edge from v is
// inside the other face beyond v iff its direction is in the other face's cone at v.
bool meet_beyond_vertex(const Vec3& v, const Vec3& a1, const Vec3& a2, const Vec3& b1,
                        const Vec3& b2) {
  const Vec3* const a[3] = {&v, &a1, &a2};
  const Vec3* const b[3] = {&v, &b1, &b2};
  const bool a_flat = collinear(v, a1, a2);
  const bool b_flat = collinear(v, b1, b2);
  // Every point of a face other than v is strictly on the side of a1 and a2 when both are.
  if (!b_flat && strictly_one_side(b, a1, a2, a2)) return false;
  if (!a_flat && strictly_one_side(a, b1, b2, b2)) return false;
  for (int side = 0; side < 2; ++side) {
    const Vec3& p = side == 0 ? a1 : b1;
    const Vec3& q = side == 0 ? a2 : b2;
    const Vec3& c = side == 0 ? b1 : a1;
    const Vec3& d = side == 0 ? b2 : a2;
    if (p != v && direction_in_cone(v, p, c, d)) return true;
    if (q != v && direction_in_cone(v, q, c, d)) return true;
    // The opposite edge pq; when v is on it the face is the segment pq, already covered by the
    // two edges from v.
    if (!on_segment(v, p, q) && segment_meets_triangle(p, q, v, c, d)) return true;
  }
  return false;
}

// Faces (u, v, a) and (u, v, b) sharing the edge uv by index: do they overlap beyond the
// segment uv? When neither face is flat they do iff they lie in one plane on the same side of
// the line uv; a flat face is a segment on the line uv or a face with a third point elsewhere.
bool meet_beyond_edge(const Vec3& u, const Vec3& v, const Vec3& a, const Vec3& b) {
  if (u == v) return meet_beyond_vertex(u, v, a, v, b);
  const bool a_flat = collinear(u, v, a);
  const bool b_flat = collinear(u, v, b);
  if (a_flat != b_flat) return false;  // a segment on the line uv meets the other face in uv
  if (a_flat) {
    int axis = 0;
    while (u[axis] == v[axis]) ++axis;
    const bool up = v[axis] > u[axis];
    auto beyond_u = [&](const Vec3& p) { return p[axis] != u[axis] && (p[axis] > u[axis]) != up; };
    auto beyond_v = [&](const Vec3& p) { return p[axis] != v[axis] && (p[axis] > v[axis]) == up; };
    return (beyond_u(a) && beyond_u(b)) || (beyond_v(a) && beyond_v(b));
  }
  if (orient3d(u, v, a, b) != 0) return false;
  const int axis = projection_axis(u, v, a);
  return orient2d_projected(u, v, a, axis) == orient2d_projected(u, v, b, axis);
}

// Dispatch on the vertex indices the two faces share.
bool faces_intersect(const std::vector<Vec3>& pts, const Face& f, const Face& g) {
  std::array<std::int32_t, 3> shared{};
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    bool dup = false;
    for (int j = 0; j < i; ++j) dup = dup || f[j] == f[i];
    if (dup) continue;
    if (f[i] == g[0] || f[i] == g[1] || f[i] == g[2]) shared[n++] = f[i];
  }
  // The slots of `face` other than the first slot holding `a` (and the first holding `b`).
  auto others = [](const Face& face, std::int32_t a, std::int32_t b, bool skip_b,
                   std::int32_t out[2]) {
    bool skipped_a = false, skipped_b = !skip_b;
    int m = 0;
    for (int i = 0; i < 3; ++i) {
      if (!skipped_a && face[i] == a) {
        skipped_a = true;
      } else if (!skipped_b && face[i] == b) {
        skipped_b = true;
      } else {
        out[m++] = face[i];
      }
    }
  };
  if (n == 0) {
    const Vec3* const x[3] = {&pts[f[0]], &pts[f[1]], &pts[f[2]]};
    const Vec3* const y[3] = {&pts[g[0]], &pts[g[1]], &pts[g[2]]};
    return triangles_meet(x, y);
  }
  if (n == 1) {
    std::int32_t a[2], b[2];
    others(f, shared[0], -1, false, a);
    others(g, shared[0], -1, false, b);
    return meet_beyond_vertex(pts[shared[0]], pts[a[0]], pts[a[1]], pts[b[0]], pts[b[1]]);
  }
  if (n == 2) {
    std::int32_t a[2], b[2];
    others(f, shared[0], shared[1], true, a);
    others(g, shared[0], shared[1], true, b);
    return meet_beyond_edge(pts[shared[0]], pts[shared[1]], pts[a[0]], pts[b[0]]);
  }
  return !collinear(pts[f[0]], pts[f[1]], pts[f[2]]);
}

// ---- broad phase: a bounding-volume hierarchy over the faces' boxes --------------------------

// Axis-aligned box in float, rounded outwards so that it contains the double box.
struct Box {
  std::array<float, 3> lo, hi;
};

float round_down(double x) {
  float f = static_cast<float>(x);
  if (static_cast<double>(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

float round_up(double x) {
  float f = static_cast<float>(x);
  if (static_cast<double>(f) < x) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

// Closed boxes: touching counts as overlapping.
bool overlap(const Box& a, const Box& b) {
  for (int k = 0; k < 3; ++k) {
    if (a.hi[k] < b.lo[k] || b.hi[k] < a.lo[k]) return false;
  }
  return true;
}

Box merge(const Box& a, const Box& b) {
  Box m;
  for (int k = 0; k < 3; ++k) {
    m.lo[k] = std::min(a.lo[k], b.lo[k]);
    m.hi[k] = std::max(a.hi[k], b.hi[k]);
  }
  return m;
}

// Spreads the low 21 bits of x to every third bit.
std::uint64_t spread_bits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

constexpr int kLeafSize = 4;

// Faces sorted along a Morton curve; level 0 holds the boxes of groups of kLeafSize consecutive
// faces, level l + 1 the union of the pairs of level l. Node j of level l covers the sorted
// positions [j kLeafSize 2^l, (j + 1) kLeafSize 2^l).
struct Hierarchy {
  std::vector<std::int32_t> order;  // sorted position -> face
  std::vector<Box> face_box;        // by sorted position
  std::vector<std::vector<Box>> levels;
};

Hierarchy build_hierarchy(const std::vector<Box>& boxes) {
  const std::size_t n = boxes.size();
  Box all = boxes[0];
  for (const Box& b : boxes) all = merge(all, b);
  std::vector<std::pair<std::uint64_t, std::int32_t>> keys(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      std::uint64_t code = 0;
      for (int k = 0; k < 3; ++k) {
        const double extent = static_cast<double>(all.hi[k]) - all.lo[k];
        const double centre = 0.5 * (static_cast<double>(boxes[i].lo[k]) + boxes[i].hi[k]);
        const double t = extent > 0.0 ? (centre - all.lo[k]) / extent : 0.0;
        const auto cell = static_cast<std::uint64_t>(std::clamp(t, 0.0, 1.0) * 2097151.0);
        code |= spread_bits(cell) << k;
      }
      keys[i] = {code, static_cast<std::int32_t>(i)};
    }
  });
  tbb::parallel_sort(keys.begin(), keys.end());
  Hierarchy h;
  h.order.resize(n);
  h.face_box.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    h.order[i] = keys[i].second;
    h.face_box[i] = boxes[static_cast<std::size_t>(keys[i].second)];
  }
  std::vector<Box> level((n + kLeafSize - 1) / kLeafSize);
  tbb::parallel_for(std::size_t{0}, level.size(), [&](std::size_t j) {
    Box b = h.face_box[j * kLeafSize];
    for (std::size_t i = j * kLeafSize + 1; i < std::min(n, (j + 1) * kLeafSize); ++i)
      b = merge(b, h.face_box[i]);
    level[j] = b;
  });
  h.levels.push_back(std::move(level));
  while (h.levels.back().size() > 1) {
    const std::vector<Box>& below = h.levels.back();
    std::vector<Box> above((below.size() + 1) / 2);
    for (std::size_t j = 0; j < above.size(); ++j) {
      above[j] = 2 * j + 1 < below.size() ? merge(below[2 * j], below[2 * j + 1]) : below[2 * j];
    }
    h.levels.push_back(std::move(above));
  }
  return h;
}

// Keeps the smallest `limit` pairs seen.
struct Collector {
  std::size_t count = 0;
  std::size_t without_degenerate = 0;
  std::vector<std::pair<int, int>> examples;
  void add(int a, int b, bool degenerate, std::size_t limit) {
    ++count;
    if (!degenerate) ++without_degenerate;
    if (limit == 0) return;
    examples.emplace_back(std::min(a, b), std::max(a, b));
    if (examples.size() >= 2 * limit + 16) trim(limit);
  }
  void trim(std::size_t limit) {
    std::sort(examples.begin(), examples.end());
    if (examples.size() > limit) examples.resize(limit);
  }
};

std::vector<Face> collect_faces(const Mesh& mesh) {
  std::vector<Face> faces;
  faces.reserve(mesh.tris.size() + 2 * mesh.quads.size());
  for (const auto& t : mesh.tris.cells) faces.push_back(t);
  for (const auto& q : mesh.quads.cells) {
    faces.push_back({q[0], q[1], q[2]});
    faces.push_back({q[0], q[2], q[3]});
  }
  if (faces.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    throw InputError("self-intersection test: " + std::to_string(faces.size()) +
                     " faces is more than the supported 2^31 - 1");
  }
  const auto n = static_cast<std::int64_t>(mesh.points.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (const std::int32_t v : faces[f]) {
      if (v < 0 || v >= n) {
        throw InputError("self-intersection test: face " + std::to_string(f) + " refers to point " +
                         std::to_string(v) + ", outside [0, " + std::to_string(n) + ")");
      }
      if (!mesh.points[static_cast<std::size_t>(v)].allFinite()) {
        throw InputError("self-intersection test: point " + std::to_string(v) +
                         " has a non-finite coordinate");
      }
    }
  }
  return faces;
}

}  // namespace

SelfIntersection find_self_intersections(const Mesh& mesh, std::size_t max_examples) {
  const std::vector<Face> faces = collect_faces(mesh);
  SelfIntersection result;
  const std::vector<Vec3>& pts = mesh.points;
  std::vector<char> flat(faces.size());
  tbb::parallel_for(std::size_t{0}, faces.size(), [&](std::size_t f) {
    flat[f] = collinear(pts[faces[f][0]], pts[faces[f][1]], pts[faces[f][2]]) ? 1 : 0;
  });
  result.degenerate_faces = static_cast<std::size_t>(std::count(flat.begin(), flat.end(), 1));
  if (faces.size() < 2) return result;

  std::vector<Box> boxes(faces.size());
  tbb::parallel_for(std::size_t{0}, faces.size(), [&](std::size_t f) {
    Box b;
    for (int k = 0; k < 3; ++k) {
      double lo = pts[faces[f][0]][k], hi = lo;
      for (int i = 1; i < 3; ++i) {
        lo = std::min(lo, pts[faces[f][i]][k]);
        hi = std::max(hi, pts[faces[f][i]][k]);
      }
      b.lo[k] = round_down(lo);
      b.hi[k] = round_up(hi);
    }
    boxes[f] = b;
  });
  const Hierarchy h = build_hierarchy(boxes);
  const std::size_t n = faces.size();
  const int top = static_cast<int>(h.levels.size()) - 1;

  tbb::enumerable_thread_specific<Collector> collectors;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& range) {
    Collector& out = collectors.local();
    std::vector<std::pair<int, std::size_t>> stack;
    for (std::size_t s = range.begin(); s != range.end(); ++s) {
      const Box& box = h.face_box[s];
      const Face& face = faces[static_cast<std::size_t>(h.order[s])];
      // Only partners at later sorted positions, so each pair is seen once.
      stack.assign(1, {top, 0});
      while (!stack.empty()) {
        const auto [level, j] = stack.back();
        stack.pop_back();
        const std::size_t span = static_cast<std::size_t>(kLeafSize) << level;
        if ((j + 1) * span <= s + 1 || !overlap(box, h.levels[level][j])) continue;
        if (level == 0) {
          for (std::size_t r = std::max(s + 1, j * kLeafSize); r < std::min(n, (j + 1) * kLeafSize);
               ++r) {
            if (!overlap(box, h.face_box[r])) continue;
            const Face& other = faces[static_cast<std::size_t>(h.order[r])];
            if (faces_intersect(pts, face, other)) {
              const bool degenerate = flat[static_cast<std::size_t>(h.order[s])] ||
                                      flat[static_cast<std::size_t>(h.order[r])];
              out.add(h.order[s], h.order[r], degenerate, max_examples);
            }
          }
          continue;
        }
        const std::size_t below = h.levels[level - 1].size();
        if (2 * j + 1 < below) stack.push_back({level - 1, 2 * j + 1});
        stack.push_back({level - 1, 2 * j});
      }
    }
  });
  for (Collector& c : collectors) {
    result.pairs += c.count;
    result.pairs_without_degenerate += c.without_degenerate;
    result.examples.insert(result.examples.end(), c.examples.begin(), c.examples.end());
  }
  std::sort(result.examples.begin(), result.examples.end());
  if (result.examples.size() > max_examples) result.examples.resize(max_examples);
  return result;
}

}  // namespace octomesh
