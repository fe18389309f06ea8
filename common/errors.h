// Typed exceptions used across octomesh. The CLI maps them to exit codes:
//   InputError   -> 2 (bad usage or bad input: missing file, bad value, unknown format)
//   MeshingError -> 1 (the input was fine but meshing could not produce a result)
#pragma once

#include <stdexcept>
#include <string>

namespace octomesh {

/// Bad input or bad usage. The message is one line that names the file or option, the value, and
/// what would have been accepted.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

/// Meshing failed on valid input (for example: the isovalue crosses no voxel).
class MeshingError : public std::runtime_error {
 public:
  explicit MeshingError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace octomesh
