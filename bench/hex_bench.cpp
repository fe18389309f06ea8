// hex_bench: the hex pipeline of `octomesh hex` (hexahedralize_pillowed, then improve_hexes with
// hex_fit_options and the isosurface projector) on one image or on a block of it, with the
// improvement's phases timed apart (wall and this process's CPU seconds) and the figures of
// tracker issue #5: hexes, min / mean 9-point scaled Jacobian, hexes with two or more boundary
// faces, boundary distance to the trilinear isosurface (max, count beyond 0.5 voxel), peak memory.
// The projector and distance are the hex pipeline's (hex_isosurface_projector / _distance).
//
//   hex_bench [IMAGE] --iso 60 [--block I J K N] [--level L]
//
// --block crops the N^3 samples from (I, J, K) and pads them with one sample of the image's
// minimum on every side, so the block's solid is closed by a real isosurface at the cut.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <limits>
#include <string>
#include <vector>

#include "common/errors.h"
#include "hexmesh/hexahedralize.h"
#include "quality/hex_improve.h"
#include "quality/predicates.h"
#include "quality/validate.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"

namespace {

using namespace octomesh;


double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("hex_bench: octomesh's hex pipeline on one image, phases timed");
  std::string path = "/usr/share/mricron/templates/ch2bet.nii.gz";
  double iso = 60.0;
  std::vector<std::int64_t> block;
  int level = -1;
  int worst = 0;
  app.add_option("image", path, "input image (default: Colin27 ch2bet)");
  app.add_option("--iso", iso, "isovalue (default 60)");
  app.add_option("--block", block, "I J K N: the N^3 block from (I, J, K), padded")->expected(4);
  app.add_option("--level", level, "octree level (default: automatic, as octomesh hex)");
  app.add_option("--worst", worst, "list the K worst hexes (centroid in voxels, SJ, boundary vertices)");
  CLI11_PARSE(app, argc, argv);
  try {
    Volume v = read_volume(path);
    if (!block.empty()) v = crop_padded(v, {block[0], block[1], block[2]}, block[3]);
    const VolumeField field(v);
    HexOptions o;
    o.iso = iso;
    o.level = level;
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_seconds();
    bool from_boxes = false;
    Mesh m = hexahedralize_pillowed(field, o, PillowOptions{}, nullptr, nullptr, &from_boxes);
    const double mesh_wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double mesh_cpu = cpu_seconds() - c0;
    HexImproveStats is;
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = cpu_seconds();
    improve_hexes(m, hex_fit_options(field.geometry()), hex_isosurface_projector(field, iso), &is,
                  hex_isosurface_distance(field, iso));
    const double improve_wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    const double improve_cpu = cpu_seconds() - c1;
    const VolumeCheck vc = check_volume(m);
    std::int64_t two_plus = 0;
    for (size_t k = 2; k < vc.hexes_by_boundary_faces.size(); ++k)
      two_plus += vc.hexes_by_boundary_faces[k];
    const BoundaryDistance bd = boundary_distance(m, field, iso);
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    std::printf("input %s%s, iso %g, from boxes %d\n", path.c_str(),
                block.empty() ? "" : " (block)", iso, from_boxes);
    std::printf("hexes %zu valid %d, SJ min %.4f mean %.4f, 2+ boundary faces %lld\n",
                m.hexes.size(), vc.valid(), is.min_scaled_jacobian_after,
                is.mean_scaled_jacobian_after, static_cast<long long>(two_plus));
    std::printf("boundary vertices %lld: max %.3f mean %.3f voxel, %lld beyond 0.5\n",
                static_cast<long long>(bd.vertices), bd.max_voxels, bd.mean_voxels,
                static_cast<long long>(bd.beyond_half_voxel));
    std::printf("seconds wall/cpu: mesh %.2f/%.2f improve %.2f/%.2f\n", mesh_wall, mesh_cpu,
                improve_wall, improve_cpu);
    std::printf("improve phases wall: smooth %.2f fit %.2f optimise %.2f maximin %.2f\n",
                is.seconds_smooth, is.seconds_fit, is.seconds_optimise, is.seconds_maximin);
    std::printf("improve phases cpu: setup %.2f smooth %.2f fit %.2f optimise %.2f maximin %.2f\n",
                is.cpu_seconds_setup, is.cpu_seconds_smooth, is.cpu_seconds_fit,
                is.cpu_seconds_optimise, is.cpu_seconds_maximin);
    std::printf("moves accepted %lld rejected %lld, optimised vertices %lld, active %lld, fit sweeps %lld\n",
                static_cast<long long>(is.moves_accepted), static_cast<long long>(is.moves_rejected),
                static_cast<long long>(is.optimised_vertices),
                static_cast<long long>(is.active_vertices), static_cast<long long>(is.fit_sweeps));
    if (worst > 0) {
      std::vector<std::pair<double, size_t>> sj;
      sj.reserve(m.hexes.size());
      for (size_t h = 0; h < m.hexes.size(); ++h) {
        std::array<Vec3, 8> p;
        for (int c = 0; c < 8; ++c) p[c] = m.points[static_cast<size_t>(m.hexes.cells[h][c])];
        sj.emplace_back(hex_scaled_jacobian9(p), h);
      }
      const size_t k = std::min(sj.size(), static_cast<size_t>(worst));
      std::partial_sort(sj.begin(), sj.begin() + static_cast<std::ptrdiff_t>(k), sj.end());
      const Mesh surf = boundary_surface(m);
      std::vector<char> on(m.points.size(), 0);
      for (const auto& q : surf.quads.cells)
        for (auto id : q) on[static_cast<size_t>(id)] = 1;
      {
        const SurfaceDistance dist = hex_isosurface_distance(field, iso);
        const SurfaceProjector proj = hex_isosurface_projector(field, iso);
        const SurfaceDistance old_dist = isosurface_distance(field, iso);
        std::int64_t bins[5] = {0, 0, 0, 0, 0}, unprojected = 0, old_far = 0;
        const double voxel = field.geometry().spacing.minCoeff();
        for (size_t p = 0; p < m.points.size(); ++p) {
          if (!on[p]) continue;
          const double d = dist(m.points[p]) / voxel;
          const int b = !std::isfinite(d) ? 4 : d <= 0.5 ? 0 : d <= 1 ? 1 : d <= 2 ? 2 : 3;
          ++bins[b];
          if (b > 0 && proj(m.points[p]) == m.points[p]) ++unprojected;
          if (!(old_dist(m.points[p]) <= 0.5 * voxel)) ++old_far;
        }
        std::printf("boundary distance (hex_isosurface_distance, voxels): <=0.5 %lld, (0.5,1] %lld, "
                    "(1,2] %lld, >2 %lld, inf %lld; beyond 0.5 with no projection %lld; "
                    "beyond 0.5 by isosurface_distance %lld\n",
                    static_cast<long long>(bins[0]), static_cast<long long>(bins[1]),
                    static_cast<long long>(bins[2]), static_cast<long long>(bins[3]),
                    static_cast<long long>(bins[4]), static_cast<long long>(unprojected),
                    static_cast<long long>(old_far));
      }
      for (size_t r = 0; r < k; ++r) {
        const auto& hc = m.hexes.cells[sj[r].second];
        std::string detail;
        for (int c = 0; c < 8; ++c) {
          const auto& t = kHexCornerTets[static_cast<size_t>(c)];
          const Vec3 p0 = m.points[static_cast<size_t>(hc[t[0]])];
          const Vec3 a = m.points[static_cast<size_t>(hc[t[1]])] - p0,
                     b = m.points[static_cast<size_t>(hc[t[2]])] - p0,
                     d = m.points[static_cast<size_t>(hc[t[3]])] - p0;
          char buf[32];
          std::snprintf(buf, sizeof buf, " %.2f%s", a.dot(b.cross(d)) / (a.norm() * b.norm() * d.norm()),
                        on[static_cast<size_t>(hc[c])] ? "b" : "");
          detail += buf;
        }
        std::printf("  corners (b: boundary vertex):%s\n", detail.c_str());
      }
      for (size_t r = 0; r < k; ++r) {
        Vec3 c = Vec3::Zero();
        for (auto id : m.hexes.cells[sj[r].second]) c += m.points[static_cast<size_t>(id)];
        const Vec3 idx = field.geometry().to_index(c / 8.0);
        std::printf("worst %zu: SJ %.4f at voxel (%.1f, %.1f, %.1f)\n", r, sj[r].first, idx.x(),
                    idx.y(), idx.z());
      }
    }
    std::printf("peak memory %.0f MB\n", static_cast<double>(usage.ru_maxrss) / 1024.0);
    return vc.valid() ? 0 : 1;
  } catch (const InputError& e) {
    std::fprintf(stderr, "hex_bench: %s\n", e.what());
    return 2;
  } catch (const MeshingError& e) {
    std::fprintf(stderr, "hex_bench: %s\n", e.what());
    return 1;
  }
}
