// Outputs are written to a temporary name beside the target and renamed when complete, so a
// failure never leaves a partial file behind.
#pragma once

#include <string>

#include "common/errors.h"

namespace octomesh {

/// Checks that `path`'s folder exists and is writable; throws InputError naming the folder.
void check_output_path(const std::string& path);

/// Lower-case extension of `path` including compound ones: "x.nii.gz" -> ".nii.gz".
std::string file_extension(const std::string& path);

/// A temporary file beside `target`. `path()` is where to write; `commit()` renames it onto the
/// target. Destroyed without commit (an exception), the temporary file is removed.
class AtomicOutput {
 public:
  explicit AtomicOutput(std::string target);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  /// The temporary path; it keeps the target's extension (some writers dispatch on it).
  const std::string& path() const { return temp_; }
  void commit();

  /// Runs `writer(path())` and commits. An InputError from the writer is rethrown with every
  /// mention of the temporary path replaced by the target's (libraries name the file they
  /// write); the temporary file is removed as usual.
  template <typename Writer>
  void write_and_commit(Writer&& writer) {
    try {
      writer(temp_);
    } catch (const InputError& e) {
      throw InputError(with_target_name(e.what()));
    }
    commit();
  }

 private:
  std::string with_target_name(std::string message) const;

  std::string target_;
  std::string temp_;
  bool committed_ = false;
};

}  // namespace octomesh
