#include "common/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace octomesh {
namespace {
std::atomic<bool> g_quiet{false};
std::atomic<Progress*> g_current{nullptr};
}  // namespace

void set_progress_quiet(bool quiet) { g_quiet = quiet; }
bool progress_quiet() { return g_quiet; }

void progress_set_total(std::uint64_t total) {
  if (Progress* p = g_current.load()) p->set_total(total);
}

void progress_advance(std::uint64_t units) {
  if (Progress* p = g_current.load()) p->advance(units);
}

Progress::Progress(std::string phase, std::uint64_t total)
    : phase_(std::move(phase)),
      total_(total),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()) {
  outer_ = g_current.exchange(this);
  if (!g_quiet) ticker_ = std::thread([this] { run(); });
}

Progress::~Progress() { finish(); }

void Progress::finish() {
  if (ticker_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    ticker_.join();
    draw(true);
  }
  Progress* self = this;
  g_current.compare_exchange_strong(self, outer_);
}

void Progress::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  // Redraw 10 times a second on a terminal, check for a new tenth 4 times a second otherwise.
  const auto period = std::chrono::milliseconds(tty_ ? 100 : 250);
  while (!wake_.wait_for(lock, period, [this] { return stop_; })) draw(false);
}

void Progress::draw(bool final) {
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (!drawn_ && seconds < 1.0) return;  // short phases stay silent
  const std::uint64_t total = total_;
  const std::uint64_t done = std::min<std::uint64_t>(done_, total);
  const int percent = final ? 100
                      : total == 0
                          ? -1
                          : static_cast<int>(100.0 * static_cast<double>(done) /
                                             static_cast<double>(total));
  if (tty_) {
    constexpr int kWidth = 30;
    std::string bar;
    if (percent >= 0) {
      const int filled = percent * kWidth / 100;
      bar.assign(static_cast<size_t>(filled), '#');
      bar.append(static_cast<size_t>(kWidth - filled), '.');
    } else {  // unknown total: a marker that moves
      bar.assign(kWidth, '.');
      bar[static_cast<size_t>(static_cast<int>(seconds * 10) % kWidth)] = '#';
    }
    if (percent >= 0) {
      std::fprintf(stderr, "\r%-20s [%s] %3d%% %7.1fs%s", phase_.c_str(), bar.c_str(), percent,
                   seconds, final ? "\n" : "");
    } else {
      std::fprintf(stderr, "\r%-20s [%s]      %7.1fs", phase_.c_str(), bar.c_str(), seconds);
    }
  } else {
    const int tenth = percent < 0 ? 0 : percent / 10;
    if (!final && drawn_ && tenth == last_tenth_) return;
    last_tenth_ = tenth;
    if (final) {
      std::fprintf(stderr, "%s: done in %.1fs\n", phase_.c_str(), seconds);
    } else if (percent >= 0) {
      std::fprintf(stderr, "%s: %d%% (%.1fs)\n", phase_.c_str(), percent, seconds);
    } else {
      std::fprintf(stderr, "%s: running (%.1fs)\n", phase_.c_str(), seconds);
    }
  }
  drawn_ = true;
  std::fflush(stderr);
}

}  // namespace octomesh
