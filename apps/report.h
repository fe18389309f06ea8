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
/// their units into it) and records its wall time into the report when it goes out of scope,
/// and under peak_memory_mb[phase] the peak resident memory of the process (MB, 2^20 bytes;
/// VmHWM of /proc/self/status, Linux only; the largest if the phase repeats): by default the
/// peak since the process started, so the last phase's figure is the run's peak as
/// /usr/bin/time -v reports it. With the environment variable OCTOMESH_PHASE_PEAKS=1 the peak
/// is reset at the start of every phase (/proc/self/clear_refs), so each figure is that phase's
/// own (with what is still held from before it; inner phases count towards the outer ones);
/// then the process's own peak (getrusage, /usr/bin/time) is only that of the last phases.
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
  size_t depth_;  // index of this phase among the open ones
};

}  // namespace octomesh
