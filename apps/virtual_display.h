// VTK on Debian renders through X11 (GLX), also off screen. Where no display is set (a server, CI)
// VirtualDisplay starts a private Xvfb for the lifetime of the object and points DISPLAY at it.
#pragma once

#include <sys/types.h>

namespace octomesh {

class VirtualDisplay {
 public:
  /// Starts Xvfb only when DISPLAY is unset or empty. Throws MeshingError when it cannot start
  /// (the message says to install the xvfb package).
  VirtualDisplay();
  ~VirtualDisplay();
  VirtualDisplay(const VirtualDisplay&) = delete;
  VirtualDisplay& operator=(const VirtualDisplay&) = delete;

 private:
  pid_t pid_ = -1;
};

}  // namespace octomesh
