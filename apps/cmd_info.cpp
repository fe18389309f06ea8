// octomesh info INPUT: what an image holds (placeholder until volumes/volume_stats.h lands).
#include "apps/commands.h"
namespace octomesh {
Command add_info_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("info", "dims, spacing, origin, direction, value range");
  return {cmd, [] {}};
}
}  // namespace octomesh
