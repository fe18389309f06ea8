#include "apps/report.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <vector>

#include "common/atomic_file.h"
#include "common/errors.h"

namespace octomesh {

namespace {

// The process's peak resident size (VmHWM) in KiB, or -1 where it cannot be read.
long long peak_resident_kib() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) return -1;
  char line[256];
  long long kib = -1;
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    if (std::strncmp(line, "VmHWM:", 6) == 0) {
      kib = std::atoll(line + 6);
      break;
    }
  }
  std::fclose(f);
  return kib;
}

// Resets VmHWM to the current resident size (Linux 4.0 and later).
void reset_peak_resident() {
  std::FILE* f = std::fopen("/proc/self/clear_refs", "w");
  if (f == nullptr) return;
  std::fputs("5", f);
  std::fclose(f);
}

// The peaks (KiB) of the open phases, outermost first: before a reset, the peak so far is
// folded into every open phase, so a reset for an inner phase loses nothing of the outer ones.
std::mutex phase_mutex;
std::vector<long long> open_peaks;

bool reset_per_phase() {
  static const bool reset = [] {
    const char* v = std::getenv("OCTOMESH_PHASE_PEAKS");
    return v != nullptr && std::strcmp(v, "1") == 0;
  }();
  return reset;
}

void fold_peak() {
  const long long kib = peak_resident_kib();
  for (long long& p : open_peaks) p = std::max(p, kib);
}

}  // namespace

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
      progress_(phase_) {
  std::lock_guard<std::mutex> lock(phase_mutex);
  if (reset_per_phase()) {
    fold_peak();
    reset_peak_resident();
  }
  depth_ = open_peaks.size();
  open_peaks.push_back(peak_resident_kib());
}

PhaseTimer::~PhaseTimer() {
  progress_.finish();
  report_.add_timing(phase_, seconds());
  long long kib = -1;
  {
    std::lock_guard<std::mutex> lock(phase_mutex);
    fold_peak();
    if (depth_ < open_peaks.size()) {
      kib = open_peaks[depth_];
      open_peaks.resize(depth_);
    }
  }
  if (kib < 0) return;
  try {
    auto& m = report_.json()["peak_memory_mb"];
    if (!m.is_object()) m = nlohmann::json::object();
    const double mb = static_cast<double>(kib) / 1024.0;
    m[phase_] = std::max(m.value(phase_, 0.0), mb);
  } catch (...) {
    // A destructor must not throw (out of memory while recording): the figure is left out.
  }
}

double PhaseTimer::seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

}  // namespace octomesh
