#include "apps/report.h"

#include <fstream>

#include "common/atomic_file.h"
#include "common/errors.h"

namespace octomesh {

Report::Report(std::string command) {
  json_["octomesh_version"] = "0.1.0";
  json_["command"] = std::move(command);
  json_["timings"] = nlohmann::json::object();
}

void Report::add_timing(const std::string& phase, double seconds) {
  auto& t = json_["timings"];
  t[phase] = t.value(phase, 0.0) + seconds;
}

void Report::write(const std::string& path) const {
  if (path.empty()) return;
  AtomicOutput out(path);
  {
    std::ofstream f(out.path());
    if (!f) throw InputError("cannot write report '" + path + "'");
    f << json_.dump(2) << "\n";
    f.close();  // a failure to flush (a full disk) shows only here
    if (f.fail()) throw InputError("cannot write report '" + path + "'");
  }
  out.commit();
}

PhaseTimer::PhaseTimer(Report& report, std::string phase)
    : report_(report),
      phase_(std::move(phase)),
      start_(std::chrono::steady_clock::now()),
      progress_(phase_) {}

PhaseTimer::~PhaseTimer() {
  progress_.finish();
  report_.add_timing(phase_, seconds());
}

double PhaseTimer::seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

}  // namespace octomesh
