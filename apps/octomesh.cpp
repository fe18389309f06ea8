// octomesh: finite-element meshes from images and implicit functions. One binary, subcommands.
#include <tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <new>
#include <vector>

#include "apps/commands.h"
#include "common/errors.h"
#include "common/progress.h"

int main(int argc, char** argv) {
  CLI::App app{"octomesh: adaptive surface, tetrahedral and hexahedral meshes from images "
               "and implicit functions"};
  app.set_version_flag("--version", "octomesh 0.1.0");
  app.require_subcommand(1);
  app.fallthrough();  // global options may also follow the subcommand
  int threads = 0;
  bool quiet = false;
  app.add_option("--threads", threads, "worker threads (0: all cores)")->check(CLI::NonNegativeNumber);
  app.add_flag("--quiet,-q", quiet, "no progress on stderr");

  const std::vector<octomesh::Command> commands = {
      octomesh::add_info_command(app),    octomesh::add_surface_command(app),
      octomesh::add_tet_command(app),     octomesh::add_hex_command(app),
      octomesh::add_adapt_command(app),
      octomesh::add_quality_command(app), octomesh::add_convert_command(app),
      octomesh::add_render_command(app),
  };

  try {
    app.parse(argc, argv);
    octomesh::set_progress_quiet(quiet);
    std::unique_ptr<tbb::global_control> thread_limit;
    if (threads > 0) {
      thread_limit = std::make_unique<tbb::global_control>(
          tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
    }
    for (const auto& c : commands) {
      if (c.app->parsed()) c.run();
    }
  } catch (const CLI::ParseError& e) {
    // --help and --version print and succeed; a usage error is one line, like every error.
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "octomesh: error: %s (see --help)\n", e.what());
    return 2;
  } catch (const octomesh::InputError& e) {
    std::fprintf(stderr, "octomesh: error: %s\n", e.what());
    return 2;
  } catch (const octomesh::MeshingError& e) {
    std::fprintf(stderr, "octomesh: meshing failed: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "octomesh: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "octomesh: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}
