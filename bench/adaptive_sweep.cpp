// adaptive_sweep: octomesh's adaptive surface of one input over a range of --error-tol values,
// against its uniform surface: triangles (and the ratio), Euler characteristic, components,
// self-intersecting pairs, geometric error (median / max, voxels), seconds, and the octree's
// leaf counts. One process; for memory use `octomesh surface` under /usr/bin/time.
//   adaptive_sweep FILE|gyroid --iso V --tol 1,4,16 [--error feature|qef] [--resolution N]
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "contour/adaptive_dc.h"
#include "contour/surface.h"
#include "contour/surface_collapse.h"
#include "contour/surface_error.h"
#include "quality/self_intersection.h"
#include "quality/validate.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

using Clock = std::chrono::steady_clock;

void report(const char* name, const Mesh& m, const GridField& truth, double iso, double secs,
            std::size_t uniform_tris, const AdaptiveStats* st) {
  const SurfaceCheck c = check_surface(m);
  const SelfIntersection si = find_self_intersections(m);
  const SurfaceErrorStats e = surface_error(m, truth, iso);
  const std::size_t tris = m.tris.size() + 2 * m.quads.size();
  std::printf("%-14s %9zu %6.3f chi %6lld comp %4lld manifold %d self %4zu err %.4f / %.4f  %.2f s",
              name, tris, uniform_tris ? double(tris) / double(uniform_tris) : 1.0,
              static_cast<long long>(c.euler_characteristic),
              static_cast<long long>(c.components), c.closed_manifold() && c.oriented() ? 1 : 0,
              si.pairs, e.median, e.max, secs);
  if (st != nullptr)
    std::printf("  leaves %lld repair %d/%lld distance %d/%lld intersection %d/%lld reverted %lld",
                static_cast<long long>(st->leaves), st->repair_rounds,
                static_cast<long long>(st->repaired_leaves), st->distance_rounds,
                static_cast<long long>(st->distance_leaves), st->intersection_rounds,
                static_cast<long long>(st->intersection_leaves),
                static_cast<long long>(st->reverted_vertices));
  std::printf("\n");
  if (st != nullptr) {
    std::printf("  seconds: octree %.2f (pyramid %.2f blocked %.2f refine %.2f balance %.2f) edges "
                "%.2f vertices %.2f faces %.2f check %.2f repair %.2f\n  surface leaves per level:",
                st->seconds_octree, st->octree.seconds_pyramid, st->octree.seconds_blocked,
                st->octree.seconds_refine, st->octree.seconds_balance, st->seconds_edges,
                st->seconds_vertices, st->seconds_faces, st->seconds_check, st->seconds_repair);
    std::printf("  intersecting pairs before the collapse: %lld, %lld vertices moved to mend them\n",
                static_cast<long long>(st->collapse.intersecting_pairs),
                static_cast<long long>(st->collapse.untangled_vertices));
    std::printf("  refit: %lld vertices moved, %lld faces split\n",
                static_cast<long long>(st->collapse.refitted_vertices),
                static_cast<long long>(st->collapse.split_faces));
    std::printf("  collapse: %lld collapses in %.2f s, refused topology %lld shape %lld error %lld "
                "intersection %lld\n",
                static_cast<long long>(st->collapse.collapses), st->collapse.seconds,
                static_cast<long long>(st->collapse.refused_topology),
                static_cast<long long>(st->collapse.refused_shape),
                static_cast<long long>(st->collapse.refused_error),
                static_cast<long long>(st->collapse.refused_intersection));
    for (size_t l = 0; l < st->surface_leaves_per_level.size(); ++l)
      if (st->surface_leaves_per_level[l] > 0)
        std::printf(" L%zu %lld", l, static_cast<long long>(st->surface_leaves_per_level[l]));
    std::printf("\n");
  }
  if (const char* near = std::getenv("SWEEP_NEAR")) {
    // SWEEP_NEAR=x,y,z: the faces with a corner within 2 voxels of that point (index coordinates).
    Vec3 at;
    if (std::sscanf(near, "%lf,%lf,%lf", &at[0], &at[1], &at[2]) == 3) {
      for (size_t f = 0; f < m.tris.size(); ++f) {
        const auto& t = m.tris.cells[f];
        bool close = false;
        for (int k = 0; k < 3; ++k)
          close = close || (truth.geometry().to_index(m.points[t[k]]) - at).norm() < 2.0;
        if (!close) continue;
        const Vec3 g = truth.geometry().to_index((m.points[t[0]] + m.points[t[1]] + m.points[t[2]]) / 3.0);
        std::printf("   face %zu centroid (%.3f %.3f %.3f: %.3f)", f, g.x(), g.y(), g.z(),
                    distance_to_isosurface(truth, iso, g));
        for (int k = 0; k < 3; ++k) {
          const Vec3 q = truth.geometry().to_index(m.points[t[k]]);
          std::printf(" (%.2f %.2f %.2f)", q.x(), q.y(), q.z());
        }
        std::printf("\n");
      }
    }
  }
  if (std::getenv("SWEEP_WORST") != nullptr) {
    double worst = 0;
    Vec3 at = Vec3::Zero();
    std::vector<Vec3> samples = m.points;
    for (const auto& t : m.tris.cells)
      samples.push_back((m.points[t[0]] + m.points[t[1]] + m.points[t[2]]) / 3.0);
    std::size_t over[2] = {0, 0};
    for (size_t i = 0; i < samples.size(); ++i) {
      const Vec3 p = truth.geometry().to_index(samples[i]);
      const double d = distance_to_isosurface(truth, iso, p);
      if (d > 0.5) ++over[i < m.points.size() ? 0 : 1];
      if (d > worst) {
        worst = d;
        at = p;
      }
    }
    std::printf("  beyond 0.5 voxel: %zu vertices, %zu centroids\n", over[0], over[1]);
    if (std::getenv("SWEEP_LIST") != nullptr) {
      for (size_t i = 0; i < samples.size(); ++i) {
        const Vec3 p = truth.geometry().to_index(samples[i]);
        const double d = distance_to_isosurface(truth, iso, p);
        if (d <= 0.5) continue;
        if (i < m.points.size()) {
          std::printf("   vertex %.3f %.3f %.3f: %.3f\n", p.x(), p.y(), p.z(), d);
          continue;
        }
        const auto& t = m.tris.cells[i - m.points.size()];
        std::printf("   centroid %.3f %.3f %.3f: %.3f; corners", p.x(), p.y(), p.z(), d);
        for (int k = 0; k < 3; ++k) {
          const Vec3 q = truth.geometry().to_index(m.points[t[k]]);
          std::printf(" (%.2f %.2f %.2f: %.3f)", q.x(), q.y(), q.z(),
                      distance_to_isosurface(truth, iso, q));
        }
        std::printf("\n");
      }
    }
    std::printf("  worst sample (vertex or centroid) %.4f at %.3f %.3f %.3f, value %.2f\n", worst, at.x(), at.y(),
                at.z(), truth.value(at));
    {
      // Brute force: the nearest sample of the other sign on a 0.01-voxel lattice within 1.2.
      const bool in = truth.value(at) >= iso;
      double nearest = 1e9;
      const int r = 120;
      for (int k = -r; k <= r; ++k)
        for (int j = -r; j <= r; ++j)
          for (int i = -r; i <= r; ++i) {
            const Vec3 d(0.01 * i, 0.01 * j, 0.01 * k);
            const double l = d.norm();
            if (l >= nearest) continue;
            if ((truth.value(at + d) >= iso) != in) nearest = l;
          }
      std::printf("  brute-force distance %.4f\n", nearest);
    }
    const Index3 b{static_cast<std::int64_t>(std::floor(at.x())),
                   static_cast<std::int64_t>(std::floor(at.y())),
                   static_cast<std::int64_t>(std::floor(at.z()))};
    for (int k = 0; k < 8; ++k)
      std::printf("   corner %d: %.1f\n", k,
                  truth.value(Vec3(double(b[0] + (k & 1)), double(b[1] + (k >> 1 & 1)),
                                   double(b[2] + (k >> 2 & 1)))));
  }
  std::fflush(stdout);
}

// The nearest point of the other sign than p on the lattice of step 1/64 voxel aligned with the
// grid (so grid planes, edges and vertices are sampled exactly) within `radius` of p: a
// reference for the distance to {f >= iso}'s boundary good to about 0.014 voxel.
double dense_distance(const GridField& f, double iso, const Vec3& p, double radius) {
  const bool in = f.value(p) >= iso;
  const int n = 64;
  double best = 1e9;
  const Vec3 lo = (p - Vec3::Constant(radius)) * n, hi = (p + Vec3::Constant(radius)) * n;
  for (long k = static_cast<long>(std::floor(lo.z())); k <= static_cast<long>(std::ceil(hi.z())); ++k)
    for (long j = static_cast<long>(std::floor(lo.y())); j <= static_cast<long>(std::ceil(hi.y())); ++j)
      for (long i = static_cast<long>(std::floor(lo.x())); i <= static_cast<long>(std::ceil(hi.x())); ++i) {
        const Vec3 q(double(i) / n, double(j) / n, double(k) / n);
        const double d = (q - p).norm();
        if (d >= best) continue;
        bool on = true;
        for (int a = 0; a < 3; ++a)
          on = on && q[a] >= 0.0 && q[a] <= double(f.geometry().dims[static_cast<size_t>(a)] - 1);
        const bool qin = on && f.value(q) >= iso;
        if (qin != in) best = d;
      }
  return best;
}

// SWEEP_PAIRS=1 (collapse 0): each intersecting face pair with its corners' index coordinates
// and the level and origin of the leaf each corner belongs to.
void list_pairs(const Mesh& m, const AdaptiveSurfaceMap& map, const GridField& field) {
  const Octree& tree = *map.tree;
  std::vector<std::int64_t> leaf_of(m.points.size(), -1);
  std::vector<int> sheets(m.points.size(), 0);
  for (std::size_t i = 0; i < tree.leaf_count(); ++i) {
    const std::int32_t s = map.leaf_slot[i];
    if (s < 0) continue;
    const auto n = map.surfaces[static_cast<std::size_t>(s)].vertices.size();
    for (std::size_t k = 0; k < n; ++k) {
      leaf_of[static_cast<std::size_t>(map.first_vertex[static_cast<std::size_t>(s)]) + k] =
          static_cast<std::int64_t>(i);
      sheets[static_cast<std::size_t>(map.first_vertex[static_cast<std::size_t>(s)]) + k] =
          static_cast<int>(n);
    }
  }
  const SelfIntersection si = find_self_intersections(m, 64);
  for (const auto& [f, g] : si.examples) {
    std::printf("  pair %d %d\n", f, g);
    for (const int h : {f, g}) {
      const auto& t = m.tris.cells[static_cast<std::size_t>(h)];
      std::printf("   face %d:", h);
      for (const std::int32_t v : t) {
        const Vec3 p = field.geometry().to_index(m.points[static_cast<std::size_t>(v)]);
        const std::int64_t l = leaf_of[static_cast<std::size_t>(v)];
        const Index3 o = l >= 0 ? tree.leaf_origin(static_cast<std::size_t>(l)) : Index3{0, 0, 0};
        std::printf(" v%d (%.3f %.3f %.3f) L%d@%lld,%lld,%lld/%d", v, p.x(), p.y(), p.z(),
                    l >= 0 ? tree.leaf_level(static_cast<std::size_t>(l)) : -1,
                    static_cast<long long>(o[0] - kOctreeOffset),
                    static_cast<long long>(o[1] - kOctreeOffset),
                    static_cast<long long>(o[2] - kOctreeOffset), sheets[static_cast<std::size_t>(v)]);
      }
      std::printf("\n");
    }
  }
  std::fflush(stdout);
}

}  // namespace
}  // namespace octomesh

int main(int argc, char** argv) {
  using namespace octomesh;
  CLI::App app("adaptive dual contouring over a range of error tolerances");
  std::string input, tols = "1,4,16", kind = "feature";
  double iso = 0.0;
  int resolution = 128, balance = 1;
  double distance_tol = OctreeOptions().distance_tol;
  bool implicit = false, no_uniform = false;
  app.add_option("input", input)->required();
  app.add_option("--iso", iso);
  app.add_option("--tol", tols);
  app.add_option("--error", kind);
  app.add_option("--resolution", resolution);
  app.add_option("--balance", balance);
  app.add_option("--distance-tol", distance_tol);
  double collapse_tol = 0.0;
  app.add_option("--collapse-tol", collapse_tol);
  app.add_flag("--implicit", implicit, "mesh the implicit function itself (not its samples)");
  app.add_flag("--no-uniform", no_uniform);
  std::vector<double> probe;
  app.add_option("--probe", probe, "x,y,z (index coordinates): print the distances there and exit")
      ->delimiter(',');
  CLI11_PARSE(app, argc, argv);
  try {
    Volume vol;
    std::unique_ptr<GridField> field, truth;
    if (input.find('.') == std::string::npos) {
      const ImplicitPtr f = parse_implicit(input);
      const GridGeometry g = grid_for(*f, resolution);
      truth = std::make_unique<ImplicitField>(f, g);
      if (implicit) {
        field = std::make_unique<ImplicitField>(f, g);
      } else {
        vol = sample_implicit(*f, g);
        field = std::make_unique<VolumeField>(vol);
      }
    } else {
      vol = read_volume(input);
      field = std::make_unique<VolumeField>(vol);
    }
    const GridField& t = truth ? *truth : *field;
    if (probe.size() == 3) {
      const Vec3 p(probe[0], probe[1], probe[2]);
      std::printf("value %.4f surface_error %.4f collapse bound %.4f dense %.4f\n", t.value(p),
                  distance_to_isosurface(t, iso, p), isosurface_distance_bound(t, iso, p, 2.0),
                  dense_distance(t, iso, p, 1.0));
      return 0;
    }
    std::size_t uniform_tris = 0;
    if (!no_uniform) {
      const auto t0 = Clock::now();
      const Mesh u = extract_surface(*field, SurfaceOptions{iso, false, false, OctreeOptions()});
      const double s = std::chrono::duration<double>(Clock::now() - t0).count();
      uniform_tris = u.tris.size() + 2 * u.quads.size();
      report("uniform", u, t, iso, s, 0, nullptr);
    }
    std::stringstream list(tols);
    std::string item;
    while (std::getline(list, item, ',')) {
      SurfaceOptions o;
      o.iso = iso;
      o.adaptive = true;
      o.octree.error_tol = std::stod(item);
      o.octree.max_level_difference = balance;
      o.octree.distance_tol = distance_tol;
      o.collapse_tol = collapse_tol;
      o.octree.error = kind == "qef" ? OctreeOptions::Error::kQefResidual
                                     : OctreeOptions::Error::kFeatureSensitive;
      AdaptiveStats st;
      AdaptiveSurfaceMap map;
      const bool pairs = std::getenv("SWEEP_PAIRS") != nullptr && collapse_tol == 0.0;
      const auto t0 = Clock::now();
      const Mesh m = pairs ? adaptive_dual_contour(*field, o, &st, &map)
                           : adaptive_dual_contour(*field, o, &st);
      const double s = std::chrono::duration<double>(Clock::now() - t0).count();
      report(("tol " + item).c_str(), m, t, iso, s, uniform_tris, &st);
      if (pairs) list_pairs(m, map, *field);
    }
  } catch (const std::exception& e) {
    std::cerr << "adaptive_sweep: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
