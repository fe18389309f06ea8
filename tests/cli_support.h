// Runs the octomesh binary for CLI tests and writes small hand-made image files (NRRD, whose
// header is plain text, so each bad-input case is built exactly as intended).
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace octomesh::testing {

struct RunResult {
  int code = -1;
  std::string out;
  std::string err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// A fresh scratch folder for one test.
inline std::string scratch(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(OCTOMESH_TEST_TMP) / ("cli_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

inline RunResult run_octomesh(const std::string& args, const std::string& dir) {
  const std::string out = dir + "/stdout.txt";
  const std::string err = dir + "/stderr.txt";
  const std::string cmd = std::string(OCTOMESH_BINARY) + " " + args + " >" + out + " 2>" + err +
                          " </dev/null";
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

/// Writes a raw little-endian NRRD. `sizes` lists every axis (a first axis of 3 makes a vector
/// image); `type` is a NRRD type name ("float", "uint8", ...).
template <typename T>
void write_nrrd(const std::string& path, const std::string& type, const std::vector<int>& sizes,
                const std::vector<T>& data, const std::string& extra_header = "") {
  std::ofstream f(path, std::ios::binary);
  f << "NRRD0004\ntype: " << type << "\ndimension: " << sizes.size() << "\nsizes:";
  for (int s : sizes) f << " " << s;
  f << "\n" << extra_header << "encoding: raw\nendian: little\n\n";
  f.write(reinterpret_cast<const char*>(data.data()),
          static_cast<std::streamsize>(data.size() * sizeof(T)));
}

/// An n^3 float ramp: value = i (the x index), so the data range is [0, n - 1].
inline void write_ramp(const std::string& path, int n) {
  std::vector<float> v(static_cast<size_t>(n) * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) v[static_cast<size_t>(i + n * (j + n * k))] = static_cast<float>(i);
  write_nrrd(path, "float", {n, n, n}, v);
}

inline bool contains(const std::string& text, const std::string& what) {
  return text.find(what) != std::string::npos;
}

inline bool exists(const std::string& path) { return std::filesystem::exists(path); }

/// Files in `dir` other than the captured stdout/stderr.
inline std::vector<std::string> outputs_in(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n != "stdout.txt" && n != "stderr.txt") names.push_back(n);
  }
  return names;
}

/// Checks the bad-input contract: exit code 2 and one error line, "octomesh: error: ...", that
/// mentions `what` and ends stderr. The only other lines allowed are progress lines (common/
/// progress.cpp prints one per tenth of a phase longer than a second when stderr is not a
/// terminal, which a loaded machine can trigger while reading a file).
inline void expect_one_line_error(const RunResult& r, const std::string& what = "") {
  EXPECT_EQ(r.code, 2) << r.err;
  static const std::regex progress(R"(.+: (\d+% \(|running \(|done in )[0-9.]+s\)?)");
  std::istringstream lines(r.err);
  std::vector<std::string> errors;
  std::string line, last;
  while (std::getline(lines, line)) {
    if (line.rfind("octomesh: error:", 0) == 0) {
      errors.push_back(line);
    } else {
      EXPECT_TRUE(std::regex_match(line, progress)) << "not an error or progress line: " << line;
    }
    last = line;
  }
  ASSERT_EQ(errors.size(), 1u) << r.err;
  EXPECT_EQ(last, errors[0]) << "the error is not the last line: " << r.err;
  EXPECT_TRUE(!r.err.empty() && r.err.back() == '\n') << r.err;
  EXPECT_TRUE(contains(errors[0], what)) << r.err;
}

}  // namespace octomesh::testing
