// sphere_memory: peak memory of the adaptive surface of an implicit sphere against its size, at
// several grid resolutions (issue #3: a sphere on a 4096^3 grid meshed without allocating the
// dense grid, memory growing with the surface, not with the volume).
//
// For each resolution n the sphere of radius 0.44 n voxels, centred in an n^3 grid (slightly off
// the grid's centre), is meshed by extract_surface with the adaptive contourer from its implicit
// function (volumes/grid_field.h's ImplicitField: samples are computed where the octree asks) in
// a forked child, so each row's peak resident size (VmHWM) is its own. Printed per row: grid
// samples, what the dense float grid would take, seconds, leaves-level output (vertices,
// triangles), peak resident MB, and the peak's growth over the child's start in bytes per
// triangle and per surface voxel^2 (the
// sphere's area 4 pi r^2): when memory grows with the surface, the last two stay about constant
// while the grid grows 8x a row.
//   build/bench/sphere_memory [--resolutions 1024 2048 4096] [--error-tol 2] [--threads 2]
#include <tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "bench/child_process.h"
#include "contour/surface.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"

namespace octomesh::bench {
namespace {

struct Result {
  int ok = 0;
  char message[200] = {0};
  double seconds = 0, peak_mb = 0, base_mb = 0;
  std::int64_t vertices = 0, triangles = 0;
};

Result run(int n, double error_tol, int threads) {
  Result r;
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(threads));
  r.base_mb = status_mb("VmHWM:");
  GridGeometry g;
  g.dims = {n, n, n};
  g.origin = Vec3::Constant(-0.5 * (n - 1));
  const double radius = 0.44 * n;
  const ImplicitField field(make_sphere(Vec3(0.3, -0.2, 0.1), radius), g);
  SurfaceOptions o;
  o.adaptive = true;
  o.octree.error_tol = error_tol;
  const auto t0 = std::chrono::steady_clock::now();
  const Mesh m = extract_surface(field, o);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.peak_mb = status_mb("VmHWM:");
  r.vertices = static_cast<std::int64_t>(m.points.size());
  r.triangles = static_cast<std::int64_t>(m.tris.size() + 2 * m.quads.size());
  r.ok = 1;
  return r;
}

int bench_main(int argc, char** argv) {
  CLI::App app{"sphere_memory: peak memory of an implicit sphere's adaptive surface vs its size"};
  std::vector<int> resolutions = {1024, 2048, 4096};
  double error_tol = 2.0;
  int threads = 2;
  app.add_option("--resolutions", resolutions, "grid samples per axis (default 1024 2048 4096)")
      ->check(CLI::Range(16, 8192));
  app.add_option("--error-tol", error_tol, "octree error tolerance (default 2, as the 4095^3 test)")
      ->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "threads (default 2)")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  std::printf("sphere_memory: adaptive surface (--error-tol %g, collapse off) of a sphere of radius "
              "0.44 n in an n^3 grid, from its implicit function, %d thread(s); peak = VmHWM of a "
              "forked child (MB), its resident size before meshing in brackets\n",
              error_tol, threads);
  std::printf("| n | grid samples | dense float grid MB | seconds | vertices | triangles | peak MB "
              "| peak bytes / triangle | peak bytes / voxel^2 of surface |\n|---:|---:|---:|---:|"
              "---:|---:|---:|---:|---:|\n");
  for (const int n : resolutions) {
    const Result r =
        run_in_child<Result>("sphere_memory", [&] { return run(n, error_tol, threads); });
    const double samples = std::pow(static_cast<double>(n), 3.0);
    if (!r.ok) {
      std::printf("| %d | %.3g | %.0f | failed: %s |\n", n, samples, samples * 4.0 / 1048576.0,
                  r.message);
      continue;
    }
    const double area = 4.0 * M_PI * std::pow(0.44 * n, 2.0);
    const double bytes = (r.peak_mb - r.base_mb) * 1048576.0;  // above the child's start
    std::printf("| %d | %.3g | %.0f | %.1f | %lld | %lld | %.0f (%.0f) | %.0f | %.1f |\n", n,
                samples, samples * 4.0 / 1048576.0, r.seconds,
                static_cast<long long>(r.vertices), static_cast<long long>(r.triangles),
                r.peak_mb, r.base_mb, bytes / static_cast<double>(r.triangles), bytes / area);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace
}  // namespace octomesh::bench

int main(int argc, char** argv) {
  return octomesh::bench::guarded_main("sphere_memory", octomesh::bench::bench_main, argc, argv);
}
