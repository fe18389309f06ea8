// octomesh hex: uniform hexahedral meshes (dual of the signed grid at a starting octree level) or
// adaptive ones (--adaptive: 27-tree with transition blocks, hexmesh/hexahedralize.h), pillowed
// and smoothed.
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "apps/commands.h"
#include "apps/input.h"
#include "apps/octree_cli.h"
#include "apps/output_frame.h"
#include "apps/report.h"
#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/progress.h"
#include "hexmesh/hexahedralize.h"
#include "hexmesh/label_hexes.h"
#include "quality/hex_improve.h"
#include "quality/pillow.h"
#include "quality/report.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

struct HexCli {
  InputOptions input;
  HexOptions hex;
  OctreeCli octree;
  std::optional<double> iso;
  bool no_pillow = false;
  HexImproveOptions improve;
  std::string output;
  std::string report;
  OutputFrame frame = OutputFrame::kLps;
};

// --optimise 0: smoothing only: no condition-number optimisation, no compass search, no
// worst-hex-first ascent and no fitting sweeps (whose steps include a compass search), whatever
// the pipeline's own options ask for. improve_hexes' last approach of the boundary vertices still
// far from the surface stays (it only moves those).
void apply_optimise_flag(HexImproveOptions& o, int rounds) {
  o.optimisation_rounds = rounds;
  if (rounds > 0) return;
  o.maximin_rounds = 0;
  o.raise_below = 0.0;
  o.fit_iterations = 0;
}

// The improvement's phase times and the "improve" fields both hex pipelines report.
void report_improvement(Report& report, const HexImproveStats& is) {
  report.add_timing("improve_setup", is.seconds_setup);
  report.add_timing("smoothing", is.seconds_smooth);
  report.add_timing("fitting", is.seconds_fit);
  report.add_timing("optimisation", is.seconds_optimise);
  report.add_timing("compass_search", is.seconds_maximin);
  report.json()["improve"] = {{"min_scaled_jacobian_before", is.min_scaled_jacobian_before},
                              {"min_scaled_jacobian_after", is.min_scaled_jacobian_after},
                              {"mean_scaled_jacobian_before", is.mean_scaled_jacobian_before},
                              {"mean_scaled_jacobian_after", is.mean_scaled_jacobian_after},
                              {"fixed_vertices", is.fixed_vertices},
                              {"optimised_vertices", is.optimised_vertices}};
}

// hex --labels: one hex per labelled grid vertex (hexmesh/label_hexes.h), pillowed along the
// boundary and the interfaces (without the interfaces when a label's region is pinched there),
// smoothed with the interfaces fixed and no projection (the label surfaces are staircases).
void run_hex_labels(HexCli& cli, const LoadedInput& input, Report& report) {
  check_labels(input);
  LabelHexOptions lo;
  lo.labels = selected_labels(input, cli.input);
  lo.level = cli.hex.level;
  report.json()["input"] = input.description;
  LabelHexStats ls;
  Mesh mesh;
  {
    PhaseTimer t(report, "hexahedralize");
    mesh = hexahedralize_labels(input.volume, lo, &ls);
  }
  std::vector<std::int32_t> labels = mesh.hexes.material;
  std::sort(labels.begin(), labels.end());
  labels.erase(std::unique(labels.begin(), labels.end()), labels.end());
  report.json()["parameters"] = {{"labels", labels},
                                 {"level", ls.level},
                                 {"pillow", !cli.no_pillow},
                                 {"smoothing_iterations", cli.improve.smoothing_iterations},
                                 {"optimisation_rounds", cli.improve.optimisation_rounds}};
  report.json()["hexahedralize"] = {{"voxel_level", ls.voxel_level},
                                    {"level", ls.level},
                                    {"cell_voxels", ls.cell_voxels},
                                    {"manifold_fixes", ls.manifold_fixes},
                                    {"interface_points", ls.interface_points},
                                    {"boundary_points", ls.boundary_points},
                                    {"hexes", ls.hexes}};
  if (!cli.no_pillow) {
    PhaseTimer t(report, "pillow");
    PillowStats ps;
    bool along_interfaces = true;
    try {
      mesh = pillow(mesh, PillowOptions{}, nullptr, &ps);
    } catch (const MeshingError&) {
      along_interfaces = false;
      PillowOptions po;
      po.materials = false;
      ps = PillowStats{};
      mesh = pillow(mesh, po, nullptr, &ps);
    }
    report.json()["pillow"] = {{"new_hexes", ps.new_hexes},
                               {"new_points", ps.new_points},
                               {"boundary_faces", ps.boundary_faces},
                               {"interface_faces", ps.interface_faces},
                               {"along_interfaces", along_interfaces}};
  }
  {
    PhaseTimer t(report, "improve");
    HexImproveOptions io;
    io.smoothing_iterations = cli.improve.smoothing_iterations;
    apply_optimise_flag(io, cli.improve.optimisation_rounds);
    io.feature_angle_deg = 180.0;
    HexImproveStats is;
    improve_hexes(mesh, io, nullptr, &is);
    report_improvement(report, is);
  }
  {
    PhaseTimer t(report, "quality");
    const QualityReport q = compute_quality_report(mesh);
    report.json()["quality"] = to_json(q);
    if (!q.valid) {
      throw MeshingError("hex --labels: the mesh of '" + input.description +
                         "' is not valid, nothing written: " +
                         (q.problems.empty() ? std::string("?") : q.problems.front()));
    }
    // Per label: hex volume against the voxel volume of the label.
    std::map<std::int32_t, double> hex_volume, voxels;
    for (std::int32_t l : labels) {
      Mesh one;
      one.points = mesh.points;
      for (size_t h = 0; h < mesh.hexes.size(); ++h)
        if (mesh.hexes.material[h] == l) one.hexes.add(mesh.hexes.cells[h], l);
      hex_volume[l] = check_volume(one).total_volume;
    }
    const double voxel = std::fabs(input.volume.geometry.spacing.prod());
    for (std::int32_t l : input.volume.labels)
      if (hex_volume.count(l)) voxels[l] += voxel;
    nlohmann::json per = nlohmann::json::array();
    for (const auto& [l, v] : hex_volume)
      per.push_back({{"label", l}, {"volume_mm3", v}, {"voxel_volume_mm3", voxels[l]}});
    report.json()["labels"] = per;
  }
  write_in_frame(mesh, input.geometry(), cli.frame, cli.output, report);
  report.json()["counts"] = {{"points", mesh.points.size()},
                             {"hexes", mesh.hexes.size()},
                             {"labels", labels.size()}};
  report.write(cli.report);
  if (!progress_quiet()) {
    std::fprintf(stderr, "octomesh hex: %zu labels, %zu points, %zu hexes -> %s\n",
                 labels.size(), mesh.points.size(), mesh.hexes.size(), cli.output.c_str());
  }
}

void run_hex(HexCli& cli) {
  Report report("hex");
  check_output_path(cli.output);
  if (!cli.report.empty()) check_output_path(cli.report);
  LoadedInput input = [&] {
    PhaseTimer t(report, "read");
    return load_input(cli.input);
  }();
  if (cli.input.labels) {
    if (cli.iso || cli.hex.exterior || cli.hex.adaptive)
      throw InputError("hex --labels takes neither --iso, --exterior nor --adaptive");
    run_hex_labels(cli, input, report);
    return;
  }
  cli.hex.iso = resolve_isovalue(input, cli.iso);
  finalize_octree_options(cli.octree, input.geometry());
  cli.hex.octree = cli.octree.options;
  report.json()["input"] = input.description;
  report.json()["parameters"] = {{"iso", cli.hex.iso},
                                 {"exterior", cli.hex.exterior},
                                 {"level", cli.hex.level},
                                 {"max_cell_voxels", cli.hex.max_cell_voxels},
                                 {"pillow", !cli.no_pillow},
                                 {"smoothing_iterations", cli.improve.smoothing_iterations},
                                 {"optimisation_rounds", cli.improve.optimisation_rounds},
                                 {"adaptive", cli.hex.adaptive}};
  if (cli.hex.adaptive) {
    report.json()["parameters"]["refinements"] = cli.hex.refinement_levels;
    report.json()["parameters"]["octree"] = octree_parameters(cli.octree);
  }
  HexStats hs;
  Mesh mesh;
  const SurfaceProjector project = hex_isosurface_projector(*input.field, cli.hex.iso);
  const SurfaceDistance distance = hex_isosurface_distance(*input.field, cli.hex.iso);
  HexImproveOptions improve = hex_fit_options(input.geometry());
  improve.smoothing_iterations = cli.improve.smoothing_iterations;
  apply_optimise_flag(improve, cli.improve.optimisation_rounds);
  {
    PhaseTimer t(report, "hexahedralize");
    mesh = hexahedralize(*input.field, cli.hex, &hs);
  }
  if (!cli.no_pillow) {
    // As hexahedralize_pillowed(): the mesh of boxes when no layer keeps the QEF mesh valid.
    PillowStats ps;
    bool from_boxes = false;
    {
      PhaseTimer t(report, "pillow");
      try {
        mesh = pillow(mesh, PillowOptions{}, nullptr, &ps);
      } catch (const MeshingError&) {
        from_boxes = true;
      }
    }
    if (from_boxes) {
      HexOptions boxes = cli.hex;
      boxes.centres_only = true;
      {
        PhaseTimer t(report, "hexahedralize");
        mesh = hexahedralize(*input.field, boxes, &hs);
      }
      PhaseTimer t(report, "pillow");
      ps = PillowStats{};
      mesh = pillow(mesh, PillowOptions{}, nullptr, &ps);
    }
    report.json()["pillow"] = {{"new_hexes", ps.new_hexes},
                               {"new_points", ps.new_points},
                               {"reduced_depth", ps.reduced_depth},
                               {"unprojected", ps.unprojected},
                               {"from_boxes", from_boxes}};
  }
  report.json()["hexahedralize"] = {{"voxel_level", hs.voxel_level},
                                    {"level", hs.level},
                                    {"cell_voxels", hs.cell_voxels},
                                    {"coarser_sign_test_failures", hs.coarser_failures},
                                    {"manifold_fixes", hs.manifold_fixes},
                                    {"boundary_cells", hs.boundary_cells},
                                    {"untangled_points", hs.untangled_points},
                                    {"hexes", hs.hexes}};
  if (cli.hex.adaptive) {
    auto& h = report.json()["hexahedralize"];
    h["uniform_hexes"] = hs.region_vertices;
    h["octree_leaves"] = hs.octree_leaves;
    h["closure_refinements"] = hs.closure_refinements;
    h["leaves_per_level"] = std::vector<std::int64_t>(
        hs.leaves_per_level.begin(),
        hs.leaves_per_level.begin() + std::min<std::ptrdiff_t>(cli.hex.refinement_levels + 1, 6));
    h["transition_blocks"] = hs.transition_blocks;
    h["seconds_octree"] = hs.seconds_octree;
  }
  {
    PhaseTimer t(report, "improve");
    HexImproveStats is;
    improve_hexes(mesh, improve, project, &is, distance);
    report_improvement(report, is);
    report.json()["improve"].update({{"moves_accepted", is.moves_accepted},
                                {"moves_rejected", is.moves_rejected},
                                {"fit_sweeps", is.fit_sweeps},
                                {"fit_iterations", improve.fit_iterations},
                                {"maximin_rounds", improve.maximin_rounds},
                                {"raise_below", improve.raise_below},
                                {"surface_tolerance_mm", improve.surface_tolerance},
                                {"far_vertices", is.far_vertices},
                                {"max_surface_distance_mm", is.max_surface_distance}});
  }
  {
    PhaseTimer t(report, "quality");
    const QualityReport q = compute_quality_report(mesh);
    report.json()["quality"] = to_json(q);
    const BoundaryDistance bd = boundary_distance(mesh, *input.field, cli.hex.iso);
    report.json()["boundary_distance"] = {{"vertices", bd.vertices},
                                          {"max_voxels", bd.max_voxels},
                                          {"mean_voxels", bd.mean_voxels},
                                          {"beyond_half_voxel", bd.beyond_half_voxel}};
    if (!q.valid) {
      throw MeshingError("hex: the mesh of '" + input.description +
                         "' is not valid, nothing written: " +
                         (q.problems.empty() ? std::string("?") : q.problems.front()));
    }
  }
  write_in_frame(mesh, input.geometry(), cli.frame, cli.output, report);
  report.json()["counts"] = {{"points", mesh.points.size()}, {"hexes", mesh.hexes.size()}};
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double peak_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss: KiB
  report.json()["peak_memory_mb"] = peak_mb;
  report.write(cli.report);
  if (!progress_quiet()) {
    std::fprintf(stderr,
                 "octomesh hex: level %d (%lld-voxel cells), %zu points, %zu hexes, peak memory "
                 "%.0f MB -> %s\n",
                 hs.level, static_cast<long long>(hs.cell_voxels), mesh.points.size(),
                 mesh.hexes.size(), peak_mb, cli.output.c_str());
  }
}

}  // namespace

Command add_hex_command(CLI::App& app) {
  auto cli = std::make_shared<HexCli>();
  CLI::App* cmd = app.add_subcommand("hex", "hexahedral mesh (dual of the signed grid), pillowed");
  add_input_options(cmd, cli->input, true);
  cmd->add_option("--iso", cli->iso, "isovalue: the solid is where value >= iso");
  cmd->add_option("-o,--output", cli->output, "output mesh: .vtu .msh .mesh .meshb .inp .exo")
      ->required();
  cmd->add_flag("--exterior", cli->hex.exterior, "mesh the image box minus the solid");
  cmd->add_flag("--no-pillow", cli->no_pillow, "no boundary layer (pillowing)");
  cmd->add_option("--level", cli->hex.level,
                  "octree level of the grid (0 root .. voxel level); default: the coarsest level "
                  "that passes the sign test, within --max-cell");
  cmd->add_option("--max-cell", cli->hex.max_cell_voxels,
                  "automatic level: widest cell in voxels (default 2)");
  cmd->add_flag("--adaptive", cli->hex.adaptive,
                "adaptive: cubes of up to 3^R grid hexes inside (see --refinements, --error-tol, "
                "--min-level, --max-level, --roi), conforming by transition blocks");
  cmd->add_option("--refinements", cli->hex.refinement_levels,
                  "adaptive: 3-refinement levels from the coarsest cube to the grid (0..5, "
                  "default 3)");
  add_octree_options(cmd, cli->octree);
  cmd->add_option("--smooth", cli->improve.smoothing_iterations, "smoothing sweeps (default 8)");
  cmd->add_option("--optimise", cli->improve.optimisation_rounds,
                  "condition-number optimisation rounds (default 4; 0: smoothing only, no "
                  "optimisation, compass search or fitting sweeps)");
  add_output_frame_option(cmd, cli->frame);
  cmd->add_option("--report", cli->report, "write a JSON report");
  return {cmd, [cli] { run_hex(*cli); }};
}

}  // namespace octomesh
