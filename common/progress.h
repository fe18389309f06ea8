// Progress on stderr for steps that can take more than a second: a bar with the phase name, the
// percentage and the elapsed time on a terminal, plain lines otherwise. Silent when quiet.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace octomesh {

/// Process-wide switch set by the CLI's --quiet.
void set_progress_quiet(bool quiet);
bool progress_quiet();

class Progress {
 public:
  /// `total` is the number of work units of the phase (0: unknown, only the phase is shown).
  Progress(std::string phase, std::uint64_t total);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// Thread-safe enough for reporting: callers add units done; redraws are rate-limited.
  void advance(std::uint64_t units = 1);
  void finish();

 private:
  void draw(bool final);
  std::string phase_;
  std::uint64_t total_;
  std::uint64_t done_ = 0;
  bool finished_ = false;
  bool tty_;
  int last_percent_ = -1;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace octomesh
