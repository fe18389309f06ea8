#include "common/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <filesystem>

#include "common/errors.h"

namespace fs = std::filesystem;

namespace octomesh {

void check_output_path(const std::string& path) {
  if (path.empty()) throw InputError("output path is empty");
  fs::path p(path);
  fs::path dir = p.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw InputError("output folder '" + dir.string() + "' does not exist (for '" + path + "')");
  }
  // Creating a file is the only reliable test: access(W_OK) says yes to root on read-only
  // pseudo file systems and on folders that refuse new files.
  const fs::path probe = dir / (".octomesh-write-test-" + std::to_string(getpid()));
  const int fd = open(probe.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0600);
  if (fd < 0) {
    throw InputError("output folder '" + dir.string() + "' is not writable (for '" + path + "')");
  }
  close(fd);
  unlink(probe.c_str());
  if (fs::is_directory(p, ec)) {
    throw InputError("output path '" + path + "' is a folder, expected a file name");
  }
}

std::string file_extension(const std::string& path) {
  std::string name = fs::path(path).filename().string();
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static const char* kCompound[] = {".nii.gz", ".vdb.gz"};
  for (const char* c : kCompound) {
    const std::string s(c);
    if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0) return s;
  }
  const auto dot = name.rfind('.');
  if (dot == std::string::npos || dot == 0) return "";
  return name.substr(dot);
}

AtomicOutput::AtomicOutput(std::string target) : target_(std::move(target)) {
  check_output_path(target_);
  static std::atomic<int> counter{0};
  fs::path p(target_);
  const std::string ext = file_extension(target_);
  std::string stem = p.filename().string();
  stem = stem.substr(0, stem.size() - ext.size());
  fs::path tmp = p.parent_path() / ("." + stem + ".partial-" + std::to_string(getpid()) + "-" +
                                    std::to_string(counter++) + ext);
  temp_ = tmp.string();
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_, ec);
  }
}

void AtomicOutput::commit() {
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) throw InputError("cannot write '" + target_ + "': " + ec.message());
  committed_ = true;
}

std::string AtomicOutput::with_target_name(std::string message) const {
  for (size_t at = message.find(temp_); at != std::string::npos;
       at = message.find(temp_, at + target_.size())) {
    message.replace(at, temp_.size(), target_);
  }
  return message;
}

}  // namespace octomesh
