#include "apps/virtual_display.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "common/errors.h"

namespace octomesh {

VirtualDisplay::VirtualDisplay() {
  const char* display = std::getenv("DISPLAY");
  if (display != nullptr && display[0] != '\0') return;
  int fds[2];
  if (pipe(fds) != 0) throw MeshingError("cannot start Xvfb: pipe() failed");
  // Everything the child needs is prepared before fork: it only calls async-signal-safe
  // functions (open, dup2, close, execvp, _exit).
  const std::string fd = std::to_string(fds[1]);
  const char* argv[] = {"Xvfb", "-displayfd", fd.c_str(), "-screen", "0", "1600x1200x24",
                        "-nolisten", "tcp", nullptr};
  pid_ = fork();
  if (pid_ < 0) throw MeshingError("cannot start Xvfb: fork() failed");
  if (pid_ == 0) {
    close(fds[0]);
    const int devnull = open("/dev/null", O_RDWR);
    if (devnull >= 0) {
      dup2(devnull, STDOUT_FILENO);
      dup2(devnull, STDERR_FILENO);
    }
    execvp(argv[0], const_cast<char* const*>(argv));
    _exit(127);
  }
  close(fds[1]);
  // Xvfb writes its display number to the pipe once it accepts connections.
  std::string number;
  pollfd p{fds[0], POLLIN, 0};
  char buffer[32];
  while (poll(&p, 1, 20000) > 0) {
    const ssize_t n = read(fds[0], buffer, sizeof(buffer));
    if (n <= 0) break;
    number.append(buffer, static_cast<size_t>(n));
    if (number.find('\n') != std::string::npos) break;
  }
  close(fds[0]);
  while (!number.empty() && (number.back() == '\n' || number.back() == ' ')) number.pop_back();
  if (number.empty()) {
    kill(pid_, SIGTERM);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
    throw MeshingError(
        "no X display and Xvfb could not be started (install the Debian package xvfb, or set "
        "DISPLAY)");
  }
  setenv("DISPLAY", (":" + number).c_str(), 1);
}

VirtualDisplay::~VirtualDisplay() {
  if (pid_ <= 0) return;
  kill(pid_, SIGTERM);
  waitpid(pid_, nullptr, 0);
  unsetenv("DISPLAY");
}

}  // namespace octomesh
