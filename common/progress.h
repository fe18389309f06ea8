// Progress on stderr for steps that can take more than a second: a bar with the phase name, the
// percentage and the elapsed time on a terminal, plain lines otherwise. Silent when quiet, and
// silent for phases that end within a second.
//
// The CLI opens one Progress per phase; core algorithms report into the innermost open phase
// through progress_set_total / progress_advance, which cost an atomic add and do nothing when no
// phase is open, so core code needs no knowledge of the terminal.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

namespace octomesh {

/// Process-wide switch set by the CLI's --quiet.
void set_progress_quiet(bool quiet);
bool progress_quiet();

/// Reports into the innermost open Progress (thread-safe; no-ops when none is open).
void progress_set_total(std::uint64_t total);
void progress_advance(std::uint64_t units = 1);

class Progress {
 public:
  /// `total` work units (0: unknown until progress_set_total; then only the time is shown).
  explicit Progress(std::string phase, std::uint64_t total = 0);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void set_total(std::uint64_t total) { total_ = total; }
  void advance(std::uint64_t units = 1) { done_ += units; }
  /// Ends the phase (also done by the destructor): the final line says how long it took.
  void finish();

 private:
  void run();
  void draw(bool final);
  std::string phase_;
  std::atomic<std::uint64_t> total_;
  std::atomic<std::uint64_t> done_{0};
  bool tty_;
  bool drawn_ = false;
  int last_tenth_ = -1;
  Progress* outer_ = nullptr;
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread ticker_;
};

}  // namespace octomesh
