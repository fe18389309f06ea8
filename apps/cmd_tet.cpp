// octomesh tet: tetrahedral meshes of the region inside an isosurface, outside it (--exterior) or
// between two isosurfaces (--interval LO HI) (tetmesh/tetrahedralize.h), or of every label
// region of a label image (--labels, apps/tet_labels.h),
// then quality improvement (quality/tet_improve.h) unless --no-improve.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <vector>

#include "apps/commands.h"
#include "apps/input.h"
#include "apps/octree_cli.h"
#include "apps/output_frame.h"
#include "apps/report.h"
#include "apps/tet_labels.h"
#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/progress.h"
#include "hexmesh/hexahedralize.h"
#include "quality/report.h"
#include "quality/tet_improve.h"
#include "tetmesh/tet_improve_options.h"
#include "tetmesh/tetrahedralize.h"

namespace octomesh {

namespace {

struct TetCli {
  InputOptions input;
  OctreeCli octree;
  TetOptions tet;
  std::optional<double> iso;
  bool exterior = false;
  std::vector<double> interval;
  bool no_improve = false;
  bool fixed_interfaces = false;
  std::optional<double> max_size;
  std::string output;
  std::string report;
  OutputFrame frame = OutputFrame::kLps;
};

void check_region_options(TetCli& cli) {
  if (cli.exterior && !cli.interval.empty()) {
    throw InputError("--exterior and --interval: choose one region");
  }
  if (!cli.interval.empty()) {
    if (cli.interval.size() != 2 || !(cli.interval[0] < cli.interval[1])) {
      std::ostringstream msg;
      msg << "--interval: need LO HI with LO < HI, got";
      for (double v : cli.interval) msg << ' ' << v;
      throw InputError(msg.str());
    }
    if (cli.iso) throw InputError("--interval LO HI replaces --iso: give one of them");
    cli.tet.region = TetRegion::kInterval;
    cli.tet.interval_lo = cli.interval[0];
    cli.tet.interval_hi = cli.interval[1];
  } else if (cli.exterior) {
    cli.tet.region = TetRegion::kExterior;
  }
}

// --max-size MM: a positive, finite size (the voxel and --max-level checks are tetrahedralize's).
void check_max_size(TetCli& cli) {
  if (!cli.max_size) return;
  const double mm = *cli.max_size;
  if (!std::isfinite(mm) || !(mm > 0.0)) {
    std::ostringstream msg;
    msg << "--max-size: need a positive size in mm, got " << mm;
    throw InputError(msg.str());
  }
  cli.tet.max_size = mm;
}

void run_tet(TetCli& cli) {
  Report report("tet");
  check_output_path(cli.output);
  if (!cli.report.empty()) check_output_path(cli.report);
  if (cli.input.labels) {
    // Multi-material tets (apps/tet_labels.h).
    if (cli.iso || cli.exterior || !cli.interval.empty() || cli.tet.adaptive)
      throw InputError("tet --labels takes neither --iso, --exterior, --interval nor --adaptive");
    if (cli.max_size) throw InputError("tet --labels does not take --max-size (not available yet)");
    run_tet_labels(
        {cli.input, !cli.no_improve, !cli.fixed_interfaces, cli.output, cli.report, cli.frame},
        report);
    return;
  }
  if (cli.fixed_interfaces) throw InputError("--fixed-interfaces is for tet --labels only");
  check_region_options(cli);
  check_max_size(cli);
  LoadedInput input = [&] {
    PhaseTimer t(report, "read");
    return load_input(cli.input);
  }();
  if (cli.tet.region != TetRegion::kInterval) cli.tet.iso = resolve_isovalue(input, cli.iso);
  finalize_octree_options(cli.octree, input.geometry());
  cli.tet.octree = cli.octree.options;
  report.json()["input"] = input.description;
  const char* region = cli.tet.region == TetRegion::kInside     ? "inside"
                       : cli.tet.region == TetRegion::kExterior ? "exterior"
                                                                : "interval";
  report.json()["parameters"] = {{"region", region},
                                 {"iso", cli.tet.iso},
                                 {"interval", cli.interval},
                                 {"adaptive", cli.tet.adaptive},
                                 {"max_size", cli.tet.max_size},
                                 {"improve", !cli.no_improve},
                                 {"octree", octree_parameters(cli.octree)}};
  Mesh mesh;
  TetStats stats;
  {
    PhaseTimer t(report, "tetrahedralize");
    try {
      mesh = tetrahedralize(*input.field, cli.tet, &stats);
    } catch (const EmptyRegionError& e) {
      // An isovalue or interval inside the data range that no sample reaches: nothing to mesh.
      throw InputError(std::string(e.what()) + " in '" + input.description +
                       "': nothing to mesh; choose another isovalue or interval");
    }
  }
  report.json()["tetrahedralize"] = {{"tets", stats.tets},
                                     {"points", stats.points},
                                     {"boundary_points", stats.boundary_points},
                                     {"boundary_triangles", stats.boundary_triangles},
                                     {"pyramids", stats.pyramids},
                                     {"diamonds", stats.diamonds},
                                     {"steiner_points", stats.steiner_points},
                                     {"split_across", stats.split_across},
                                     {"unresolved", stats.unresolved},
                                     {"unresolved_pyramids", stats.unresolved_pyramids},
                                     {"sheet_conflicts", stats.sheet_conflicts},
                                     {"band_points", stats.band_points},
                                     {"band_tets", stats.band_tets},
                                     {"leaves", stats.leaves},
                                     {"largest_inside_leaf", stats.largest_inside_leaf},
                                     {"seconds_surface", stats.seconds_surface},
                                     {"seconds_tets", stats.seconds_tets},
                                     {"relocated_vertices", stats.relocated_vertices},
                                     {"kernel_moves", stats.kernel_moves},
                                     {"kernel_fans", stats.kernel_fans},
                                     {"cavities", stats.cavities},
                                     {"unresolved_cavities", stats.unresolved_cavities},
                                     {"non_positive_tets", stats.non_positive_tets}};
  if (!cli.no_improve) {
    PhaseTimer t(report, "improve");
    // Boundary vertices along the isosurface, fitting, caps and clusters inside one
    // (tetmesh/tet_improve_options.h, shared with bench/tet_bench).
    const TetImproveStats s = improve_tets(mesh, tet_improve_options(*input.field, cli.tet));
    report.json()["improve"] = {{"moves", s.moves},
                                {"boundary_moves", s.boundary_moves},
                                {"edge_removals", s.edge_removals},
                                {"face_swaps", s.face_swaps},
                                {"contractions", s.contractions},
                                {"boundary_contractions", s.boundary_contractions},
                                {"optimised", s.optimised},
                                {"fits", s.fits},
                                {"fits_refused", s.fits_refused},
                                {"far_before", s.far_before},
                                {"far_after", s.far_after},
                                {"caps_removed", s.caps_removed},
                                {"clusters", s.clusters},
                                {"voids_filled", s.voids_filled},
                                {"rounds", s.rounds},
                                {"bad_before", s.bad_before},
                                {"bad_after", s.bad_after},
                                {"refused", s.refused},
                                // Minima over the positive tets (a non-positive tet has no
                                // quality): with the inverted counts beside them.
                                {"inverted_before", s.inverted_before},
                                {"inverted_after", s.inverted_after},
                                {"min_mean_ratio_before", s.min_positive_mean_ratio_before},
                                {"min_mean_ratio_after", s.min_positive_mean_ratio_after},
                                {"min_dihedral_before", s.min_positive_dihedral_before},
                                {"min_dihedral_after", s.min_positive_dihedral_after}};
  }
  if (cli.tet.region != TetRegion::kExterior) {
    // The distance of the boundary vertices (kTagBoundary) to the isosurface (an interval
    // volume's: the nearer of its two), in voxels.
    PhaseTimer t(report, "boundary_distance");
    const bool interval = cli.tet.region == TetRegion::kInterval;
    const SurfaceDistance distance =
        isosurface_distance(*input.field, interval ? cli.tet.interval_lo : cli.tet.iso);
    const SurfaceDistance distance_hi =
        interval ? isosurface_distance(*input.field, cli.tet.interval_hi) : SurfaceDistance{};
    const double voxel = input.geometry().spacing.minCoeff();
    std::vector<double> d;
    for (size_t v = 0; v < mesh.points.size() && v < mesh.point_tags.size(); ++v)
      if (mesh.point_tags[v] & kTagBoundary)
        d.push_back((interval ? std::min(distance(mesh.points[v]), distance_hi(mesh.points[v]))
                              : distance(mesh.points[v])) /
                    voxel);
    double sum = 0.0, worst = 0.0;
    std::int64_t beyond = 0;
    for (double x : d) {
      sum += x;
      worst = std::max(worst, x);
      beyond += x > 0.5;
    }
    report.json()["boundary_distance"] = {{"vertices", d.size()},
                                          {"mean_voxels", d.empty() ? 0.0 : sum / d.size()},
                                          {"max_voxels", worst},
                                          {"beyond_half_voxel", beyond}};
  }
  {
    PhaseTimer t(report, "quality");
    const QualityReport q = compute_quality_report(mesh);
    report.json()["quality"] = to_json(q);
  }
  write_in_frame(mesh, input.geometry(), cli.frame, cli.output, report);
  report.json()["counts"] = {{"points", mesh.points.size()}, {"tets", mesh.tets.size()}};
  report.write(cli.report);
  if (!progress_quiet()) {
    std::fprintf(stderr, "octomesh tet: %zu points, %zu tets -> %s\n", mesh.points.size(),
                 mesh.tets.size(), cli.output.c_str());
  }
}

}  // namespace

Command add_tet_command(CLI::App& app) {
  auto cli = std::make_shared<TetCli>();
  CLI::App* cmd = app.add_subcommand(
      "tet", "tetrahedral mesh of value >= iso, its exterior, an interval volume or label regions (--labels)");
  add_input_options(cmd, cli->input, true);
  cmd->add_option("--iso", cli->iso, "isovalue: the solid is where value >= iso");
  cmd->add_option("-o,--output", cli->output, "output mesh: .vtu .msh .mesh .meshb .inp .exo")
      ->required();
  cmd->add_flag("--adaptive", cli->tet.adaptive, "adaptive octree (see --error-tol)");
  cmd->add_flag("--exterior", cli->exterior,
                "the region value <= iso, between the isosurface and the image box");
  cmd->add_option("--interval", cli->interval,
                  "LO HI: the interval volume LO <= value <= HI between two isosurfaces (instead of --iso)")
      ->expected(2);
  cmd->add_option("--max-size", cli->max_size,
                  "MM: no cell larger than MM mm (adaptive: the octree's coarsest level allowed)");
  cmd->add_flag("--no-improve", cli->no_improve, "skip the quality improvement");
  cmd->add_flag("--fixed-interfaces", cli->fixed_interfaces,
                "--labels: improvement keeps the label surface's vertices where they are (default: "
                "they slide along it)");
  add_octree_options(cmd, cli->octree);
  add_output_frame_option(cmd, cli->frame);
  cmd->add_option("--report", cli->report, "write a JSON report");
  return {cmd, [cli] { run_tet(*cli); }};
}

}  // namespace octomesh
