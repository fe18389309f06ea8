// octomesh info INPUT: what an image holds: grid geometry, pixel type, value range, percentiles,
// and for label images every label with its voxel count.
#include <cstdio>
#include <memory>
#include <sstream>

#include "apps/commands.h"
#include "apps/input.h"
#include "apps/report.h"
#include "common/atomic_file.h"
#include "volumes/volume_stats.h"

namespace octomesh {

namespace {

struct InfoCli {
  InputOptions input;
  std::string report;
};

std::string vec(const Vec3& v) {
  char s[96];
  std::snprintf(s, sizeof(s), "%.6g %.6g %.6g", v.x(), v.y(), v.z());
  return s;
}

std::string text(const VolumeInfo& info, const std::string& name) {
  std::ostringstream s;
  const auto& g = info.geometry;
  s << "file        " << name << "\n";
  s << "dims        " << g.dims[0] << " x " << g.dims[1] << " x " << g.dims[2] << "  ("
    << info.voxel_count << " voxels)\n";
  s << "spacing     " << vec(g.spacing) << " mm\n";
  s << "origin      " << vec(g.origin) << " mm (LPS)\n";
  s << "direction   " << vec(g.direction.col(0)) << " | " << vec(g.direction.col(1)) << " | "
    << vec(g.direction.col(2)) << "\n";
  s << "bounds      " << vec(info.physical_bounds.first) << "  to  "
    << vec(info.physical_bounds.second) << " mm\n";
  s << "pixel type  " << info.pixel_type << (info.labels ? " (read as labels)" : "") << "\n";
  s << "range       " << info.min << " to " << info.max << ", mean " << info.mean << "\n";
  s << "percentiles";
  for (size_t i = 0; i < kVolumePercentileLevels.size(); ++i) {
    s << "  p" << kVolumePercentileLevels[i] << "=" << info.percentiles[i];
  }
  s << "\n";
  if (info.labels) {
    s << "labels      " << info.label_counts.size() << " (label: voxels)\n";
    for (const auto& l : info.label_counts) s << "  " << l.label << ": " << l.voxels << "\n";
  }
  return s.str();
}

nlohmann::json json(const VolumeInfo& info) {
  const auto& g = info.geometry;
  auto v3 = [](const Vec3& v) { return std::vector<double>{v.x(), v.y(), v.z()}; };
  nlohmann::json j = {
      {"dims", {g.dims[0], g.dims[1], g.dims[2]}},
      {"spacing", v3(g.spacing)},
      {"origin", v3(g.origin)},
      {"direction", {v3(g.direction.col(0)), v3(g.direction.col(1)), v3(g.direction.col(2))}},
      {"bounds", {v3(info.physical_bounds.first), v3(info.physical_bounds.second)}},
      {"pixel_type", info.pixel_type},
      {"labels", info.labels},
      {"voxels", info.voxel_count},
      {"min", info.min},
      {"max", info.max},
      {"mean", info.mean}};
  for (size_t i = 0; i < kVolumePercentileLevels.size(); ++i) {
    j["percentiles"]["p" + std::to_string(static_cast<int>(kVolumePercentileLevels[i]))] =
        info.percentiles[i];
  }
  if (info.labels) {
    for (const auto& l : info.label_counts) {
      j["label_counts"].push_back({{"label", l.label}, {"voxels", l.voxels}});
    }
  }
  return j;
}

}  // namespace

Command add_info_command(CLI::App& app) {
  auto cli = std::make_shared<InfoCli>();
  CLI::App* cmd = app.add_subcommand(
      "info", "dims, spacing, origin, direction, pixel type, value range, percentiles, labels");
  add_input_options(cmd, cli->input, false);
  cmd->add_option("--report", cli->report, "write the same as JSON");
  return {cmd, [cli] {
            if (!cli->report.empty()) check_output_path(cli->report);
            Report report("info");
            const LoadedInput input = [&] {
              PhaseTimer t(report, "read");
              return load_input(cli->input);
            }();
            const VolumeInfo info = [&] {
              PhaseTimer t(report, "statistics");
              return compute_volume_info(input.volume);
            }();
            std::fputs(text(info, input.description).c_str(), stdout);
            report.json()["input"] = input.description;
            report.json()["image"] = json(info);
            report.write(cli->report);
          }};
}

}  // namespace octomesh
