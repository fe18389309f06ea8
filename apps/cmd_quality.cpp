// octomesh quality MESH [--report R.json]: validity and quality of any mesh file.
#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "apps/report.h"
#include "common/atomic_file.h"
#include "mesh/mesh_io.h"
#include "quality/report.h"

namespace octomesh {

namespace {
struct QualityCli {
  std::string input;
  std::string report;
};
}  // namespace

Command add_quality_command(CLI::App& app) {
  auto cli = std::make_shared<QualityCli>();
  CLI::App* cmd = app.add_subcommand("quality", "validity checks and quality metrics of a mesh");
  cmd->add_option("mesh", cli->input, "mesh file: .vtu .vtp .msh .mesh .meshb .inp .exo .stl .ply .obj .off")
      ->required();
  cmd->add_option("--report", cli->report, "write a JSON report");
  return {cmd, [cli] {
            if (!cli->report.empty()) check_output_path(cli->report);
            Report report("quality");
            Mesh mesh;
            {
              PhaseTimer t(report, "read");
              mesh = read_mesh(cli->input);
            }
            QualityReport q;
            {
              PhaseTimer t(report, "quality");
              q = compute_quality_report(mesh);
            }
            std::fputs(to_text(q).c_str(), stdout);
            report.json()["input"] = cli->input;
            report.json()["quality"] = to_json(q);
            report.write(cli->report);
          }};
}

}  // namespace octomesh
