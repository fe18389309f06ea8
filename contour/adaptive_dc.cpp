#include "contour/adaptive_dc.h"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <memory>
#include <cmath>
#include <string>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/errors.h"
#include "common/tolerances.h"
#include "quality/self_intersection.h"

namespace octomesh {

namespace {

// Rounds of "split the leaves of non-manifold vertices and rebuild"; each round splits leaves by
// at least one level, so the voxel level (<= kOctreeMaxLevel) bounds the useful number.
constexpr int kMaxRepairRounds = kOctreeMaxLevel + 2;

// Local index (in the leaf) of the minimal edge for the leaf at ring position q (octree.h).
constexpr int kRingLocalEdge[4] = {3, 2, 0, 1};

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// How well a quad's split along a-c keeps the two triangles in one plane (cosine of the angle
// between their normals; -2 when one of them has zero area).
double split_score(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const Vec3 n1 = (b - a).cross(c - a), n2 = (c - a).cross(d - a);
  const double l = n1.norm() * n2.norm();
  return l > 0.0 ? n1.dot(n2) / l : -2.0;
}

struct Polygon {
  std::array<std::int32_t, 4> v{};  // vertex ids, counter-clockwise seen from outside
  int n = 0;                        // 3 or 4
  Vec3 outward;                     // the minimal edge's direction from inside to outside
};

bool faces_outward(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return (b - a).cross(c - a).dot(d) > 0.0;
}

// How a polygon may be split so that every triangle faces its outward direction: 0 (along v0-v2)
// or 1 (along v1-v3), the flatter split when both do; for a triangle 0 when it faces outward;
// -1 when nothing faces outward.
int facing_split(const std::vector<Vec3>& x, const Polygon& p) {
  const Vec3& a = x[static_cast<size_t>(p.v[0])];
  const Vec3& b = x[static_cast<size_t>(p.v[1])];
  const Vec3& c = x[static_cast<size_t>(p.v[2])];
  if (p.n == 3) return faces_outward(a, b, c, p.outward) ? 0 : -1;
  const Vec3& d = x[static_cast<size_t>(p.v[3])];
  const bool ok02 = faces_outward(a, b, c, p.outward) && faces_outward(a, c, d, p.outward);
  const bool ok13 = faces_outward(b, c, d, p.outward) && faces_outward(b, d, a, p.outward);
  if (ok02 != ok13) return ok02 ? 0 : 1;
  if (!ok02) return -1;
  return split_score(a, b, c, d) >= split_score(b, c, d, a) ? 0 : 1;
}

struct Faces {
  std::vector<std::int32_t> corner;  // all faces' vertex ids, concatenated
  std::vector<std::int32_t> start;   // face f: corner[start[f] .. start[f + 1])
  void add(const std::int32_t* v, int n) {
    if (start.empty()) start.push_back(0);
    corner.insert(corner.end(), v, v + n);
    start.push_back(static_cast<std::int32_t>(corner.size()));
  }
  size_t size() const { return start.empty() ? 0 : start.size() - 1; }
};

std::uint64_t edge_key(std::int32_t a, std::int32_t b) {
  const auto lo = static_cast<std::uint64_t>(std::min(a, b));
  const auto hi = static_cast<std::uint64_t>(std::max(a, b));
  return lo << 32 | hi;
}

// Vertices whose faces do not form a single consistently oriented fan, and vertices of edges not
// in exactly two faces (once in each direction).
std::vector<std::int32_t> bad_vertices(const Faces& faces, size_t vertex_count) {
  std::vector<char> bad(vertex_count, 0);
  // Edges.
  std::vector<std::uint64_t> edges;
  edges.reserve(faces.corner.size());
  for (size_t f = 0; f < faces.size(); ++f) {
    const int b = faces.start[f], n = faces.start[f + 1] - b;
    for (int k = 0; k < n; ++k) {
      const std::int32_t p = faces.corner[static_cast<size_t>(b + k)];
      const std::int32_t q = faces.corner[static_cast<size_t>(b + (k + 1) % n)];
      edges.push_back(edge_key(p, q) << 1 >> 1 | (p < q ? 0 : std::uint64_t{1} << 63));
    }
  }
  std::sort(edges.begin(), edges.end(), [](std::uint64_t x, std::uint64_t y) {
    const std::uint64_t mask = ~(std::uint64_t{1} << 63);
    return (x & mask) != (y & mask) ? (x & mask) < (y & mask) : x < y;
  });
  const std::uint64_t mask = ~(std::uint64_t{1} << 63);
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && (edges[j] & mask) == (edges[i] & mask)) ++j;
    const bool ok = j - i == 2 && (edges[i] >> 63) != (edges[i + 1] >> 63);
    if (!ok) {
      const std::uint64_t k = edges[i] & mask;
      bad[static_cast<size_t>(k >> 32)] = 1;
      bad[static_cast<size_t>(k & 0xffffffffu)] = 1;
    }
    i = j;
  }
  // Fans: per vertex the directed link edges (previous -> next corner) must form one cycle.
  std::vector<std::int32_t> count(vertex_count + 1, 0);
  for (std::int32_t v : faces.corner) ++count[static_cast<size_t>(v) + 1];
  for (size_t v = 0; v < vertex_count; ++v) count[v + 1] += count[v];
  std::vector<std::pair<std::int32_t, std::int32_t>> link(faces.corner.size());
  std::vector<std::int32_t> fill(count.begin(), count.end() - 1);
  for (size_t f = 0; f < faces.size(); ++f) {
    const int b = faces.start[f], n = faces.start[f + 1] - b;
    for (int k = 0; k < n; ++k) {
      const std::int32_t v = faces.corner[static_cast<size_t>(b + k)];
      link[static_cast<size_t>(fill[static_cast<size_t>(v)]++)] = {
          faces.corner[static_cast<size_t>(b + (k + n - 1) % n)],
          faces.corner[static_cast<size_t>(b + (k + 1) % n)]};
    }
  }
  tbb::parallel_for(size_t{0}, vertex_count, [&](size_t v) {
    auto first = link.begin() + count[v], last = link.begin() + count[v + 1];
    const auto n = last - first;
    if (n < 3) {
      bad[v] = 1;
      return;
    }
    std::sort(first, last);
    for (auto it = first + 1; it != last; ++it)
      if (it->first == (it - 1)->first) {
        bad[v] = 1;
        return;
      }
    // Walk the cycle from the first link edge: it must come back after exactly n steps.
    const std::int32_t start = first->first;
    std::int32_t at = first->second;
    std::ptrdiff_t steps = 1;
    while (at != start) {
      const auto it = std::lower_bound(first, last, std::make_pair(at, std::int32_t{-1}));
      if (it == last || it->first != at || ++steps > n) {
        bad[v] = 1;
        return;
      }
      at = it->second;
    }
    if (steps != n) bad[v] = 1;
  });
  std::vector<std::int32_t> out;
  for (size_t v = 0; v < vertex_count; ++v)
    if (bad[v]) out.push_back(static_cast<std::int32_t>(v));
  return out;
}

// True when all 4 edges of face f of a voxel leaf cross and belong to one sheet: the sheet passes
// through the face twice.
bool one_sheet_twice(const LeafSurface& s, int f) {
  const std::array<int, 4> fe = cell_face_edges(f);
  for (int e : fe)
    if (!(s.crossing_edges >> e & 1u)) return false;
  for (int e : fe)
    if (s.edge_vertex[static_cast<size_t>(e)] != s.edge_vertex[static_cast<size_t>(fe[0])])
      return false;
  return true;
}

// Two voxel leaves that both hold one sheet passing twice through their common face would give
// the edge between their vertices four faces. Deciding that face the other way splits the sheet
// into two on both sides (the two arcs on the face are reconnected), so the face is flipped and
// both leaves recomputed; one face at a time, since a flip only ever splits sheets. Returns the
// number of faces flipped.
std::int64_t separate_sheets(const Octree& tree, const std::vector<std::size_t>& surface_leaves,
                             const std::vector<std::int32_t>& slot,
                             std::vector<LeafSurface>& surfaces,
                             std::unordered_map<std::uint64_t, std::uint8_t>& flips) {
  std::int64_t flipped = 0;
  for (size_t s = 0; s < surface_leaves.size(); ++s) {
    const size_t i = surface_leaves[s];
    if (tree.leaf_level(i) != tree.voxel_level()) continue;
    for (int w = 0; w < 3; ++w) {
      const int f = 2 * w + 1;  // the high face; the low one is seen from the other leaf
      if (!one_sheet_twice(surfaces[s], f)) continue;
      OctreeCell other = tree.leaf(i);
      other.index[static_cast<size_t>(w)] += 1;
      const std::int64_t j = tree.find_leaf(other);
      if (j < 0 || slot[static_cast<size_t>(j)] < 0) continue;
      const size_t t = static_cast<size_t>(slot[static_cast<size_t>(j)]);
      if (!one_sheet_twice(surfaces[t], f - 1)) continue;
      std::uint8_t& fi = flips[tree.leaf_key(i)];
      std::uint8_t& fj = flips[tree.leaf_key(static_cast<size_t>(j))];
      fi = static_cast<std::uint8_t>(fi ^ (1u << f));
      fj = static_cast<std::uint8_t>(fj ^ (1u << (f - 1)));
      surfaces[s] = tree.leaf_surface(i, fi);
      surfaces[t] = tree.leaf_surface(static_cast<size_t>(j), fj);
      ++flipped;
    }
  }
  return flipped;
}

}  // namespace

Mesh adaptive_dual_contour(const GridField& field, const SurfaceOptions& options,
                           AdaptiveStats* stats) {
  return adaptive_dual_contour(field, options, stats, nullptr);
}

Mesh adaptive_dual_contour(const GridField& field, const SurfaceOptions& options,
                           AdaptiveStats* stats, AdaptiveSurfaceMap* map) {
  if (map != nullptr && options.collapse_tol > 0.0 && !options.quads) {
    throw InputError(
        "adaptive dual contouring: a leaf -> vertex map was asked for with collapse_tol = " +
        std::to_string(options.collapse_tol) +
        "; collapsed vertices do not map to leaves (use collapse_tol = 0)");
  }
  if (!(options.collapse_tol >= 0.0) || !std::isfinite(options.collapse_tol)) {
    throw InputError("adaptive dual contouring: collapse_tol = " +
                     std::to_string(options.collapse_tol) +
                     " is not accepted; it must be a finite number >= 0 (voxels; 0 disables it)");
  }
  auto t0 = Clock::now();
  auto tree_owner = std::make_unique<Octree>(field, options.iso, options.octree);
  Octree& tree = *tree_owner;
  AdaptiveStats local;
  local.seconds_octree = seconds_since(t0);
  const GridGeometry& grid = field.geometry();
  // Unflipped surfaces by leaf key, of the leaves of earlier rounds: a round moves its leaves'
  // surfaces out (each surface is kept once, here or in the round's array) and back at its end.
  std::unordered_map<std::uint64_t, LeafSurface> cache;
  std::unordered_map<std::uint64_t, std::uint8_t> flips;  // voxel leaves: flipped faces

  std::vector<Vec3> final_points;
  Faces final_faces;
  for (int round = 0;; ++round) {
    t0 = Clock::now();
    std::vector<MinimalEdge> edges = tree.minimal_edges(true);
    local.seconds_edges += seconds_since(t0);
    t0 = Clock::now();
    if (edges.empty()) {
      std::ostringstream msg;
      msg << "adaptive dual contouring: iso = " << options.iso
          << " crosses no edge of the grid; choose a value between the field's minimum and "
             "maximum";
      throw MeshingError(msg.str());
    }

    // Surface leaves in Morton order, their vertices, and one base vertex id per leaf.
    std::vector<std::int32_t> slot(tree.leaf_count(), -1);
    for (const MinimalEdge& e : edges)
      for (std::int32_t l : e.ring) slot[static_cast<size_t>(l)] = 0;
    std::vector<std::size_t> surface_leaves;
    for (size_t i = 0; i < slot.size(); ++i)
      if (slot[i] == 0) {
        slot[i] = static_cast<std::int32_t>(surface_leaves.size());
        surface_leaves.push_back(i);
      }
    std::vector<LeafSurface> surfaces(surface_leaves.size());
    std::vector<char> fresh(surface_leaves.size(), 0);
    for (size_t s = 0; s < surface_leaves.size(); ++s) {
      const std::uint64_t key = tree.leaf_key(surface_leaves[s]);
      const auto it = cache.find(key);
      if (it != cache.end() && flips.count(key) == 0) {
        surfaces[s] = std::move(it->second);
      } else {
        fresh[s] = 1;
      }
    }
    tbb::parallel_for(size_t{0}, surface_leaves.size(), [&](size_t s) {
      if (!fresh[s]) return;
      const auto it = flips.find(tree.leaf_key(surface_leaves[s]));
      surfaces[s] = tree.leaf_surface(surface_leaves[s], it == flips.end() ? 0 : it->second);
    });
    std::vector<char>().swap(fresh);
    // Before the tree is refined: the surfaces of the leaves without flipped faces go (back) to
    // the cache for the next round.
    auto stash_surfaces = [&] {
      for (size_t s = 0; s < surface_leaves.size(); ++s) {
        const std::uint64_t key = tree.leaf_key(surface_leaves[s]);
        if (flips.count(key) == 0) cache[key] = std::move(surfaces[s]);
      }
    };
    local.flipped_faces += separate_sheets(tree, surface_leaves, slot, surfaces, flips);
    std::vector<std::int32_t> base(surface_leaves.size() + 1, 0);
    for (size_t s = 0; s < surface_leaves.size(); ++s)
      base[s + 1] = base[s] + static_cast<std::int32_t>(surfaces[s].vertices.size());
    const size_t vertex_count = static_cast<size_t>(base.back());
    std::vector<Vec3> points(vertex_count), mass(vertex_count);
    std::vector<std::int32_t> owner(vertex_count);
    for (size_t s = 0; s < surface_leaves.size(); ++s)
      for (size_t k = 0; k < surfaces[s].vertices.size(); ++k) {
        points[static_cast<size_t>(base[s]) + k] = surfaces[s].vertices[k];
        mass[static_cast<size_t>(base[s]) + k] = surfaces[s].mass_points[k];
        owner[static_cast<size_t>(base[s]) + k] = static_cast<std::int32_t>(surface_leaves[s]);
      }

    local.seconds_vertices += seconds_since(t0);
    t0 = Clock::now();

    // One polygon per sign-change minimal edge, oriented from inside to outside (in index space;
    // a mirroring direction matrix reverses every face at the end).
    std::vector<Polygon> polygons;
    polygons.reserve(edges.size());
    for (const MinimalEdge& e : edges) {
      std::array<std::int32_t, 4> ring;
      for (int q = 0; q < 4; ++q) {
        const size_t s =
            static_cast<size_t>(slot[static_cast<size_t>(e.ring[static_cast<size_t>(q)])]);
        ring[static_cast<size_t>(q)] =
            base[s] + surfaces[s].edge_vertex[static_cast<size_t>(4 * e.axis + kRingLocalEdge[q])];
      }
      Polygon poly;
      for (int q = 0; q < 4; ++q)
        if (ring[static_cast<size_t>(q)] != ring[static_cast<size_t>((q + 3) % 4)])
          poly.v[static_cast<size_t>(poly.n++)] = ring[static_cast<size_t>(q)];
      if (poly.n < 3) {
        poly.v = ring;  // cannot happen on a balanced octree; the manifold check flags it
        poly.n = 4;
      }
      if (!e.start_inside) std::reverse(poly.v.begin(), poly.v.begin() + poly.n);
      poly.outward = Vec3::Zero();
      poly.outward[e.axis] = e.start_inside ? 1.0 : -1.0;
      polygons.push_back(poly);
    }
    const std::size_t minimal_edge_count = edges.size();
    std::vector<MinimalEdge>().swap(edges);

    // A polygon that no diagonal splits into triangles facing its edge's outward direction is a
    // fold (minimisers pulled apart by sharp or noisy data): its vertices go back to their mass
    // points, repeated while anything changes.
    for (int fold_round = 0; fold_round < tol::kDcFoldRounds; ++fold_round) {
      std::int64_t changed = 0;
      for (const Polygon& p : polygons) {
        if (facing_split(points, p) >= 0) continue;
        for (int k = 0; k < p.n; ++k) {
          const size_t v = static_cast<size_t>(p.v[static_cast<size_t>(k)]);
          if (points[v] != mass[v]) {
            points[v] = mass[v];
            ++changed;
          }
        }
      }
      local.reverted_vertices += changed;
      if (changed == 0) break;
    }
    std::vector<Vec3>().swap(mass);

    // Faces: quads kept or split along the better facing diagonal (avoiding an existing edge).
    Faces faces;
    std::unordered_set<std::uint64_t> polygon_edges;
    if (!options.quads) {
      polygon_edges.reserve(4 * polygons.size());
      for (const Polygon& p : polygons)
        for (int k = 0; k < p.n; ++k)
          polygon_edges.insert(
              edge_key(p.v[static_cast<size_t>(k)], p.v[static_cast<size_t>((k + 1) % p.n)]));
    }
    for (const Polygon& p : polygons) {
      const auto& v = p.v;
      if (p.n == 3 || options.quads) {
        faces.add(v.data(), p.n);
        continue;
      }
      bool split02 = facing_split(points, p) != 1;
      const bool has02 = polygon_edges.count(edge_key(v[0], v[2])) != 0;
      const bool has13 = polygon_edges.count(edge_key(v[1], v[3])) != 0;
      if (split02 && has02 && !has13) split02 = false;
      if (!split02 && has13 && !has02) split02 = true;
      polygon_edges.insert(split02 ? edge_key(v[0], v[2]) : edge_key(v[1], v[3]));
      if (split02) {
        const std::int32_t t1[3] = {v[0], v[1], v[2]}, t2[3] = {v[0], v[2], v[3]};
        faces.add(t1, 3);
        faces.add(t2, 3);
      } else {
        const std::int32_t t1[3] = {v[1], v[2], v[3]}, t2[3] = {v[1], v[3], v[0]};
        faces.add(t1, 3);
        faces.add(t2, 3);
      }
    }
    // Freed before the checks (the intersection test's grid is the round's peak).
    std::unordered_set<std::uint64_t>().swap(polygon_edges);
    std::vector<Polygon>().swap(polygons);

    local.seconds_faces += seconds_since(t0);
    t0 = Clock::now();
    const std::vector<std::int32_t> bad = bad_vertices(faces, vertex_count);
    local.seconds_check += seconds_since(t0);
    auto coarse = [&](std::int32_t v) {
      return tree.leaf_level(static_cast<size_t>(owner[static_cast<size_t>(v)])) <
             tree.voxel_level();
    };
    std::vector<std::size_t> split;
    bool by_intersection = false;
    if (bad.empty() && round < kMaxRepairRounds && options.split_far_leaves &&
        options.octree.distance_tol > 0.0) {
      // Coarse leaves whose vertex or one of whose faces' centroids is beyond distance_tol.
      t0 = Clock::now();
      const double tol = options.octree.distance_tol;
      std::vector<char> far_vertex(vertex_count, 0), far_face(faces.size(), 0);
      tbb::parallel_for(size_t{0}, vertex_count, [&](size_t v) {
        if (coarse(static_cast<std::int32_t>(v)) &&
            !(isosurface_distance_bound(field, options.iso, points[v], tol) <= tol))
          far_vertex[v] = 1;
      });
      tbb::parallel_for(size_t{0}, faces.size(), [&](size_t f) {
        const int b = faces.start[f], n = faces.start[f + 1] - b;
        Vec3 c = Vec3::Zero();
        bool any_coarse = false;
        for (int k = 0; k < n; ++k) {
          const std::int32_t v = faces.corner[static_cast<size_t>(b + k)];
          c += points[static_cast<size_t>(v)];
          any_coarse = any_coarse || coarse(v);
        }
        if (any_coarse &&
            !(isosurface_distance_bound(field, options.iso, c / n, tol) <= tol))
          far_face[f] = 1;
      });
      for (size_t v = 0; v < vertex_count; ++v)
        if (far_vertex[v]) split.push_back(static_cast<size_t>(owner[v]));
      for (size_t f = 0; f < faces.size(); ++f) {
        if (!far_face[f]) continue;
        for (int k = faces.start[f]; k < faces.start[f + 1]; ++k) {
          const std::int32_t v = faces.corner[static_cast<size_t>(k)];
          if (coarse(v)) split.push_back(static_cast<size_t>(owner[static_cast<size_t>(v)]));
        }
      }
      local.seconds_check += seconds_since(t0);
      if (!split.empty()) ++local.distance_rounds;
    }
    if (bad.empty() && split.empty() && round < kMaxRepairRounds &&
        options.split_intersecting_leaves) {
      // Once the distance rule is met: coarse leaves owning a corner of two faces that intersect
      // (exact test) are split, since finer leaves follow the surface more closely; pairs among
      // voxel leaves stay.
      t0 = Clock::now();
      Mesh tri_mesh;
      tri_mesh.points = points;
      std::vector<std::int32_t> face_of;  // triangle -> face
      for (size_t f = 0; f < faces.size(); ++f) {
        const std::int32_t* c = faces.corner.data() + faces.start[f];
        if (faces.start[f + 1] - faces.start[f] == 3) {
          tri_mesh.tris.add({c[0], c[1], c[2]});
          face_of.push_back(static_cast<std::int32_t>(f));
        } else {
          // Quads (options.quads): both splits, so either way of triangulating them is tested.
          for (const std::array<std::int32_t, 3>& t :
               {std::array<std::int32_t, 3>{c[0], c[1], c[2]}, {c[0], c[2], c[3]},
                {c[0], c[1], c[3]}, {c[1], c[2], c[3]}}) {
            tri_mesh.tris.add(t);
            face_of.push_back(static_cast<std::int32_t>(f));
          }
        }
      }
      const SelfIntersection si = find_self_intersections(tri_mesh, std::size_t{1} << 20);
      for (const auto& [a, b] : si.examples) {
        const std::int32_t fa = face_of[static_cast<size_t>(a)];
        const std::int32_t fb = face_of[static_cast<size_t>(b)];
        if (fa == fb) continue;  // the two splits of one quad
        for (const std::int32_t f : {fa, fb}) {
          const size_t g = static_cast<size_t>(f);
          for (int k = faces.start[g]; k < faces.start[g + 1]; ++k) {
            const std::int32_t v = faces.corner[static_cast<size_t>(k)];
            if (coarse(v)) split.push_back(static_cast<size_t>(owner[static_cast<size_t>(v)]));
          }
        }
      }
      local.seconds_check += seconds_since(t0);
      if (!split.empty()) ++local.intersection_rounds;
      by_intersection = true;
    }
    if (!split.empty()) {
      std::sort(split.begin(), split.end());
      split.erase(std::unique(split.begin(), split.end()), split.end());
      (by_intersection ? local.intersection_leaves : local.distance_leaves) +=
          static_cast<std::int64_t>(split.size());
      t0 = Clock::now();
      stash_surfaces();
      tree.refine(split);
      local.seconds_repair += seconds_since(t0);
      continue;
    }
    if (bad.empty() || round >= kMaxRepairRounds) {
      if (!bad.empty()) {
        throw MeshingError("adaptive dual contouring: " + std::to_string(bad.size()) +
                           " vertices remain non-manifold after " + std::to_string(round) +
                           " rounds of refinement");
      }
      local.leaves = static_cast<std::int64_t>(tree.leaf_count());
      local.surface_leaves = static_cast<std::int64_t>(surface_leaves.size());
      local.minimal_edges = static_cast<std::int64_t>(minimal_edge_count);
      local.surface_leaves_per_level.fill(0);
      for (size_t l : surface_leaves)
        ++local.surface_leaves_per_level[static_cast<size_t>(tree.leaf_level(l))];
      local.octree = tree.stats();
      if (map != nullptr) {
        map->leaf_slot = std::move(slot);
        map->surfaces = std::move(surfaces);
        map->first_vertex.assign(base.begin(), base.end() - 1);
        map->tree = std::move(tree_owner);
      }
      final_points = std::move(points);
      final_faces = std::move(faces);
      break;
    }

    // Split the leaf of each bad vertex; at the voxel level, the coarser leaves around it.
    std::unordered_set<std::int32_t> bad_set(bad.begin(), bad.end());
    for (std::int32_t v : bad) {
      const size_t l = static_cast<size_t>(owner[static_cast<size_t>(v)]);
      if (tree.leaf_level(l) < tree.voxel_level()) split.push_back(l);
    }
    for (size_t f = 0; f < faces.size(); ++f) {
      bool touches = false;
      for (int k = faces.start[f]; k < faces.start[f + 1]; ++k)
        if (bad_set.count(faces.corner[static_cast<size_t>(k)]) &&
            tree.leaf_level(static_cast<size_t>(
                owner[static_cast<size_t>(faces.corner[static_cast<size_t>(k)])])) ==
                tree.voxel_level())
          touches = true;
      if (!touches) continue;
      for (int k = faces.start[f]; k < faces.start[f + 1]; ++k) {
        const size_t l =
            static_cast<size_t>(owner[static_cast<size_t>(faces.corner[static_cast<size_t>(k)])]);
        if (tree.leaf_level(l) < tree.voxel_level()) split.push_back(l);
      }
    }
    std::sort(split.begin(), split.end());
    split.erase(std::unique(split.begin(), split.end()), split.end());
    if (split.empty()) {
      const Vec3 at = grid.to_physical(points[static_cast<size_t>(bad.front())]);
      std::ostringstream msg;
      msg << "adaptive dual contouring: " << bad.size()
          << " vertices among voxel-level leaves are not manifold (first at " << at.transpose()
          << " mm)";
      throw MeshingError(msg.str());
    }
    ++local.repair_rounds;
    local.repaired_leaves += static_cast<std::int64_t>(split.size());
    t0 = Clock::now();
    stash_surfaces();
    tree.refine(split);
    local.seconds_repair += seconds_since(t0);
  }
  // The octree and the leaf surfaces are not needed any more: freed before the collapse.
  tree_owner.reset();
  cache = {};
  flips = {};

  std::vector<Vec3>& points = final_points;
  Faces& faces = final_faces;
  if (options.collapse_tol > 0.0 && !options.quads) {
    std::vector<std::array<std::int32_t, 3>> tris(faces.size());
    for (size_t f = 0; f < faces.size(); ++f)
      for (int k = 0; k < 3; ++k)
        tris[f][static_cast<size_t>(k)] = faces.corner[static_cast<size_t>(faces.start[f] + k)];
    faces = Faces();
    CollapseOptions co;
    co.tolerance = options.collapse_tol;
    collapse_edges(field, options.iso, co, points, tris, &local.collapse);
    for (const auto& t : tris) faces.add(t.data(), 3);
  }
  Mesh mesh;
  mesh.points.resize(points.size());
  for (size_t v = 0; v < points.size(); ++v) mesh.points[v] = grid.to_physical(points[v]);
  const bool mirror = grid.direction.determinant() < 0.0;
  for (size_t f = 0; f < faces.size(); ++f) {
    const std::int32_t* c = faces.corner.data() + faces.start[f];
    if (faces.start[f + 1] - faces.start[f] == 3) {
      mesh.tris.add(mirror ? std::array<std::int32_t, 3>{c[0], c[2], c[1]}
                           : std::array<std::int32_t, 3>{c[0], c[1], c[2]});
    } else {
      mesh.quads.add(mirror ? std::array<std::int32_t, 4>{c[0], c[3], c[2], c[1]}
                            : std::array<std::int32_t, 4>{c[0], c[1], c[2], c[3]});
    }
  }
  local.vertices = static_cast<std::int64_t>(mesh.points.size());
  local.triangles = static_cast<std::int64_t>(mesh.tris.size());
  local.quads = static_cast<std::int64_t>(mesh.quads.size());
  if (stats != nullptr) *stats = local;
  return mesh;
}

}  // namespace octomesh
