// The subcommands of the octomesh binary. Each add_* registers one subcommand on `app` with its
// options and returns the function that runs it once the command line is parsed. The functions
// throw InputError (exit code 2) or MeshingError (exit code 1).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace octomesh {

struct Command {
  CLI::App* app;
  std::function<void()> run;
};

Command add_info_command(CLI::App& app);
Command add_surface_command(CLI::App& app);
Command add_tet_command(CLI::App& app);
Command add_hex_command(CLI::App& app);
Command add_adapt_command(CLI::App& app);
Command add_quality_command(CLI::App& app);
Command add_convert_command(CLI::App& app);
Command add_render_command(CLI::App& app);

}  // namespace octomesh
