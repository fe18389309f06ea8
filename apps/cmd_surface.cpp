// octomesh surface: dual-contouring isosurfaces (uniform or adaptive, tris or quads; --adaptive
// --quads: all quads, hexmesh/adaptive_quads.h), or with --labels the interfaces between the
// labels of a segmentation.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <optional>

#include "apps/commands.h"
#include "apps/input.h"
#include "apps/octree_cli.h"
#include "apps/output_frame.h"
#include "apps/report.h"
#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/progress.h"
#include "contour/labels_dc.h"
#include "contour/surface.h"
#include "hexmesh/adaptive_quads.h"
#include "quality/report.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

struct SurfaceCli {
  InputOptions input;
  OctreeCli octree;
  SurfaceOptions surface;
  std::optional<double> iso;
  std::optional<double> quad_tol;
  std::optional<int> max_cell;
  std::string output;
  std::string report;
  OutputFrame frame = OutputFrame::kLps;
};

// Per label region: its surface's checks, and its enclosed volume beside its voxel volume.
// Returns whether every region is a closed, oriented manifold without degenerate triangle and
// the whole interface mesh has no self-intersecting pair.
bool label_regions_report(const Volume& volume, const LabelContour& contour,
                          const QualityReport& q, nlohmann::json& out) {
  std::vector<std::int64_t> voxels(contour.labels.size(), 0);
  for (std::int32_t l : volume.labels) {
    const auto it = std::lower_bound(contour.labels.begin(), contour.labels.end(), l);
    if (it != contour.labels.end() && *it == l) ++voxels[static_cast<size_t>(it - contour.labels.begin())];
  }
  const std::vector<Mesh> regions = label_region_surfaces(contour.mesh, contour.labels);
  const double voxel = volume.geometry.spacing.prod();
  bool all = q.self_intersecting_pairs == 0;
  std::int64_t closed = 0;
  out = nlohmann::json::array();
  for (size_t i = 0; i < regions.size(); ++i) {
    const SurfaceCheck c = check_surface(regions[i]);
    const bool ok = c.closed_manifold() && c.oriented() && c.degenerate_faces == 0;
    closed += ok;
    all = all && ok;
    out.push_back({{"label", contour.labels[i]},
                   {"triangles", c.triangles},
                   {"closed_manifold", c.closed_manifold()},
                   {"oriented", c.oriented()},
                   {"degenerate", c.degenerate_faces},
                   {"components", c.components},
                   {"euler_characteristic", c.euler_characteristic},
                   {"volume_mm3", c.enclosed_volume},
                   {"voxel_volume_mm3", static_cast<double>(voxels[i]) * voxel}});
  }
  if (!progress_quiet()) {
    std::fprintf(stderr, "octomesh surface: %lld of %zu label regions closed oriented manifolds, "
                 "%lld self-intersecting pairs\n",
                 static_cast<long long>(closed), regions.size(),
                 static_cast<long long>(q.self_intersecting_pairs));
  }
  return all;
}

// surface --labels: the interfaces between the labels of a segmentation (contour/labels_dc.h).
void run_label_surface(SurfaceCli& cli, LoadedInput& input, Report& report) {
  check_labels(input);
  LabelContourOptions options;
  options.labels = selected_labels(input, cli.input);
  if (cli.surface.adaptive || cli.surface.quads || cli.iso) {
    throw InputError("surface --labels takes neither --iso, --adaptive nor --quads");
  }
  LabelContour contour;
  {
    PhaseTimer t(report, "contour");
    contour = contour_labels(input.volume, options);
  }
  Mesh& mesh = contour.mesh;
  report.json()["input"] = input.description;
  report.json()["parameters"] = {{"labels", contour.labels}};
  bool valid = false;
  {
    PhaseTimer t(report, "quality");
    const QualityReport q = compute_quality_report(mesh);
    report.json()["quality"] = to_json(q);
    valid = label_regions_report(input.volume, contour, q, report.json()["regions"]);
  }
  write_in_frame(mesh, input.geometry(), cli.frame, cli.output, report);
  report.json()["valid"] = valid;
  report.json()["counts"] = {{"points", mesh.points.size()},
                             {"triangles", mesh.tris.size()},
                             {"labels", contour.labels.size()},
                             {"cone_cells", contour.cone_cells},
                             {"tet_cells", contour.tet_cells}};
  report.write(cli.report);
  if (!progress_quiet()) {
    std::fprintf(stderr, "octomesh surface: %zu labels, %zu points, %zu triangles -> %s\n",
                 contour.labels.size(), mesh.points.size(), mesh.tris.size(), cli.output.c_str());
  }
}

void run_surface(SurfaceCli& cli) {
  Report report("surface");
  check_mesh_output(cli.output);
  if (!cli.report.empty()) check_output_path(cli.report);
  LoadedInput input = [&] {
    PhaseTimer t(report, "read");
    return load_input(cli.input);
  }();
  if (cli.input.labels) {
    run_label_surface(cli, input, report);
    return;
  }
  cli.surface.iso = resolve_isovalue(input, cli.iso);
  finalize_octree_options(cli.octree, input.geometry());
  cli.surface.octree = cli.octree.options;

  report.json()["input"] = input.description;
  report.json()["parameters"] = {{"iso", cli.surface.iso},
                                 {"adaptive", cli.surface.adaptive},
                                 {"quads", cli.surface.quads},
                                 {"collapse_tol", cli.surface.collapse_tol},
                                 {"octree", octree_parameters(cli.octree)}};
  const bool adaptive_quads = cli.surface.adaptive && cli.surface.quads;
  if ((cli.quad_tol || cli.max_cell) && !adaptive_quads) {
    throw InputError("--quad-tol and --max-cell need --adaptive --quads");
  }
  Mesh mesh;
  if (adaptive_quads) {
    // All quads: the coarse uniform quad surface refined by the 3-refinement templates.
    AdaptiveQuadOptions o;
    o.iso = cli.surface.iso;
    if (cli.quad_tol) o.tolerance = *cli.quad_tol;
    if (cli.max_cell) o.max_cell_voxels = *cli.max_cell;
    AdaptiveQuadStats st;
    {
      PhaseTimer t(report, "contour");
      mesh = adaptive_quad_surface(*input.field, o, &st);
    }
    report.json()["parameters"]["quad_tol"] = o.tolerance;
    report.json()["parameters"]["max_cell"] = o.max_cell_voxels;
    report.json()["adaptive_quads"] = {{"level", st.level},
                                       {"cell_voxels", st.cell_voxels},
                                       {"refinement_levels", st.refinement_levels},
                                       {"coarse_quads", st.coarse_quads},
                                       {"leaves_per_level", st.leaves_per_level},
                                       {"split_for_distance", st.split_for_distance},
                                       {"split_for_closure", st.split_for_closure},
                                       {"split_for_folds", st.split_for_folds},
                                       {"pulled_points", st.pulled_points},
                                       {"folded_quads", st.folded_quads}};
    // A folded quad makes the surface invalid (on images the voxel-level sign test leaves no
    // coarse level, and the projector folds quads at staircase corners): refuse it rather than
    // write it.
    if (st.folded_quads > 0) {
      throw MeshingError("--adaptive --quads: " + std::to_string(st.folded_quads) +
                         " quads of '" + input.description +
                         "' still fold after refinement; nothing written (use --quads)");
    }
  } else {
    PhaseTimer t(report, "contour");
    mesh = extract_surface(*input.field, cli.surface);
  }
  if (mesh.tris.empty() && mesh.quads.empty()) {
    throw MeshingError("isovalue " + std::to_string(cli.surface.iso) + " crosses no cell of '" +
                       input.description + "': the surface is empty, nothing written");
  }
  {
    PhaseTimer t(report, "quality");
    const QualityReport q = compute_quality_report(mesh);
    report.json()["quality"] = to_json(q);
  }
  write_in_frame(mesh, input.geometry(), cli.frame, cli.output, report);
  report.json()["counts"] = {{"points", mesh.points.size()},
                             {"triangles", mesh.tris.size()},
                             {"quads", mesh.quads.size()}};
  report.write(cli.report);
  if (!progress_quiet()) {
    std::fprintf(stderr, "octomesh surface: %zu points, %zu triangles, %zu quads -> %s\n",
                 mesh.points.size(), mesh.tris.size(), mesh.quads.size(), cli.output.c_str());
  }
}

}  // namespace

Command add_surface_command(CLI::App& app) {
  auto cli = std::make_shared<SurfaceCli>();
  CLI::App* cmd = app.add_subcommand("surface", "isosurface by dual contouring (uniform or adaptive)");
  add_input_options(cmd, cli->input, true);
  cmd->add_option("--iso", cli->iso, "isovalue: the solid is where value >= iso");
  cmd->add_option("-o,--output", cli->output,
                  "output mesh: .vtp .vtu .stl .ply .obj .off .mesh .meshb .msh .inp .exo")
      ->required();
  cmd->add_flag("--adaptive", cli->surface.adaptive,
                "adaptive octree (see --error-tol), then edges collapsed across its leaves (see "
                "--collapse-tol)");
  cli->surface.collapse_tol = kCliCollapseTol;
  cmd->add_option("--collapse-tol", cli->surface.collapse_tol,
                  "--adaptive triangles: merge vertices across octree leaves while every vertex, "
                  "face centroid and new edge midpoint stays within this distance (voxels) of the "
                  "isosurface, keeping topology and without self-intersections (0: one vertex per "
                  "leaf)")
      ->check(CLI::NonNegativeNumber)
      ->default_val(kCliCollapseTol);
  cmd->add_flag("--quads", cli->surface.quads,
                "quads instead of triangles (with --adaptive: all quads, the uniform quad surface "
                "of a coarse grid refined by 3-refinement templates)");
  cmd->add_option("--quad-tol", cli->quad_tol,
                  "--adaptive --quads: split quads whose patch is further than this from the "
                  "isosurface (voxels, default 0.25)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-cell", cli->max_cell,
                  "--adaptive --quads: the widest coarse cell (voxels, default 8; the level is the "
                  "coarsest passing the sign test)")
      ->check(CLI::PositiveNumber);
  add_octree_options(cmd, cli->octree);
  add_output_frame_option(cmd, cli->frame);
  cmd->add_option("--report", cli->report, "write a JSON report");
  return {cmd, [cli] { run_surface(*cli); }};
}

}  // namespace octomesh
