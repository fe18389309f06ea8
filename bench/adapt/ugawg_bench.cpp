// ugawg_bench: the UGAWG cube cases of Ibanez et al. (2017) adapted by octomesh (ANCHORS.md).
// Start: the unit cube split into n^3 cubes of 6 tets; each cycle evaluates the analytic metric at
// the current vertices and adapts. Scores, with the analytic metric at the final vertices: tets,
// seconds, share of edges whose metric length is in [1/sqrt(2), sqrt(2)], min and mean mean-ratio
// quality in the metric, and the exact validity of the result.
//
// The peer mmg3d is not packaged by Debian on this machine (apt-cache policy mmg libmmg-dev shows
// nothing), so its row is the figure measured in ANCHORS.md, printed for reference.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "common/errors.h"
#include "quality/adapt/adapt.h"
#include "quality/adapt/metric.h"
#include "quality/validate.h"

namespace {

struct Peer {
  const char* name;
  double unit, min_q;
};

Peer mmg_reference(const std::string& c) {
  if (c == "linear") return {"mmg3d (ANCHORS)", 94.5, 0.53};
  if (c == "polar1") return {"mmg3d (ANCHORS)", 83.5, 0.08};
  return {"mmg3d (ANCHORS)", 93.6, 0.44};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("UGAWG cube cases adapted by octomesh");
  std::vector<std::string> cases = {"linear", "polar1", "polar2"};
  int cycles = 5, n = 10;
  bool exact = false, verbose = false;
  app.add_option("--case", cases, "linear, polar1, polar2 (repeatable)");
  app.add_option("--cycles", cycles, "adaptation cycles")->check(CLI::PositiveNumber);
  app.add_option("-n", n, "cubes per side of the start mesh")->check(CLI::PositiveNumber);
  app.add_flag("--exact", exact, "evaluate the analytic metric at new vertices (else interpolate)");
  app.add_flag("-v,--verbose", verbose, "print every cycle");
  double collapse_max_edge = std::sqrt(2.0);
  app.add_option("--collapse-max-edge", collapse_max_edge,
                 "longest metric edge a collapse may create (default sqrt 2)");
  double smooth_quality = octomesh::AdaptOptions{}.smooth_quality;
  double sliver_below = octomesh::AdaptOptions{}.sliver_below;
  app.add_option("--smooth-quality", smooth_quality,
                 "length smoothing keeps tets >= min(this, the ball's worst)");
  app.add_option("--sliver-below", sliver_below, "sliver removal works below this quality");
  double scale = 1.0;
  app.add_option("--size-scale", scale,
                 "multiply the metric's sizes by this (the tests use 3 on a 4^3 start)")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    std::printf("%-8s %-20s %7s %8s %8s %8s %7s %7s %6s %s\n", "case", "adapter", "tets", "wall s",
                "cpu s", "unit %", "min q", "mean q", "valid", "l min..max");
    for (const auto& c : cases) {
      const octomesh::MetricFunction base = octomesh::ugawg_metric(c);
      const octomesh::MetricFunction f = [base, scale](const octomesh::Vec3& x) {
        return octomesh::Mat3(base(x) / (scale * scale));
      };
      octomesh::Mesh mesh = octomesh::cube_mesh(n);
      octomesh::AdaptOptions opt;
      if (exact) opt.exact_metric = f;
      opt.verbose = verbose;
      opt.collapse_max_edge = collapse_max_edge;
      opt.smooth_quality = smooth_quality;
      opt.sliver_below = sliver_below;
      double seconds = 0, cpu = 0;
      bool valid = true;
      for (int k = 0; k < cycles; ++k) {
        const octomesh::MetricField field = octomesh::evaluate_metric(mesh, f);
        octomesh::AdaptStats st;
        const auto t0 = std::chrono::steady_clock::now();
        const std::clock_t c0 = std::clock();
        mesh = octomesh::adapt_mesh(mesh, field, opt, &st);
        seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        cpu += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
        const octomesh::Mesh tets_only = [&] {
          octomesh::Mesh m = mesh;
          m.tris = {};
          return m;
        }();
        const auto vc = octomesh::check_volume(tets_only);
        valid = valid && vc.valid();
        if (verbose) {
          const auto s = octomesh::metric_mesh_stats(mesh, octomesh::evaluate_metric(mesh, f));
          std::fprintf(stderr,
                       "  %s cycle %d: %lld tets, %.2f s, unit %.2f %%, min q %.3f, mean q %.3f, "
                       "passes %d, splits %lld, collapses %lld, swaps %lld+%lld, moves %lld, smooths %lld, "
                       "sliver fixes %lld, "
                       "inverted %lld, valid %d\n",
                       c.c_str(), k + 1, static_cast<long long>(s.tets), st.seconds,
                       100 * s.unit_edge_share, s.min_quality, s.mean_quality, st.passes,
                       static_cast<long long>(st.splits), static_cast<long long>(st.collapses),
                       static_cast<long long>(st.edge_swaps), static_cast<long long>(st.face_swaps),
                       static_cast<long long>(st.moves), static_cast<long long>(st.smooths),
                       static_cast<long long>(st.sliver_fixes), static_cast<long long>(vc.inverted),
                       vc.valid() ? 1 : 0);
          // Histograms of the metric edge lengths and of the tet qualities.
          const octomesh::MetricField fm = octomesh::evaluate_metric(mesh, f);
          const double lb[] = {0.0, 0.3, 0.5, 0.6, 1 / std::sqrt(2.0), 1.0, std::sqrt(2.0), 1.7,
                               2.0, 3.0, 1e300};
          std::vector<long long> lh(10, 0), qh(10, 0);
          for (const auto& [a, b] : octomesh::tet_edges(mesh)) {
            const double l = octomesh::edge_length(mesh.points[a], mesh.points[b], fm[a], fm[b]);
            for (int i = 0; i < 10; ++i) {
              if (l >= lb[i] && l < lb[i + 1]) ++lh[i];
            }
          }
          for (const auto& t : mesh.tets.cells) {
            const octomesh::Mat3 m = octomesh::metric_exp(
                0.25 * (octomesh::metric_log(fm[t[0]]) + octomesh::metric_log(fm[t[1]]) +
                        octomesh::metric_log(fm[t[2]]) + octomesh::metric_log(fm[t[3]])));
            const double q = octomesh::tet_quality_in_metric(
                {mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]}, m);
            ++qh[std::clamp(static_cast<int>(q * 10), 0, 9)];
          }
          std::fprintf(stderr, "    lengths [0 .3 .5 .6 .707 1 1.414 1.7 2 3 inf):");
          for (auto x : lh) std::fprintf(stderr, " %lld", x);
          std::fprintf(stderr, "\n    quality by tenths:");
          for (auto x : qh) std::fprintf(stderr, " %lld", x);
          std::fprintf(stderr, "\n");
          for (int which = 0; which < 2; ++which) {
            std::fprintf(stderr, "    refused %s:", which ? "collapses" : "splits");
            for (int r = 1; r < 10; ++r) {
              std::fprintf(
                  stderr, " %s %lld", octomesh::to_string(static_cast<octomesh::CavityStatus>(r)),
                  static_cast<long long>(which ? st.refused_collapses[r] : st.refused_splits[r]));
            }
            std::fprintf(stderr, "\n");
          }
        }
      }
      const auto s = octomesh::metric_mesh_stats(mesh, octomesh::evaluate_metric(mesh, f));
      std::printf("%-8s %-20s %7lld %8.2f %8.2f %8.2f %7.3f %7.3f %6s %.3f..%.3f\n", c.c_str(),
                  "octomesh", static_cast<long long>(s.tets), seconds, cpu, 100 * s.unit_edge_share,
                  s.min_quality, s.mean_quality, valid ? "yes" : "NO", s.min_length, s.max_length);
      const Peer p = mmg_reference(c);
      std::printf("%-8s %-20s %7s %8s %8s %8.2f %7.3f %7s %6s (not run: not packaged)\n", c.c_str(),
                  p.name, "~50k", c == "linear" ? "~23" : "-", "-", p.unit, p.min_q, "-", "-");
      std::fflush(stdout);
    }
  } catch (const octomesh::InputError& e) {
    std::fprintf(stderr, "ugawg_bench: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ugawg_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
