// tet_improve_bench: the tet pipeline of `octomesh tet --iso` (tetrahedralize, then improve_tets
// with the options the CLI uses inside an isosurface: tet_improve_options) on one image or on a block of it, the
// improvement timed (wall and this process's CPU seconds), and the tets left under a dihedral
// angle classified: by boundary faces and boundary vertices, by shape (slivers: two dihedral
// angles near 180 degrees and no short edge; caps: a vertex near its opposite face, a face angle
// near 180; needles and wedges: a short edge), by whether one of their boundary faces is a
// needle triangle; and the boundary vertices left beyond half a voxel of the isosurface.
//
//   tet_improve_bench [IMAGE] --iso 60 [--block I J K N] [--below 10] [--list 20]
//
// --block crops the N^3 samples from (I, J, K) and pads them with one sample of the image's
// minimum on every side, so the block's solid is closed by a real isosurface at the cut.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/errors.h"
#include "hexmesh/hexahedralize.h"
#include "quality/metrics.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tetmesh/tet_improve_options.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"

namespace {

using namespace octomesh;
using Face = std::array<std::int32_t, 3>;
constexpr double kPi = 3.14159265358979323846;


double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

struct FaceHash {
  size_t operator()(const Face& f) const {
    return (static_cast<size_t>(f[0]) * 73856093u) ^ (static_cast<size_t>(f[1]) * 19349663u) ^
           (static_cast<size_t>(f[2]) * 83492791u);
  }
};

Face sorted_face(const std::array<std::int32_t, 4>& t, int skip) {
  Face f;
  int k = 0;
  for (int i = 0; i < 4; ++i)
    if (i != skip) f[static_cast<size_t>(k++)] = t[static_cast<size_t>(i)];
  std::sort(f.begin(), f.end());
  return f;
}

// The smallest angle (degrees) of the triangle.
double min_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const auto angle = [](const Vec3& p, const Vec3& q, const Vec3& r) {
    const Vec3 u = q - p, v = r - p;
    return std::atan2(u.cross(v).norm(), u.dot(v)) * 180.0 / kPi;
  };
  return std::min({angle(a, b, c), angle(b, c, a), angle(c, a, b)});
}

// Dihedral angles (degrees) at the six edges.
std::array<double, 6> dihedrals(const std::array<Vec3, 4>& p) {
  constexpr int e[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
  std::array<double, 6> out;
  for (int k = 0; k < 6; ++k) {
    const int i = e[k][0], j = e[k][1];
    int a = -1, b = -1;
    for (int x = 0; x < 4; ++x)
      if (x != i && x != j) (a < 0 ? a : b) = x;
    const Vec3 axis = (p[static_cast<size_t>(j)] - p[static_cast<size_t>(i)]).normalized();
    Vec3 u = p[static_cast<size_t>(a)] - p[static_cast<size_t>(i)];
    Vec3 v = p[static_cast<size_t>(b)] - p[static_cast<size_t>(i)];
    u -= u.dot(axis) * axis;
    v -= v.dot(axis) * axis;
    out[static_cast<size_t>(k)] = std::atan2(u.cross(v).norm(), u.dot(v)) * 180.0 / kPi;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("tet_improve_bench: octomesh's tet improvement on one image, the bad tets classified");
  std::string path = "/usr/share/mricron/templates/ch2bet.nii.gz";
  double iso = 60.0, below = 10.0;
  int list = 20;
  std::vector<std::int64_t> block;
  app.add_option("image", path, "input image (default: Colin27 ch2bet)");
  app.add_option("--iso", iso, "isovalue (default 60)");
  app.add_option("--block", block, "I J K N: the N^3 block from (I, J, K), padded")->expected(4);
  app.add_option("--below", below, "classify the tets under this dihedral angle (default 10)");
  app.add_option("--list", list, "print this many of the worst tets (default 20)");
  bool fill_voids = false;
  app.add_flag("--fill-voids", fill_voids, "let the cluster collapse fill voids in (default: kept)");
  CLI11_PARSE(app, argc, argv);
  try {
    Volume v = read_volume(path);
    if (!block.empty()) v = crop_padded(v, {block[0], block[1], block[2]}, block[3]);
    const VolumeField field(v);
    const GridGeometry& g = field.geometry();
    const double voxel = g.spacing.minCoeff();
    TetOptions o;
    o.iso = iso;
    const auto t0 = std::chrono::steady_clock::now();
    Mesh m = tetrahedralize(field, o);
    const double mesh_wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // The boundary's topology before improvement (components through shared vertices, Euler
    // characteristic), compared with after below.
    const SurfaceCheck topology_before = check_surface(boundary_surface(m));
    // The options of `octomesh tet` inside an isosurface (tetmesh/tet_improve_options.h).
    TetImproveOptions io = tet_improve_options(field, o);
    io.fill_voids = fill_voids;
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = cpu_seconds();
    const TetImproveStats s = improve_tets(m, io);
    const double improve_wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    const double improve_cpu = cpu_seconds() - c1;

    // The bad tets and their faces; then every tet's faces counted against those.
    const auto corners = [&](const std::array<std::int32_t, 4>& t) {
      return std::array<Vec3, 4>{m.points[static_cast<size_t>(t[0])], m.points[static_cast<size_t>(t[1])],
                                 m.points[static_cast<size_t>(t[2])], m.points[static_cast<size_t>(t[3])]};
    };
    std::vector<std::pair<double, size_t>> bad;
    std::int64_t inverted = 0;
    double worst = 180.0;
    for (size_t t = 0; t < m.tets.size(); ++t) {
      const auto& c = m.tets.cells[t];
      const double d = tet_min_dihedral_checked(m.points[static_cast<size_t>(c[0])],
                                                m.points[static_cast<size_t>(c[1])],
                                                m.points[static_cast<size_t>(c[2])],
                                                m.points[static_cast<size_t>(c[3])]);
      if (!(d > -1.0)) {
        ++inverted;
        continue;
      }
      worst = std::min(worst, d);
      if (d < below) bad.push_back({d, t});
    }
    std::sort(bad.begin(), bad.end());
    std::unordered_map<Face, int, FaceHash> count;
    for (const auto& [d, t] : bad)
      for (int f = 0; f < 4; ++f) count[sorted_face(m.tets.cells[t], f)] = 0;
    for (const auto& c : m.tets.cells)
      for (int f = 0; f < 4; ++f) {
        auto it = count.find(sorted_face(c, f));
        if (it != count.end()) ++it->second;
      }
    const auto on_boundary = [&](std::int32_t id) {
      return static_cast<size_t>(id) < m.point_tags.size() &&
             (m.point_tags[static_cast<size_t>(id)] & kTagBoundary);
    };
    std::map<std::string, std::int64_t> by_short, by_faces, by_verts, by_shape, by_needle;
    std::printf("worst tets (dihedral deg, boundary faces, boundary vertices, shape, edges in voxels "
                "shortest/longest, min face angle of a boundary face, index position):\n");
    int listed = 0;
    for (const auto& [d, t] : bad) {
      const auto& c = m.tets.cells[t];
      const std::array<Vec3, 4> p = corners(c);
      int nf = 0, nv = 0;
      double needle = 180.0;
      for (int f = 0; f < 4; ++f)
        if (count[sorted_face(c, f)] == 1) {
          ++nf;
          const int a = (f + 1) % 4, b = (f + 2) % 4, e = (f + 3) % 4;
          needle = std::min(needle, min_angle(p[static_cast<size_t>(a)], p[static_cast<size_t>(b)],
                                              p[static_cast<size_t>(e)]));
        }
      for (std::int32_t x : c) nv += on_boundary(x);
      double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
      int si = 0, sj = 1;
      for (int i = 0; i < 4; ++i)
        for (int j = i + 1; j < 4; ++j) {
          const double l = (p[static_cast<size_t>(i)] - p[static_cast<size_t>(j)]).norm();
          if (l < lo) {
            si = i;
            sj = j;
          }
          lo = std::min(lo, l);
          hi = std::max(hi, l);
        }
      // The short edge: its ends on the boundary, and on a boundary face of this tet.
      const int ends = on_boundary(c[static_cast<size_t>(si)]) + on_boundary(c[static_cast<size_t>(sj)]);
      bool edge_on_face = false;
      for (int f = 0; f < 4; ++f)
        if (f != si && f != sj && count[sorted_face(c, f)] == 1) edge_on_face = true;
      const std::array<double, 6> da = dihedrals(p);
      const int big = static_cast<int>(std::count_if(da.begin(), da.end(), [](double x) { return x > 150.0; }));
      double face_max = 0.0;  // the largest face angle
      for (int f = 0; f < 4; ++f) {
        const Vec3 &a = p[static_cast<size_t>((f + 1) % 4)], &b = p[static_cast<size_t>((f + 2) % 4)],
                   &e = p[static_cast<size_t>((f + 3) % 4)];
        const auto angle = [](const Vec3& x, const Vec3& y, const Vec3& z) {
          const Vec3 u = y - x, w = z - x;
          return std::atan2(u.cross(w).norm(), u.dot(w)) * 180.0 / kPi;
        };
        face_max = std::max({face_max, angle(a, b, e), angle(b, e, a), angle(e, a, b)});
      }
      const std::string shape = lo < 0.2 * hi     ? "needle/wedge (short edge)"
                                : face_max > 150.0 ? "cap (flat face)"
                                : big >= 3         ? "cap"
                                : big == 2         ? "sliver"
                                                   : "other";
      ++by_faces[std::to_string(nf) + " boundary faces"];
      if (lo < 0.2 * hi)
        ++by_short[std::to_string(ends) + " ends on the boundary" +
                   (edge_on_face ? ", on a boundary face" : "")];
      ++by_verts[std::to_string(nv) + " boundary vertices"];
      ++by_shape[shape];
      ++by_needle[nf == 0      ? "no boundary face"
                  : needle < 5 ? "boundary face angle < 5"
                  : needle < 15 ? "boundary face angle 5-15"
                                : "boundary face angle >= 15"];
      if (listed++ < list) {
        const Vec3 x = g.to_index(0.25 * (p[0] + p[1] + p[2] + p[3]));
        std::printf("  %.4f  %d %d  %-26s %.3f/%.3f  %.2f  (%.1f %.1f %.1f)\n", d, nf, nv,
                    shape.c_str(), lo / voxel, hi / voxel, nf ? needle : -1.0, x[0], x[1], x[2]);
      }
    }
    const auto print = [](const char* what, const std::map<std::string, std::int64_t>& h) {
      std::printf("%s:", what);
      for (const auto& [k, n] : h) std::printf("  %s %lld;", k.c_str(), static_cast<long long>(n));
      std::printf("\n");
    };
    std::printf("tets %zu, inverted %lld, min dihedral %.4f deg, under %g deg %zu\n", m.tets.size(),
                static_cast<long long>(inverted), worst, below, bad.size());
    print("by boundary faces", by_faces);
    print("by boundary vertices", by_verts);
    print("by shape", by_shape);
    print("by boundary triangle", by_needle);
    print("short edges", by_short);
    // Boundary vertices beyond half a voxel.
    const SurfaceDistance dist = isosurface_distance(field, iso);
    std::int64_t nb = 0, beyond = 0;
    double far = 0.0;
    for (size_t x = 0; x < m.points.size(); ++x) {
      if (!on_boundary(static_cast<std::int32_t>(x))) continue;
      ++nb;
      const double dd = dist(m.points[x]) / voxel;
      far = std::max(far, dd);
      beyond += dd > 0.5;
    }
    std::printf("boundary vertices %lld: max %.3f voxel, %lld beyond 0.5\n",
                static_cast<long long>(nb), far, static_cast<long long>(beyond));
    // Why the vertices beyond half a voxel were not fitted: where the projector takes them (or
    // that it fails), and what their star would become there: the minimum dihedral angle
    // (-1: a tet inverts) against the fitting's floor, the largest turn of a boundary triangle.
    {
      std::vector<std::int32_t> far_ids;
      std::vector<char> is_far(m.points.size(), 0);
      for (size_t x = 0; x < m.points.size(); ++x)
        if (on_boundary(static_cast<std::int32_t>(x)) && dist(m.points[x]) / voxel > 0.5) {
          far_ids.push_back(static_cast<std::int32_t>(x));
          is_far[x] = 1;
        }
      std::map<std::int32_t, std::vector<size_t>> star;
      for (size_t t = 0; t < m.tets.size(); ++t)
        for (std::int32_t x : m.tets.cells[t])
          if (is_far[static_cast<size_t>(x)]) star[x].push_back(t);
      const double floor = std::max(io.fit_min_dihedral, s.min_dihedral_before);
      std::map<std::string, std::int64_t> reasons;
      int shown = 0;
      for (std::int32_t x : far_ids) {
        const Vec3 at = m.points[static_cast<size_t>(x)];
        const Vec3 p = io.project(at);
        double before = 180.0, after = 180.0, turn = 0.0;
        for (size_t t : star[x]) {
          std::array<Vec3, 4> c = corners(m.tets.cells[t]);
          before = std::min(before, tet_min_dihedral_checked(c[0], c[1], c[2], c[3]));
          int k = 0;
          while (m.tets.cells[t][static_cast<size_t>(k)] != x) ++k;
          c[static_cast<size_t>(k)] = p;
          const double d = tet_min_dihedral_checked(c[0], c[1], c[2], c[3]);
          after = std::min(after, d > -1.0 ? d : -1.0);
        }
        // The turn of x's boundary triangles (faces of the star with one tet).
        std::map<Face, std::pair<int, std::array<int, 2>>> faces;  // sorted face -> (uses, (tet, skip))
        for (size_t t : star[x])
          for (int f = 0; f < 4; ++f) {
            const Face sf = sorted_face(m.tets.cells[t], f);
            if (std::find(sf.begin(), sf.end(), x) == sf.end()) continue;
            auto& e = faces[sf];
            ++e.first;
            e.second = {static_cast<int>(t), f};
          }
        for (const auto& [sf, e] : faces) {
          if (e.first != 1) continue;
          const auto& tt = m.tets.cells[static_cast<size_t>(e.second[0])];
          const int skip = e.second[1];
          std::array<Vec3, 3> q0, q1;
          int k = 0;
          for (int i = 0; i < 4; ++i)
            if (i != skip) {
              q0[static_cast<size_t>(k)] = m.points[static_cast<size_t>(tt[static_cast<size_t>(i)])];
              q1[static_cast<size_t>(k)] = tt[static_cast<size_t>(i)] == x ? p : q0[static_cast<size_t>(k)];
              ++k;
            }
          const Vec3 n0 = (q0[1] - q0[0]).cross(q0[2] - q0[0]), n1 = (q1[1] - q1[0]).cross(q1[2] - q1[0]);
          turn = std::max(turn, std::atan2(n0.cross(n1).norm(), n0.dot(n1)) * 180.0 / kPi);
        }
        const double moved = (p - at).norm() / voxel;
        const std::string why = p == at                    ? "projection fails"
                                : after < 0.0              ? "a tet would invert"
                                : after < std::min(before, floor) ? "under the quality floor"
                                : turn > io.max_normal_turn ? "a boundary triangle turns too far"
                                                            : "fit possible now";
        ++reasons[why];
        if (shown++ < list)
          std::printf("  far vertex (%.2f %.2f %.2f): %.3f voxel, projection moves %.3f, star min "
                      "%.2f -> %.2f deg (floor %.2f), turn %.1f deg: %s\n",
                      g.to_index(at)[0], g.to_index(at)[1], g.to_index(at)[2],
                      dist(at) / voxel, moved, before, after, floor, turn, why.c_str());
      }
      print("far boundary vertices", reasons);
    }
    // The boundary's components (through shared vertices); the small ones (diameter under half a
    // voxel) listed with their centre (index) and the sample values of the voxel there.
    {
      const Mesh surface = boundary_surface(m);
      const SurfaceCheck topology_after = check_surface(surface);
      std::printf("boundary topology: components %lld -> %lld, Euler characteristic %lld -> %lld\n",
                  static_cast<long long>(topology_before.components),
                  static_cast<long long>(topology_after.components),
                  static_cast<long long>(topology_before.euler_characteristic),
                  static_cast<long long>(topology_after.euler_characteristic));
      std::vector<std::int32_t> root(m.points.size());
      for (size_t x = 0; x < root.size(); ++x) root[x] = static_cast<std::int32_t>(x);
      const auto find = [&](std::int32_t x) {
        while (root[static_cast<size_t>(x)] != x)
          x = root[static_cast<size_t>(x)] = root[static_cast<size_t>(root[static_cast<size_t>(x)])];
        return x;
      };
      for (const auto& f : surface.tris.cells)
        for (int k = 1; k < 3; ++k) root[static_cast<size_t>(find(f[static_cast<size_t>(k)]))] = find(f[0]);
      std::map<std::int32_t, std::pair<Vec3, Vec3>> box;  // root -> index-space bounding box
      for (const auto& f : surface.tris.cells)
        for (std::int32_t x : f) {
          const Vec3 p = g.to_index(m.points[static_cast<size_t>(x)]);
          auto [it, added] = box.insert({find(x), {p, p}});
          if (!added) {
            it->second.first = it->second.first.cwiseMin(p);
            it->second.second = it->second.second.cwiseMax(p);
          }
        }
      std::int64_t small = 0;
      for (const auto& [r, b] : box) {
        if ((b.second - b.first).norm() >= 0.5) continue;
        if (small++ < list) {
          const Vec3 c = 0.5 * (b.first + b.second);
          std::printf("  small component at (%.2f %.2f %.2f), diameter %.3f voxel, samples of its voxel:",
                      c[0], c[1], c[2], (b.second - b.first).norm());
          const Index3 lo{static_cast<std::int64_t>(std::floor(c[0])),
                          static_cast<std::int64_t>(std::floor(c[1])),
                          static_cast<std::int64_t>(std::floor(c[2]))};
          for (int k = 0; k < 2; ++k)
            for (int j = 0; j < 2; ++j)
              for (int i = 0; i < 2; ++i)
                std::printf(" %g", field.value(Vec3(static_cast<double>(lo[0] + i),
                                                    static_cast<double>(lo[1] + j),
                                                    static_cast<double>(lo[2] + k))));
          std::printf("\n");
        }
      }
      std::printf("boundary components %zu (%lld under half a voxel)\n", box.size(),
                  static_cast<long long>(small));
    }
    std::printf("improve: min dihedral %.4f -> %.4f, fits %lld refused %lld, caps %lld, corners %lld, boundary "
                "contractions %lld, clusters %lld (voids filled %lld, refused %lld), rounds %d\n",
                s.min_dihedral_before, s.min_dihedral_after, static_cast<long long>(s.fits),
                static_cast<long long>(s.fits_refused), static_cast<long long>(s.caps_removed),
                static_cast<long long>(s.corners_removed),
                static_cast<long long>(s.boundary_contractions), static_cast<long long>(s.clusters),
                static_cast<long long>(s.voids_filled), static_cast<long long>(s.void_refusals),
                s.rounds);
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    std::printf("seconds wall: mesh %.2f; improve wall/cpu %.2f/%.2f; peak memory %.0f MB\n",
                mesh_wall, improve_wall, improve_cpu, static_cast<double>(usage.ru_maxrss) / 1024.0);
    return 0;
  } catch (const InputError& e) {
    std::fprintf(stderr, "tet_improve_bench: %s\n", e.what());
    return 2;
  } catch (const MeshingError& e) {
    std::fprintf(stderr, "tet_improve_bench: %s\n", e.what());
    return 1;
  }
}
