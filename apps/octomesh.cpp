// octomesh: finite-element meshes from images and implicit functions. One binary, subcommands.
#include <tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "common/errors.h"
#include "common/progress.h"

namespace {

// "3,7,12": integers separated by commas (a label list, never a file name we would accept).
bool is_label_list(const std::string& s) {
  bool digit = false;
  for (size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (std::isdigit(static_cast<unsigned char>(c))) {
      digit = true;
    } else if (c == ',' && digit) {
      digit = false;
    } else if (!(c == '-' && (i == 0 || s[i - 1] == ','))) {
      return false;
    }
  }
  return digit;
}

// --labels is a flag with an optional value, so CLI11 only takes its list as --labels=3,7. Users
// write `--labels 3,7` too: join such a pair into one argument before parsing (unless the next
// argument names an existing file, which then stays the positional input).
std::vector<std::string> join_label_lists(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::vector<std::string> out;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--labels" && i + 1 < args.size() && is_label_list(args[i + 1]) &&
        !std::filesystem::exists(args[i + 1])) {
      out.push_back("--labels=" + args[i + 1]);
      ++i;
    } else {
      out.push_back(args[i]);
    }
  }
  return out;
}

}  // namespace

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
    std::vector<std::string> args = join_label_lists(argc, argv);
    std::reverse(args.begin(), args.end());  // CLI11 takes a vector in reverse order
    app.name(std::filesystem::path(argv[0]).filename().string());
    app.parse(args);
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
