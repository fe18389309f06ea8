// Uniform dual hexahedra at a starting octree level (seeds/003 steps 1 and 3).
#include "hexmesh/hexahedralize.h"
#include "hexmesh/hex_lattice.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/errors.h"
#include "octree/hermite.h"
#include "octree/octree.h"
#include "octree/qef.h"
#include "quality/hex_improve.h"
#include "quality/validate.h"

namespace octomesh {

namespace hexdetail {


std::int64_t count_failures(const Sampler& s, int depth, int level) {
  const std::int64_t h = std::int64_t{1} << (depth - level);
  const std::int64_t half = h / 2;
  Index3 cells;
  for (int a = 0; a < 3; ++a) cells[a] = s.dims()[a] / h + 1;
  std::int64_t failures = 0;
  for (std::int64_t k = 0; k < cells[2]; ++k) {
    for (std::int64_t j = 0; j < cells[1]; ++j) {
      for (std::int64_t i = 0; i < cells[0]; ++i) {
        // Signs of the 3 x 3 x 3 lattice of the cell at level + 1.
        bool sg[3][3][3];
        for (int c = 0; c < 3; ++c)
          for (int b = 0; b < 3; ++b)
            for (int a = 0; a < 3; ++a)
              sg[a][b][c] = s.region_octree(i * h + a * half, j * h + b * half, k * h + c * half);
        bool fail = false;
        for (int c = 0; c < 3 && !fail; ++c) {
          for (int b = 0; b < 3 && !fail; ++b) {
            for (int a = 0; a < 3 && !fail; ++a) {
              if (a != 1 && b != 1 && c != 1) continue;  // a corner of the coarse cell
              // The element holding the middle vertex: its odd coordinates range over {0, 2}.
              const int a0 = a == 1 ? 0 : a, a1 = a == 1 ? 2 : a;
              const int b0 = b == 1 ? 0 : b, b1 = b == 1 ? 2 : b;
              const int c0 = c == 1 ? 0 : c, c1 = c == 1 ? 2 : c;
              bool shared = false;
              for (int z = c0; z <= c1 && !shared; z += 2)
                for (int y = b0; y <= b1 && !shared; y += 2)
                  for (int x = a0; x <= a1 && !shared; x += 2)
                    if (sg[x][y][z] == sg[a][b][c]) shared = true;
              if (!shared) fail = true;
            }
          }
        }
        if (fail) ++failures;
      }
    }
  }
  return failures;
}

// Cube configurations (corner k = (k & 1, k >> 1 & 1, k >> 2 & 1)) whose dual vertex or edges
// would be pinched: a face with its region corners on one diagonal only, or region / non-region
// corners not connected through the cube's edges.
std::array<bool, 256> pinched_configurations() {
  static constexpr int kFaces[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                       {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  std::array<bool, 256> bad{};
  for (int cfg = 0; cfg < 256; ++cfg) {
    bool pinched = false;
    for (const auto& f : kFaces) {
      const bool s0 = cfg >> f[0] & 1, s1 = cfg >> f[1] & 1, s2 = cfg >> f[2] & 1,
                 s3 = cfg >> f[3] & 1;
      if (s0 == s2 && s1 == s3 && s0 != s1) pinched = true;
    }
    for (int side = 0; side < 2 && !pinched; ++side) {
      int members = 0, first = -1;
      for (int k = 0; k < 8; ++k) {
        if ((cfg >> k & 1) == side) {
          ++members;
          if (first < 0) first = k;
        }
      }
      if (members == 0) continue;
      int reached = 1 << first, grow = 1;
      while (grow) {
        grow = 0;
        for (int k = 0; k < 8; ++k) {
          if (!(reached >> k & 1)) continue;
          for (int bit = 1; bit < 8; bit <<= 1) {
            const int n = k ^ bit;
            if ((cfg >> n & 1) == side && !(reached >> n & 1)) {
              reached |= 1 << n;
              grow = 1;
            }
          }
        }
      }
      int count = 0;
      for (int k = 0; k < 8; ++k) count += reached >> k & 1;
      if (count != members) pinched = true;
    }
    // A twisted configuration (as {0, 1, 3, 4}): the quads around the dual vertex face both ways
    // along one axis, so no direction points into the region from all of them and the boundary
    // layer of pillow() could not be made valid there.
    bool facing[3][2] = {{false, false}, {false, false}, {false, false}};
    for (int k = 0; k < 8; ++k) {
      if (!(cfg >> k & 1)) continue;
      for (int a = 0; a < 3; ++a) {
        const int n = k ^ (1 << a);
        if (!(cfg >> n & 1)) facing[a][n >> a & 1] = true;
      }
    }
    for (int a = 0; a < 3; ++a)
      if (facing[a][0] && facing[a][1]) pinched = true;
    bad[static_cast<size_t>(cfg)] = pinched;
  }
  return bad;
}


Lattice make_lattice(const Sampler& s, std::int64_t h) {
  Lattice lat;
  lat.h = h;
  for (int a = 0; a < 3; ++a) lat.n[a] = s.dims()[a] / h + 2;
  const size_t total = static_cast<size_t>(lat.n[0] * lat.n[1] * lat.n[2]);
  lat.region.assign(total, 0);
  lat.fixable.assign(total, 0);
  for (std::int64_t k = 0; k < lat.n[2]; ++k)
    for (std::int64_t j = 0; j < lat.n[1]; ++j)
      for (std::int64_t i = 0; i < lat.n[0]; ++i) {
        const Index3 idx = lat.index_of(i, j, k);
        lat.fixable[lat.id(i, j, k)] = s.in_image(idx);
        lat.region[lat.id(i, j, k)] = s.region(idx);
      }
  return lat;
}

// Adds grid vertices to the region until no face or cell is pinched; returns how many.
std::int64_t remove_pinches(Lattice& lat) {
  static const std::array<bool, 256> bad = pinched_configurations();
  std::int64_t added = 0;
  auto grow = [&](size_t v) {
    if (!lat.region[v] && lat.fixable[v]) {
      lat.region[v] = 1;
      ++added;
      return true;
    }
    return false;
  };
  const std::int64_t dx = 1, dy = lat.n[0], dz = lat.n[0] * lat.n[1];
  const std::int64_t off[8] = {0, dx, dy, dx + dy, dz, dx + dz, dy + dz, dx + dy + dz};
  for (bool changed = true; changed;) {
    changed = false;
    for (std::int64_t k = 0; k + 1 < lat.n[2]; ++k)
      for (std::int64_t j = 0; j + 1 < lat.n[1]; ++j)
        for (std::int64_t i = 0; i + 1 < lat.n[0]; ++i) {
          const size_t base = lat.id(i, j, k);
          int cfg = 0;
          for (int c = 0; c < 8; ++c) cfg |= lat.region[base + static_cast<size_t>(off[c])] << c;
          if (!bad[static_cast<size_t>(cfg)]) continue;
          for (int c = 0; c < 8; ++c)
            if (grow(base + static_cast<size_t>(off[c]))) changed = true;
        }
  }
  return added;
}


CellBox cell_box(const Lattice& lat, const Index3& dims, std::int64_t i, std::int64_t j,
                 std::int64_t k) {
  const Index3 lo = lat.index_of(i, j, k);
  CellBox b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = static_cast<double>(std::clamp<std::int64_t>(lo[a], 0, dims[a] - 1));
    b.hi[a] = static_cast<double>(std::clamp<std::int64_t>(lo[a] + lat.h, 0, dims[a] - 1));
  }
  return b;
}

// QEF point of a boundary cell from the Hermite data of the voxel edges inside it.
Vec3 boundary_point(const Sampler& s, const Lattice& lat, std::int64_t ci, std::int64_t cj,
                    std::int64_t ck, const CellBox& box) {
  const Index3 lo = lat.index_of(ci, cj, ck);
  Qef qef;
  for (int axis = 0; axis < 3; ++axis) {
    const int b = (axis + 1) % 3, c = (axis + 2) % 3;
    for (std::int64_t u = 0; u <= lat.h; ++u) {
      for (std::int64_t w = 0; w <= lat.h; ++w) {
        for (std::int64_t t = 0; t < lat.h; ++t) {
          Index3 v0;
          v0[axis] = lo[axis] + t;
          v0[b] = lo[b] + u;
          v0[c] = lo[c] + w;
          Index3 v1 = v0;
          v1[axis] += 1;
          const bool in0 = s.in_image(v0), in1 = s.in_image(v1);
          if (!in0 && !in1) continue;
          const bool r0 = s.region(v0), r1 = s.region(v1);
          if (r0 == r1) continue;
          if (in0 && in1) {
            const HermiteSample hs =
                edge_crossing(s.field(), v0, axis, s.at(v0), s.at(v1), s.iso());
            qef.add(hs.point, hs.normal);
          } else {
            // The image border closes the region: a plane through the in-image end.
            const Index3& inner = in0 ? v0 : v1;
            Vec3 n = Vec3::Zero();
            n[axis] = 1.0;
            qef.add(Vec3(static_cast<double>(inner[0]), static_cast<double>(inner[1]),
                         static_cast<double>(inner[2])),
                    n);
          }
        }
      }
    }
  }
  const Vec3 size = box.hi - box.lo;
  const Vec3 qlo = box.lo + tol::kHexCellMargin * size, qhi = box.hi - tol::kHexCellMargin * size;
  if (qef.count() == 0) {
    // The region was changed by remove_pinches: the mass point of the cell's sign-change edges.
    static constexpr int kEdges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                          {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
    for (const auto& e : kEdges) {
      const auto corner = [&](int k) {
        return lat.region[lat.id(ci + (k & 1), cj + (k >> 1 & 1), ck + (k >> 2 & 1))];
      };
      if (corner(e[0]) == corner(e[1])) continue;
      Vec3 m;
      for (int a = 0; a < 3; ++a) {
        const double x0 = static_cast<double>(lo[a] + ((e[0] >> a & 1) ? lat.h : 0));
        const double x1 = static_cast<double>(lo[a] + ((e[1] >> a & 1) ? lat.h : 0));
        m[a] = std::clamp(0.5 * (x0 + x1), box.lo[a], box.hi[a]);
      }
      qef.add(m, Vec3::Zero());
    }
  }
  return qef.solve(qlo, qhi).x;
}

constexpr int kHexCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                  {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};

void place_points(Mesh& mesh, const GridGeometry& geom, const std::vector<Vec3>& centre,
                  const std::vector<Vec3>& qef_point, const std::vector<char>& boundary,
                  const HexOptions& options, HexStats& st) {
  const Mat3 frame = geom.direction * geom.spacing.asDiagonal();
  const bool flip = frame.col(0).dot(frame.col(1).cross(frame.col(2))) < 0;
  if (flip) {
    for (auto& hex : mesh.hexes.cells)
      hex = {hex[0], hex[3], hex[2], hex[1], hex[4], hex[7], hex[6], hex[5]};
  }

  // Positions: QEF points, pulled toward the cell centres where a hex is invalid.
  const size_t np = centre.size();
  std::vector<double> t(np, options.centres_only ? 0.0 : options.point_fraction);
  std::vector<int> halvings(np, 0);
  mesh.points.resize(np);
  auto place = [&](size_t p) {
    mesh.points[p] = geom.to_physical(centre[p] + t[p] * (qef_point[p] - centre[p]));
  };
  for (size_t p = 0; p < np; ++p) place(p);
  constexpr int kMaxHalvings = 6;
  std::vector<char> touched(np, 0);
  for (int round = 0;; ++round) {
    std::int64_t invalid = 0;
    std::vector<size_t> moved;
    for (const auto& hex : mesh.hexes.cells) {
      std::array<Vec3, 8> p;
      for (int c = 0; c < 8; ++c) p[c] = mesh.points[static_cast<size_t>(hex[c])];
      if (hex_scaled_jacobian9(p) > tol::kHexValidScaledJacobian) continue;
      ++invalid;
      for (std::int32_t v : hex) {
        const size_t pv = static_cast<size_t>(v);
        if (!boundary[pv] || t[pv] == 0.0 || touched[pv] == round + 1) continue;
        touched[pv] = static_cast<char>(round + 1);
        t[pv] = ++halvings[pv] >= kMaxHalvings ? 0.0 : 0.5 * t[pv];
        moved.push_back(pv);
      }
    }
    if (invalid == 0) break;
    if (moved.empty() || round > 4 * kMaxHalvings) {
      throw MeshingError("hexahedralize: " + std::to_string(invalid) +
                         " hexes stay invalid with their points at the cell centres");
    }
    for (size_t pv : moved) place(pv);
  }
  for (size_t p = 0; p < np; ++p)
    st.untangled_points += t[p] < (options.centres_only ? 0.0 : options.point_fraction) && boundary[p];
  mesh.point_tags.assign(np, 0);
  for (size_t p = 0; p < np; ++p)
    if (boundary[p]) mesh.point_tags[p] = kTagBoundary;
}

// Throws InputError for the options every hex mesher checks; returns the voxel level.
int check_hex_options(const GridField& field, const HexOptions& options) {
  if (!std::isfinite(options.iso)) {
    throw InputError("--iso " + std::to_string(options.iso) + ": accepted a finite number");
  }
  const GridGeometry& geom = field.geometry();
  const int depth = octree_voxel_level(geom);
  if (options.level < -1 || options.level > depth) {
    throw InputError("--level " + std::to_string(options.level) +
                     ": accepted -1 (automatic) or 0 to " + std::to_string(depth) +
                     " (the voxel level of this grid)");
  }
  if (!(options.point_fraction >= 0 && options.point_fraction <= 1)) {
    throw InputError("point_fraction " + std::to_string(options.point_fraction) +
                     ": accepted [0, 1]");
  }
  if (options.max_cell_voxels < 1) {
    throw InputError("max_cell_voxels " + std::to_string(options.max_cell_voxels) +
                     ": accepted >= 1");
  }
  return depth;
}

int choose_level(const Sampler& s, int depth, const HexOptions& options, HexStats& st) {
  int level = options.level;
  if (level < 0) {
    level = depth;
    while (level > 0 && (std::int64_t{1} << (depth - level + 1)) <= options.max_cell_voxels) {
      const std::int64_t f = count_failures(s, depth, level - 1);
      st.coarser_failures = f;
      if (f != 0) break;
      --level;
      st.coarser_failures = -1;
    }
  } else if (level > 0) {
    st.coarser_failures = count_failures(s, depth, level - 1);
  }
  st.level = level;
  st.cell_voxels = std::int64_t{1} << (depth - level);
  return level;
}

}  // namespace hexdetail

using namespace hexdetail;

std::int64_t sign_test_failures(const GridField& field, double iso, int level) {
  const int depth = octree_voxel_level(field.geometry());
  if (level < 0 || level >= depth) {
    throw InputError("sign test level " + std::to_string(level) + ": accepted 0 to " +
                     std::to_string(depth - 1) + " (one below the voxel level " +
                     std::to_string(depth) + ")");
  }
  const Sampler s(field, iso, false);
  return count_failures(s, depth, level);
}

Mesh hexahedralize(const GridField& field, const HexOptions& options, HexStats* stats) {
  if (options.adaptive) return hexahedralize_adaptive(field, options, stats);
  const auto start = std::chrono::steady_clock::now();
  const GridGeometry& geom = field.geometry();
  const int depth = check_hex_options(field, options);
  HexStats local;
  HexStats& st = stats ? *stats : local;
  st = HexStats{};
  st.voxel_level = depth;
  const Sampler s(field, options.iso, options.exterior);

  const int level = choose_level(s, depth, options, st);
  const std::int64_t h = st.cell_voxels;

  Lattice lat = make_lattice(s, h);
  st.manifold_fixes = remove_pinches(lat);

  // Cell points: ids for every cell with a region corner.
  const Index3 nc{lat.n[0] - 1, lat.n[1] - 1, lat.n[2] - 1};
  auto cell_id = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<size_t>(i + nc[0] * (j + nc[1] * k));
  };
  std::vector<std::int32_t> point_of_cell(static_cast<size_t>(nc[0] * nc[1] * nc[2]), -1);
  std::vector<Vec3> qef_point, centre;
  std::vector<char> boundary;
  for (std::int64_t k = 0; k < nc[2]; ++k)
    for (std::int64_t j = 0; j < nc[1]; ++j)
      for (std::int64_t i = 0; i < nc[0]; ++i) {
        int in = 0;
        for (const auto& c : kHexCorner) in += lat.region[lat.id(i + c[0], j + c[1], k + c[2])];
        if (in == 0) continue;
        const CellBox box = cell_box(lat, s.dims(), i, j, k);
        point_of_cell[cell_id(i, j, k)] = static_cast<std::int32_t>(centre.size());
        centre.push_back(0.5 * (box.lo + box.hi));
        boundary.push_back(in < 8);
        qef_point.push_back(in < 8 && !options.centres_only ? boundary_point(s, lat, i, j, k, box)
                                                            : centre.back());
      }
  st.boundary_cells = std::count(boundary.begin(), boundary.end(), 1);

  Mesh mesh;
  for (std::int64_t k = 1; k + 1 < lat.n[2]; ++k)
    for (std::int64_t j = 1; j + 1 < lat.n[1]; ++j)
      for (std::int64_t i = 1; i + 1 < lat.n[0]; ++i) {
        if (!lat.region[lat.id(i, j, k)]) continue;
        std::array<std::int32_t, 8> hex;
        for (int c = 0; c < 8; ++c)
          hex[c] = point_of_cell[cell_id(i - 1 + kHexCorner[c][0], j - 1 + kHexCorner[c][1],
                                         k - 1 + kHexCorner[c][2])];
        mesh.hexes.add(hex);
      }
  st.region_vertices = static_cast<std::int64_t>(mesh.hexes.size());
  if (mesh.hexes.empty()) {
    throw MeshingError(std::string("hexahedralize: no grid vertex of level ") +
                       std::to_string(level) + " is " +
                       (options.exterior ? "below" : "at or above") + " iso " +
                       std::to_string(options.iso) + ": no hex");
  }
  place_points(mesh, geom, centre, qef_point, boundary, options, st);
  st.hexes = static_cast<std::int64_t>(mesh.hexes.size());
  st.points = static_cast<std::int64_t>(mesh.points.size());
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return mesh;
}

Mesh hexahedralize_pillowed(const GridField& field, const HexOptions& options,
                            const PillowOptions& pillow_options, HexStats* stats,
                            PillowStats* pillow_stats, bool* from_boxes) {
  if (from_boxes) *from_boxes = false;
  HexStats local_hex;
  HexStats& hs = stats ? *stats : local_hex;
  PillowStats local_pillow;
  PillowStats& ps = pillow_stats ? *pillow_stats : local_pillow;
  if (!options.centres_only) {
    try {
      return pillow(hexahedralize(field, options, &hs), pillow_options, nullptr, &ps);
    } catch (const MeshingError&) {
      // Fall through to the boxes.
    }
  }
  if (from_boxes) *from_boxes = true;
  HexOptions boxes = options;
  boxes.centres_only = true;
  return pillow(hexahedralize(field, boxes, &hs), pillow_options, nullptr, &ps);
}

HexImproveOptions hex_fit_options(const GridGeometry& geometry) {
  HexImproveOptions o;
  o.surface_tolerance = tol::kHexSurfaceToleranceVoxels * geometry.spacing.minCoeff();
  o.fit_iterations = 10;
  o.accept_floor = 0.3;
  o.feature_angle_deg = 180.0;
  o.optimise_below = 0.7;
  o.approach_rounds = 3;
  o.approach_floor = 0.4;
  return o;
}

SurfaceProjector isosurface_projector(const GridField& field, double iso) {
  const GridField* f = &field;
  return [f, iso](const Vec3& x) -> Vec3 {
    const GridGeometry& g = f->geometry();
    const Vec3 start = g.to_index(x);
    Vec3 p = start;
    for (int it = 0; it < 12; ++it) {
      const double r = f->value(p) - iso;
      const Vec3 grad = f->gradient(p);
      const double gg = grad.squaredNorm();
      if (!(gg > 0) || !std::isfinite(gg)) break;
      if (std::abs(r) / std::sqrt(gg) < tol::kHexProjectionTolerance) return g.to_physical(p);
      Vec3 step = r * grad / gg;
      const double len = step.norm();
      if (len > 1.0) step /= len;
      p -= step;
      if ((p - start).norm() > 2.0) break;
    }
    const double r = f->value(p) - iso;
    const Vec3 grad = f->gradient(p);
    if (grad.squaredNorm() > 0 && std::abs(r) / grad.norm() < 1e3 * tol::kHexProjectionTolerance &&
        (p - start).norm() <= 2.0) {
      return g.to_physical(p);
    }
    return x;
  };
}

}  // namespace octomesh

namespace octomesh {

namespace {

// Where the Newton walk of isosurface_projector lands from p (index coordinates), if it
// converges within two voxels.
bool newton_landing(const GridField& f, double iso, const Vec3& start, Vec3* out) {
  Vec3 p = start;
  for (int it = 0; it < 12; ++it) {
    const double r = f.value(p) - iso;
    const Vec3 grad = f.gradient(p);
    const double gg = grad.squaredNorm();
    if (!(gg > 0) || !std::isfinite(gg)) return false;
    if (std::abs(r) / std::sqrt(gg) < tol::kHexProjectionTolerance) {
      *out = p;
      return true;
    }
    Vec3 step = r * grad / gg;
    const double len = step.norm();
    if (len > 1.0) step /= len;
    p -= step;
    if ((p - start).norm() > 2.0) return false;
  }
  const double r = f.value(p) - iso;
  const Vec3 grad = f.gradient(p);
  if (grad.squaredNorm() > 0 && std::abs(r) / grad.norm() < 1e3 * tol::kHexProjectionTolerance &&
      (p - start).norm() <= 2.0) {
    *out = p;
    return true;
  }
  return false;
}

// The nearest point (by metric) among the crossings of the isosurface on the sample edges of
// the box of (2 r)^3 samples around p (index coordinates; from floor(p) - (r - 1) to
// floor(p) + r): each crossing is on the isosurface (secant steps on field.value along the
// edge, kept in the bracket; exact in one step for trilinear data). False when no edge of the
// box crosses.
template <class Metric>
bool nearest_edge_crossing(const GridField& f, double iso, const Vec3& p, int r, Metric&& metric,
                           Vec3* out, double* best) {
  const Index3& dims = f.geometry().dims;
  Index3 lo;
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(p[a])) return false;
    lo[a] = static_cast<std::int64_t>(std::floor(p[a])) - (r - 1);
  }
  const int n = 2 * r;
  std::vector<float> s(static_cast<size_t>(n * n * n));
  std::vector<char> in(s.size());
  auto at = [n](int a, int b, int c) { return static_cast<size_t>(a + n * (b + n * c)); };
  for (int c = 0; c < n; ++c)
    for (int b = 0; b < n; ++b)
      for (int a = 0; a < n; ++a) {
        const std::int64_t i = lo[0] + a, j = lo[1] + b, k = lo[2] + c;
        const bool inside =
            i >= 0 && j >= 0 && k >= 0 && i < dims[0] && j < dims[1] && k < dims[2];
        in[at(a, b, c)] = inside;
        s[at(a, b, c)] = inside ? f.sample(i, j, k) : 0.0f;
      }
  bool found = false;
  *best = std::numeric_limits<double>::infinity();
  for (int axis = 0; axis < 3; ++axis) {
    for (int c = 0; c < n; ++c)
      for (int b = 0; b < n; ++b)
        for (int a = 0; a < n; ++a) {
          int e[3] = {a, b, c};
          if (e[axis] == n - 1) continue;
          int g[3] = {a, b, c};
          ++g[axis];
          if (!in[at(a, b, c)] || !in[at(g[0], g[1], g[2])]) continue;
          const double v0 = s[at(a, b, c)] - iso, v1 = s[at(g[0], g[1], g[2])] - iso;
          if ((v0 >= 0) == (v1 >= 0) || !std::isfinite(v0) || !std::isfinite(v1)) continue;
          const Vec3 x0(static_cast<double>(lo[0] + a), static_cast<double>(lo[1] + b),
                        static_cast<double>(lo[2] + c));
          Vec3 dir = Vec3::Zero();
          dir[axis] = 1.0;
          double t0 = 0.0, t1 = 1.0, f0 = v0, f1 = v1, t = v0 / (v0 - v1);
          for (int it = 0; it < 8; ++it) {
            const double ft = f.value(x0 + t * dir) - iso;
            if (std::abs(ft) < 1e-12 * (std::abs(v0) + std::abs(v1))) break;
            if ((ft >= 0) == (f0 >= 0)) {
              t0 = t;
              f0 = ft;
            } else {
              t1 = t;
              f1 = ft;
            }
            t = t0 + f0 / (f0 - f1) * (t1 - t0);
          }
          const Vec3 q = x0 + t * dir;
          const double m = metric(q);
          if (m < *best) {
            *best = m;
            *out = q;
            found = true;
          }
        }
  }
  return found;
}

// Foot-point refinement: from the surface point q (index coordinates), steps in q's tangent
// plane toward p, each taken back to the surface by the Newton walk, kept while metric falls.
// Every point returned is on the isosurface (q itself or a converged landing).
template <class Metric>
Vec3 refine_foot(const GridField& f, double iso, const Vec3& p, Vec3 q, Metric&& metric,
                 double* value) {
  double best = metric(q);
  for (int it = 0; it < 6 && best > 0; ++it) {
    const Vec3 grad = f.gradient(q);
    const double gn = grad.norm();
    if (!(gn > 0) || !std::isfinite(gn)) break;
    const Vec3 nrm = grad / gn;
    const Vec3 d = p - q;
    const Vec3 t = d - nrm * nrm.dot(d);
    if (t.norm() < 1e-6) break;
    Vec3 r;
    if (!newton_landing(f, iso, q + t, &r)) break;
    const double m = metric(r);
    if (!(m < best - 1e-9)) break;
    best = m;
    q = r;
  }
  *value = best;
  return q;
}

// The smallest metric(candidate) over the surface points found near p (index coordinates): the
// Newton landing and the crossings on the voxel edges of the 4 x 4 x 4 samples around p.
// With `enough` > 0, the edge crossings are not searched when the Newton landing is within
// `enough` (the result is then an upper bound that may be a little above the nearest one).
template <class Metric>
double nearest_surface(const GridField& f, double iso, const Vec3& p, Metric&& metric,
                       double enough = 0.0) {
  double best = std::numeric_limits<double>::infinity();
  Vec3 q;
  if (newton_landing(f, iso, p, &q)) best = metric(q);
  if (best <= enough) return best;
  Vec3 c;
  double m;
  if (nearest_edge_crossing(f, iso, p, 2, metric, &c, &m)) best = std::min(best, m);
  return best;
}

// The searching variant (hex pipeline): the Newton landing; unless it is within `enough`, the
// edge crossings of boxes of 4^3, 8^3, 16^3 samples, growing while the best point is further than
// the radius the box is known to cover; then refine_foot from the best. `unit`: metric units per
// voxel at least (1 in index space, the smallest spacing in mm). The point found is returned in
// *foot (index coordinates; p itself and +infinity when none).
template <class Metric>
double nearest_surface_searching(const GridField& f, double iso, const Vec3& p, Metric&& metric,
                                 double enough, double unit, Vec3* foot) {
  double best = std::numeric_limits<double>::infinity();
  *foot = p;
  Vec3 q;
  if (newton_landing(f, iso, p, &q)) {
    best = metric(q);
    *foot = q;
  }
  if (best <= enough) return best;
  // Each box holds every sample edge within r - 1 voxels of p: a box's nearest crossing is the
  // nearest of all when it is within that radius (or no nearer than the best so far).
  for (int r : {2, 4, 8}) {
    Vec3 c;
    double m;
    const bool found = nearest_edge_crossing(f, iso, p, r, metric, &c, &m);
    if (found && m < best) {
      best = m;
      *foot = c;
    }
    if (best <= unit * (r - 1)) break;
  }
  if (!std::isfinite(best)) return best;
  double refined = best;
  *foot = refine_foot(f, iso, p, *foot, metric, &refined);
  return std::min(best, refined);
}

}  // namespace

SurfaceDistance isosurface_distance(const GridField& field, double iso) {
  const GridField* f = &field;
  return [f, iso](const Vec3& x) -> double {
    const GridGeometry& g = f->geometry();
    return nearest_surface(
        *f, iso, g.to_index(x), [&](const Vec3& q) { return (g.to_physical(q) - x).norm(); },
        0.25 * g.spacing.minCoeff());
  };
}

SurfaceProjector hex_isosurface_projector(const GridField& field, double iso) {
  const GridField* f = &field;
  return [f, iso](const Vec3& x) -> Vec3 {
    const GridGeometry& g = f->geometry();
    const Vec3 p = g.to_index(x);
    Vec3 foot;
    const double d = nearest_surface_searching(
        *f, iso, p, [&](const Vec3& q) { return (g.to_physical(q) - x).norm(); },
        0.5 * g.spacing.minCoeff(), g.spacing.minCoeff(), &foot);
    return std::isfinite(d) ? g.to_physical(foot) : x;
  };
}

SurfaceDistance hex_isosurface_distance(const GridField& field, double iso) {
  const GridField* f = &field;
  return [f, iso](const Vec3& x) -> double {
    const GridGeometry& g = f->geometry();
    Vec3 foot;
    return nearest_surface_searching(
        *f, iso, g.to_index(x), [&](const Vec3& q) { return (g.to_physical(q) - x).norm(); },
        0.25 * g.spacing.minCoeff(), g.spacing.minCoeff(), &foot);
  };
}

BoundaryDistance boundary_distance(const Mesh& mesh, const GridField& field, double iso) {
  BoundaryDistance out;
  const Mesh b = boundary_surface(mesh);
  std::vector<char> on(mesh.points.size(), 0);
  for (const auto& q : b.quads.cells)
    for (auto v : q) on[static_cast<size_t>(v)] = 1;
  double sum = 0.0;
  for (size_t v = 0; v < mesh.points.size(); ++v) {
    if (!on[v]) continue;
    const Vec3 p = field.geometry().to_index(mesh.points[v]);
    Vec3 foot;
    const double d = nearest_surface_searching(
        field, iso, p, [&](const Vec3& q) { return (q - p).norm(); }, 0.0, 1.0, &foot);
    ++out.vertices;
    out.max_voxels = std::max(out.max_voxels, d);
    sum += d;
    if (d > 0.5) ++out.beyond_half_voxel;
  }
  out.mean_voxels = out.vertices > 0 ? sum / static_cast<double>(out.vertices) : 0.0;
  return out;
}

}  // namespace octomesh
