// What the benchmarks that measure peak memory share: each measured run goes to its own forked
// child process, so the child's VmHWM (peak resident size) is that run's alone, and the child
// sends back a plain struct through a pipe; the resident-size fields of /proc/self/status; and
// the main() that maps octomesh's errors to exit codes (InputError 2, others 1).
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>
#include <type_traits>

#include "common/errors.h"

namespace octomesh::bench {

/// A field of /proc/self/status in MB ("VmHWM:", "VmRSS:"; the file gives kB); -1 when absent.
inline double status_mb(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  const std::size_t n = std::strlen(key);
  while (std::getline(f, line))
    if (line.compare(0, n, key) == 0) return std::stod(line.substr(n + 1)) / 1024.0;  // kB
  return -1.0;
}

/// Runs `run` (returning a Result) in a forked child and returns the Result it sent. Result is
/// trivially copyable with an `ok` flag and a `char message[]`: when `run` throws, the child
/// sends a default Result with the exception's text; when the child dies before sending it
/// all, the default Result says how ("child died (signal 9)").
/// `who` names the program in the messages of a failed pipe() or fork() (MeshingError).
template <typename Result, typename Run>
Result run_in_child(const char* who, Run&& run) {
  static_assert(std::is_trivially_copyable_v<Result>, "the child sends the Result's bytes");
  int fds[2];
  if (pipe(fds) != 0) throw MeshingError(std::string(who) + ": pipe() failed");
  std::cout.flush();
  std::cerr.flush();
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) throw MeshingError(std::string(who) + ": fork() failed");
  if (pid == 0) {
    close(fds[0]);
    Result r;
    try {
      r = run();
    } catch (const std::exception& e) {
      r = Result();
      std::snprintf(r.message, sizeof(r.message), "%s", e.what());
    }
    const char* p = reinterpret_cast<const char*>(&r);
    std::size_t left = sizeof(r);
    while (left > 0) {
      const ssize_t w = write(fds[1], p, left);
      if (w <= 0) break;
      p += w;
      left -= static_cast<std::size_t>(w);
    }
    close(fds[1]);
    _exit(left == 0 ? 0 : 1);
  }
  close(fds[1]);
  Result r;
  char* p = reinterpret_cast<char*>(&r);
  std::size_t got = 0;
  while (got < sizeof(r)) {
    const ssize_t n = read(fds[0], p + got, sizeof(r) - got);
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (got != sizeof(r)) {
    r = Result();
    std::snprintf(r.message, sizeof(r.message), "child died (%s %d)",
                  WIFSIGNALED(status) ? "signal" : "exit",
                  WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status));
  }
  return r;
}

/// main() of a benchmark: bench_main's exit code, or 2 for InputError and 1 for any other
/// exception, its message on stderr after "<who>: error: ".
template <typename Main>
int guarded_main(const char* who, Main&& bench_main, int argc, char** argv) {
  try {
    return bench_main(argc, argv);
  } catch (const InputError& e) {
    std::cerr << who << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << who << ": error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace octomesh::bench
