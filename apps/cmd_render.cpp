// octomesh render MESH -o PICTURE.png: an off-screen VTK picture of a mesh file.
#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "apps/render.h"
#include "apps/virtual_display.h"
#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/progress.h"
#include "mesh/mesh_io.h"

namespace octomesh {

namespace {
struct RenderCli {
  std::string input;
  std::string output;
  RenderOptions options;
  bool no_edges = false;
};
}  // namespace

Command add_render_command(CLI::App& app) {
  auto cli = std::make_shared<RenderCli>();
  CLI::App* cmd = app.add_subcommand(
      "render", "PNG picture of a mesh (volume meshes are cut open to show the inside)");
  cmd->add_option("mesh", cli->input, "mesh file")->required();
  cmd->add_option("-o,--output", cli->output, "the PNG file to write")->required();
  cmd->add_option("--size", cli->options.width, "picture width in pixels (height: 3/4 of it)")
      ->check(CLI::Range(64, 8192));
  cmd->add_option("--azimuth", cli->options.azimuth, "camera azimuth in degrees");
  cmd->add_option("--elevation", cli->options.elevation, "camera elevation in degrees");
  cmd->add_option("--clip-axis", cli->options.clip_axis, "volume meshes: normal of the cut")
      ->check(CLI::IsMember({'x', 'y', 'z'}));
  cmd->add_flag("--no-edges", cli->no_edges, "do not draw cell edges");
  return {cmd, [cli] {
            if (file_extension(cli->output) != ".png") {
              throw InputError("render: output '" + cli->output + "' must end in .png");
            }
            check_output_path(cli->output);
            // Xvfb is forked before any progress thread exists.
            VirtualDisplay display;
            const Mesh mesh = [&] {
              Progress p("read");
              return read_mesh(cli->input);
            }();
            Progress p("render");
            cli->options.height = cli->options.width * 3 / 4;
            cli->options.edges = !cli->no_edges;
            render_mesh_png(mesh, cli->output, cli->options);
          }};
}

}  // namespace octomesh
