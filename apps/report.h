// The machine-readable report of one octomesh run (--report FILE.json): inputs, parameters,
// timings per phase, counts, validity and quality. Written atomically at the end of the run.
#pragma once

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>

#include "common/progress.h"

namespace octomesh {

class Report {
 public:
  explicit Report(std::string command);
  nlohmann::json& json() { return json_; }
  /// Records `seconds` under timings[phase] (summed if the phase repeats).
  void add_timing(const std::string& phase, double seconds);
  /// Writes the report to `path` (no-op for an empty path).
  void write(const std::string& path) const;

 private:
  nlohmann::json json_;
};

/// One phase of a run: shows its progress on stderr (common/progress.h; the algorithms report
/// their units into it) and records its wall time into the report when it goes out of scope.
class PhaseTimer {
 public:
  PhaseTimer(Report& report, std::string phase);
  ~PhaseTimer();
  double seconds() const;

 private:
  Report& report_;
  std::string phase_;
  std::chrono::steady_clock::time_point start_;
  Progress progress_;
};

}  // namespace octomesh
