// collapse_bench: the edge collapse of the adaptive surface (contour/surface_collapse.h) alone,
// timed by wall and CPU seconds, on an image or a block of it. The surface it starts from (the
// adaptive dual contouring at --error-tol, collapse off, index coordinates) is built once and
// kept in --cache when given (a later run with the same cache skips it), so collapse versions
// can be compared on the same input. Prints the collapse's statistics, the result's triangle
// count and a hash of its points and triangles (equal hashes: the same surface bit for bit) and,
// with --check, its closedness, topology, self-intersecting pairs and geometric error.
//   collapse_bench FILE --iso 60 [--error-tol 16] [--collapse-tol 0.4] [--block X Y Z N]
//                  [--cache PATH] [--check] [--threads 2]
#include <sys/resource.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "bench/child_process.h"
#include "contour/adaptive_dc.h"
#include "contour/surface_collapse.h"
#include "contour/surface_error.h"
#include "quality/self_intersection.h"
#include "quality/validate.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"

namespace octomesh::bench {
namespace {

using Tri = std::array<std::int32_t, 3>;

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// FNV-1a over the bytes of the points and triangles.
std::uint64_t surface_hash(const std::vector<Vec3>& points, const std::vector<Tri>& tris) {
  std::uint64_t h = 1469598103934665603ull;
  auto add = [&](const void* data, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  for (const Vec3& p : points) add(p.data(), 3 * sizeof(double));
  for (const Tri& t : tris) add(t.data(), sizeof(Tri));
  return h;
}

bool read_cache(const std::string& path, std::vector<Vec3>& points, std::vector<Tri>& tris) {
  std::ifstream f(path, std::ios::binary);
  std::uint64_t n[2] = {0, 0};
  if (!f.read(reinterpret_cast<char*>(n), sizeof(n))) return false;
  points.resize(n[0]);
  tris.resize(n[1]);
  return static_cast<bool>(
      f.read(reinterpret_cast<char*>(points.data()), static_cast<std::streamsize>(n[0] * sizeof(Vec3))) &&
      f.read(reinterpret_cast<char*>(tris.data()), static_cast<std::streamsize>(n[1] * sizeof(Tri))));
}

void write_cache(const std::string& path, const std::vector<Vec3>& points,
                 const std::vector<Tri>& tris) {
  std::ofstream f(path, std::ios::binary);
  const std::uint64_t n[2] = {points.size(), tris.size()};
  f.write(reinterpret_cast<const char*>(n), sizeof(n));
  f.write(reinterpret_cast<const char*>(points.data()),
          static_cast<std::streamsize>(points.size() * sizeof(Vec3)));
  f.write(reinterpret_cast<const char*>(tris.data()),
          static_cast<std::streamsize>(tris.size() * sizeof(Tri)));
  if (!f) throw MeshingError("collapse_bench: cannot write " + path);
}

int bench_main(int argc, char** argv) {
  CLI::App app{"collapse_bench: the adaptive surface's edge collapse alone, timed"};
  std::string input, cache;
  double iso = 60.0, error_tol = 16.0, collapse_tol = kCliCollapseTol;
  std::vector<std::int64_t> block;
  bool check = false;
  int threads = 2;
  app.add_option("input", input, "volume file")->required();
  app.add_option("--iso", iso, "isovalue (default 60)");
  app.add_option("--error-tol", error_tol, "octree error tolerance (default 16)");
  app.add_option("--collapse-tol", collapse_tol, "collapse tolerance, voxels (default 0.4)");
  app.add_option("--block", block, "X Y Z N: the block of N^3 samples from (X, Y, Z)")
      ->expected(4);
  app.add_option("--cache", cache, "file keeping the surface before the collapse");
  app.add_flag("--check", check, "measure the result (manifold, pairs, error)");
  app.add_option("--threads", threads, "threads (default 2)")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(threads));
  Volume v = read_volume(input);
  if (block.size() == 4) v = crop_padded(v, {block[0], block[1], block[2]}, block[3]);
  const VolumeField field(v);
  std::vector<Vec3> points;
  std::vector<Tri> tris;
  if (cache.empty() || !read_cache(cache, points, tris)) {
    SurfaceOptions o;
    o.iso = iso;
    o.adaptive = true;
    o.octree.error_tol = error_tol;
    const auto t0 = std::chrono::steady_clock::now();
    const Mesh m = adaptive_dual_contour(field, o);
    std::printf("surface before the collapse: %zu triangles in %.2f s\n", m.tris.size(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    for (const Vec3& p : m.points) points.push_back(v.geometry.to_index(p));
    tris = m.tris.cells;
    if (!cache.empty()) write_cache(cache, points, tris);
  }
  const std::size_t before = tris.size();
  const std::uint64_t hash_before = surface_hash(points, tris);
  CollapseOptions co;
  co.tolerance = collapse_tol;
  CollapseStats st;
  const double c0 = cpu_seconds();
  collapse_edges(field, iso, co, points, tris, &st);
  const double cpu = cpu_seconds() - c0;
  std::printf("input %016llx: %zu -> %zu triangles, hash %016llx\n",
              static_cast<unsigned long long>(hash_before), before, tris.size(),
              static_cast<unsigned long long>(surface_hash(points, tris)));
  std::printf("collapse: %.2f s wall, %.2f s CPU; %lld collapses; refused topology %lld shape %lld "
              "error %lld intersection %lld; refit %lld vertices, %lld splits; %lld pairs before, "
              "%lld vertices untangled\n",
              st.seconds, cpu, static_cast<long long>(st.collapses),
              static_cast<long long>(st.refused_topology), static_cast<long long>(st.refused_shape),
              static_cast<long long>(st.refused_error),
              static_cast<long long>(st.refused_intersection),
              static_cast<long long>(st.refitted_vertices), static_cast<long long>(st.split_faces),
              static_cast<long long>(st.intersecting_pairs),
              static_cast<long long>(st.untangled_vertices));
  if (check) {
    Mesh m;
    for (const Vec3& p : points) m.points.push_back(v.geometry.to_physical(p));
    m.tris.cells = tris;
    const SurfaceCheck c = check_surface(m);
    const SurfaceErrorStats e = surface_error(m, field, iso);
    std::printf("check: closed manifold %d oriented %d chi %lld components %lld degenerate %lld "
                "pairs %zu error median %.4f max %.4f\n",
                c.closed_manifold() ? 1 : 0, c.oriented() ? 1 : 0,
                static_cast<long long>(c.euler_characteristic),
                static_cast<long long>(c.components), static_cast<long long>(c.degenerate_faces),
                find_self_intersections(m).pairs, e.median, e.max);
    // The samples beyond 0.5 voxel (vertices, then face centroids), index coordinates.
    std::vector<Vec3> at = points;
    for (const Tri& t : tris) at.push_back((points[t[0]] + points[t[1]] + points[t[2]]) / 3.0);
    std::vector<double> d(at.size());
    tbb::parallel_for(std::size_t{0}, at.size(),
                      [&](std::size_t i) { d[i] = distance_to_isosurface(field, iso, at[i]); });
    int listed = 0;
    for (std::size_t i = 0; i < at.size() && listed < 20; ++i) {
      if (!(d[i] > 0.5)) continue;
      ++listed;
      std::printf("  beyond 0.5: %s %zu at %.3f %.3f %.3f: %.4f\n", i < points.size() ? "vertex" : "face",
                  i < points.size() ? i : i - points.size(), at[i].x(), at[i].y(), at[i].z(), d[i]);
    }
  }
  return 0;
}

}  // namespace
}  // namespace octomesh::bench

int main(int argc, char** argv) {
  return octomesh::bench::guarded_main("collapse_bench", octomesh::bench::bench_main, argc, argv);
}
