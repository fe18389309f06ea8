// octomesh surface: dual-contouring isosurfaces (uniform or adaptive, tris or quads).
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
#include "contour/surface.h"
#include "mesh/mesh_io.h"
#include "quality/report.h"

namespace octomesh {

namespace {

struct SurfaceCli {
  InputOptions input;
  OctreeCli octree;
  SurfaceOptions surface;
  std::optional<double> iso;
  std::string output;
  std::string report;
  OutputFrame frame = OutputFrame::kLps;
};

void run_surface(SurfaceCli& cli) {
  Report report("surface");
  check_mesh_output(cli.output);
  if (!cli.report.empty()) check_output_path(cli.report);
  LoadedInput input = [&] {
    PhaseTimer t(report, "read");
    return load_input(cli.input);
  }();
  if (cli.input.labels) {
    check_labels(input);
    throw InputError("surface --labels (multi-material interfaces) is not available yet");
  }
  cli.surface.iso = resolve_isovalue(input, cli.iso);
  finalize_octree_options(cli.octree, input.geometry());
  cli.surface.octree = cli.octree.options;

  report.json()["input"] = input.description;
  report.json()["parameters"] = {{"iso", cli.surface.iso},
                                 {"adaptive", cli.surface.adaptive},
                                 {"quads", cli.surface.quads},
                                 {"octree", octree_parameters(cli.octree)}};
  Mesh mesh;
  {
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
  apply_output_frame(mesh, input.geometry(), cli.frame);
  {
    PhaseTimer t(report, "write");
    write_mesh(mesh, cli.output);
  }
  report.json()["output"] = cli.output;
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
  cmd->add_flag("--adaptive", cli->surface.adaptive, "adaptive octree (see --error-tol)");
  cmd->add_flag("--quads", cli->surface.quads, "quads instead of triangles");
  add_octree_options(cmd, cli->octree);
  add_output_frame_option(cmd, cli->frame);
  cmd->add_option("--report", cli->report, "write a JSON report");
  return {cmd, [cli] { run_surface(*cli); }};
}

}  // namespace octomesh
