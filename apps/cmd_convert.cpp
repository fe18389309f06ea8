// octomesh convert IN OUT: between the mesh formats of mesh/mesh_io.h.
#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "apps/input.h"
#include "common/progress.h"
#include "mesh/mesh_io.h"

namespace octomesh {

namespace {
struct ConvertCli {
  std::string input;
  std::string output;
};
}  // namespace

Command add_convert_command(CLI::App& app) {
  auto cli = std::make_shared<ConvertCli>();
  CLI::App* cmd = app.add_subcommand("convert", "convert a mesh between file formats");
  cmd->add_option("input", cli->input, "mesh file: .vtu .vtp .msh .mesh .meshb .inp .exo .stl .ply .obj .off")
      ->required();
  cmd->add_option("output", cli->output, "output mesh file (format from the extension)")->required();
  return {cmd, [cli] {
            check_mesh_output(cli->output);
            const Mesh mesh = [&] {
              Progress p("read");
              return read_mesh(cli->input);
            }();
            {
              Progress p("write");
              write_mesh(mesh, cli->output);
            }
            if (!progress_quiet()) {
              std::fprintf(stderr,
                           "octomesh convert: %zu points, %zu tris, %zu quads, %zu tets, %zu "
                           "hexes -> %s\n",
                           mesh.points.size(), mesh.tris.size(), mesh.quads.size(),
                           mesh.tets.size(), mesh.hexes.size(), cli->output.c_str());
            }
          }};
}

}  // namespace octomesh
