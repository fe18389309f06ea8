// octomesh adapt: metric-based anisotropic adaptation of a tet mesh (quality/adapt/).
// The metric is one of:
//  - an analytic UGAWG field (--metric ugawg-*), re-evaluated at the vertices before every cycle;
//  - a Medit .sol/.solb file with one metric per input vertex (--metric FILE.sol); later cycles
//    use the metric carried over to the new vertices by interpolation;
//  - the Lp-optimal metric of complexity N (--complexity N [--norm p]) of the Hessian of a field
//    (--field): an image (its intensity Hessian at the vertices, recomputed before every cycle)
//    or a .sol/.solb file with one scalar per input vertex (Hessian recovered by least squares on
//    the mesh; later cycles carry the metric over).
#include <cstdio>
#include <memory>
#include <string>

#include "apps/commands.h"
#include "apps/report.h"
#include "common/atomic_file.h"
#include "common/errors.h"
#include "mesh/medit_sol.h"
#include "mesh/mesh_io.h"
#include "quality/adapt/adapt.h"
#include "quality/adapt/hessian.h"
#include "quality/adapt/metric.h"
#include "quality/adapt/sol_io.h"
#include "quality/validate.h"
#include "volumes/read_volume.h"

namespace octomesh {

namespace {

struct AdaptCli {
  std::string input;
  std::string output;
  std::string metric;
  std::string sol_output;
  std::string report;
  std::string field;
  double complexity = 0;  // 0: no Lp metric
  double norm = 2;
  int window = 2;
  int cycles = 1;
  double gradation = 0;  // 0: none
  double hmin = 0, hmax = 0, max_aniso = 0;
};

bool is_sol_file(const std::string& s) {
  const std::string ext = file_extension(s);
  return ext == ".sol" || ext == ".solb";
}

MetricField condition(const Mesh& mesh, MetricField field, const AdaptCli& cli) {
  if (cli.max_aniso > 0 || ((cli.hmin > 0 || cli.hmax > 0) && cli.complexity == 0)) {
    const double hmin = cli.hmin > 0 ? cli.hmin : 1e-300;
    const double hmax = cli.hmax > 0 ? cli.hmax : 1e300;
    const double aniso = cli.max_aniso > 0 ? cli.max_aniso : 1e300;
    for (auto& m : field) m = bound_metric(m, hmin, hmax, aniso);
  }
  if (cli.gradation > 0) apply_gradation(mesh, field, cli.gradation);
  return field;
}

void run_adapt(const AdaptCli& cli) {
  Report report("adapt");
  check_output_path(cli.output);
  if (!cli.sol_output.empty()) check_output_path(cli.sol_output);
  if (!cli.report.empty()) check_output_path(cli.report);
  if (cli.cycles < 1) {
    throw InputError("--cycles " + std::to_string(cli.cycles) + ": accepted values are >= 1");
  }
  if (cli.gradation != 0 && cli.gradation < 1) {
    throw InputError("--gradation " + std::to_string(cli.gradation) +
                     ": accepted values are >= 1 (or 0 for none)");
  }
  Mesh mesh = [&] {
    PhaseTimer t(report, "read");
    return read_mesh(cli.input);
  }();
  if (mesh.tets.empty()) {
    throw InputError("adapt input '" + cli.input + "' has no tetrahedra (a tet mesh is accepted)");
  }
  MetricFunction analytic;
  MetricField field;
  Volume image;  // the --field image, when the metric is its intensity's Lp metric
  LpOptions lp;
  lp.complexity = cli.complexity;
  lp.norm = cli.norm;
  lp.hmin = cli.hmin;
  lp.hmax = cli.hmax;
  const bool hessian_metric = cli.complexity != 0 || !cli.field.empty();
  if (hessian_metric) {
    if (!cli.metric.empty()) {
      throw InputError("--metric and --complexity/--field exclude each other (give one metric)");
    }
    if (cli.field.empty() || cli.complexity == 0) {
      throw InputError("the Hessian metric needs both --complexity N and --field IMAGE|FILE.sol");
    }
    if (is_sol_file(cli.field)) {
      const VertexSolution sol = read_medit_sol(cli.field);
      if (sol.fields.size() != 1 || sol.fields[0] != VertexSolution::kScalar ||
          sol.vertex_count() != mesh.points.size()) {
        throw InputError("--field " + cli.field + ": one scalar per input vertex (" +
                         std::to_string(mesh.points.size()) + ") is accepted");
      }
      PhaseTimer t(report, "metric");
      field = lp_metric(mesh, recover_hessian(mesh, sol.values), lp);
    } else {
      PhaseTimer t(report, "read");
      image = read_volume(cli.field);
    }
  } else if (cli.metric.empty()) {
    throw InputError("no metric: give --metric ugawg-*|FILE.sol, or --complexity N --field F");
  } else if (is_sol_file(cli.metric)) {
    field = read_metric_sol(cli.metric, mesh.points.size());
  } else {
    analytic = ugawg_metric(cli.metric);  // throws InputError naming the accepted values
  }
  AdaptOptions options;
  AdaptStats stats;
  for (int cycle = 0; cycle < cli.cycles; ++cycle) {
    PhaseTimer t(report, "adapt");
    if (analytic) field = evaluate_metric(mesh, analytic);
    if (!image.values.empty() || !image.labels.empty()) {
      field = lp_metric(mesh, image_hessian(image, mesh.points, cli.window), lp);
    }
    field = condition(mesh, std::move(field), cli);
    MetricField next;
    mesh = adapt_mesh(mesh, field, options, &stats, &next);
    field = std::move(next);
  }
  if (analytic) field = evaluate_metric(mesh, analytic);
  if (!image.values.empty()) {
    field = lp_metric(mesh, image_hessian(image, mesh.points, cli.window), lp);
  }
  const MetricMeshStats s = metric_mesh_stats(mesh, field);
  Mesh tets = mesh;
  tets.tris = {};
  const VolumeCheck vc = check_volume(tets);
  std::fprintf(stderr,
               "adapt: %lld tets, %.1f %% edges of metric length in [0.707, 1.414], lengths "
               "%.3f..%.3f, metric mean ratio min %.3f mean %.3f, inverted %lld\n",
               static_cast<long long>(s.tets), 100 * s.unit_edge_share, s.min_length, s.max_length,
               s.min_quality, s.mean_quality, static_cast<long long>(vc.inverted));
  if (vc.inverted != 0) {
    throw MeshingError("adapt produced " + std::to_string(vc.inverted) + " inverted tets");
  }
  {
    PhaseTimer t(report, "write");
    write_mesh(mesh, cli.output);
    if (!cli.sol_output.empty()) write_metric_sol(cli.sol_output, field);
  }
  report.json()["input"] = cli.input;
  report.json()["output"] = cli.output;
  report.json()["parameters"] = {{"metric", cli.metric},       {"field", cli.field},
                                 {"complexity", cli.complexity}, {"norm", cli.norm},
                                 {"cycles", cli.cycles},
                                 {"gradation", cli.gradation}, {"hmin", cli.hmin},
                                 {"hmax", cli.hmax},           {"max_anisotropy", cli.max_aniso}};
  report.json()["counts"] = {{"points", mesh.points.size()},
                             {"tets", mesh.tets.size()},
                             {"splits", stats.splits},
                             {"collapses", stats.collapses},
                             {"edge_swaps", stats.edge_swaps},
                             {"face_swaps", stats.face_swaps},
                             {"moves", stats.moves}};
  report.json()["metric_quality"] = {{"unit_edge_share", s.unit_edge_share},
                                     {"complexity", metric_complexity(mesh, field)},
                                     {"min_length", s.min_length},
                                     {"max_length", s.max_length},
                                     {"min_mean_ratio", s.min_quality},
                                     {"mean_mean_ratio", s.mean_quality}};
  report.json()["valid"] = vc.valid();
  report.write(cli.report);
}

}  // namespace

Command add_adapt_command(CLI::App& app) {
  auto cli = std::make_shared<AdaptCli>();
  CLI::App* cmd = app.add_subcommand(
      "adapt", "anisotropic adaptation of a tet mesh to a metric (unit mesh by cavity operators)");
  cmd->add_option("input", cli->input, "tet mesh (.mesh .meshb .msh .vtu ...)")->required();
  cmd->add_option("-o,--output", cli->output, "adapted mesh (format by extension)")->required();
  cmd->add_option("--metric", cli->metric,
                  "ugawg-linear, ugawg-polar1, ugawg-polar2, or FILE.sol/.solb (one metric per "
                  "input vertex, mmg's convention)");
  cmd->add_option("--complexity", cli->complexity,
                  "Lp-optimal metric of the --field's Hessian with this complexity N (about the "
                  "vertex count)");
  cmd->add_option("--norm", cli->norm, "p of the Lp norm (>= 1, default 2)");
  cmd->add_option("--field", cli->field,
                  "image whose intensity Hessian gives the metric, or FILE.sol/.solb with one "
                  "scalar per input vertex");
  cmd->add_option("--hessian-window", cli->window,
                  "image Hessian: least-squares window radius in voxels (default 2)");
  cmd->add_option("--cycles", cli->cycles, "adaptation cycles (default 1)");
  cmd->add_option("--gradation", cli->gradation, "bound the size growth per unit length (>= 1)");
  cmd->add_option("--hmin", cli->hmin, "smallest size (mm)");
  cmd->add_option("--hmax", cli->hmax, "largest size (mm)");
  cmd->add_option("--max-anisotropy", cli->max_aniso, "largest ratio of sizes at a point");
  cmd->add_option("--sol-output", cli->sol_output, "write the metric at the output vertices");
  cmd->add_option("--report", cli->report, "write a JSON report");
  return {cmd, [cli] { run_adapt(*cli); }};
}

}  // namespace octomesh
