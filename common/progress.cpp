#include "common/progress.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>

namespace octomesh {
namespace {
std::atomic<bool> g_quiet{false};
}

void set_progress_quiet(bool quiet) { g_quiet = quiet; }
bool progress_quiet() { return g_quiet; }

Progress::Progress(std::string phase, std::uint64_t total)
    : phase_(std::move(phase)),
      total_(total),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { finish(); }

void Progress::advance(std::uint64_t units) {
  done_ += units;
  const auto now = std::chrono::steady_clock::now();
  // Redraw at most 10 times a second on a terminal; plain lines only every 10 %.
  if (tty_ && now - last_draw_ < std::chrono::milliseconds(100)) return;
  draw(false);
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  draw(true);
}

void Progress::draw(bool final) {
  if (g_quiet) return;
  const auto now = std::chrono::steady_clock::now();
  const double seconds = std::chrono::duration<double>(now - start_).count();
  // A phase shorter than a second that finishes is not worth a line.
  if (!final && seconds < 1.0) return;
  if (final && seconds < 1.0 && last_percent_ < 0) return;
  last_draw_ = now;
  const int percent =
      total_ == 0 ? (final ? 100 : 0)
                  : static_cast<int>(100.0 * static_cast<double>(std::min(done_, total_)) /
                                     static_cast<double>(total_));
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = percent * kWidth / 100;
    std::string bar(static_cast<size_t>(filled), '#');
    bar.append(static_cast<size_t>(kWidth - filled), '.');
    std::fprintf(stderr, "\r%-24s [%s] %3d%% %7.1fs%s", phase_.c_str(), bar.c_str(), percent,
                 seconds, final ? "\n" : "");
  } else {
    if (!final && percent / 10 == last_percent_ / 10) return;
    std::fprintf(stderr, "%s: %d%% (%.1fs)\n", phase_.c_str(), percent, seconds);
  }
  last_percent_ = percent;
  std::fflush(stderr);
}

}  // namespace octomesh
