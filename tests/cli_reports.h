// One CLI run that writes a mesh and a JSON report into a test's scratch directory, for the CLI
// suites that compare the reports of two runs (tests/cli_hex_adaptive.cpp,
// tests/cli_surface_quads.cpp).
#pragma once

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "tests/cli_support.h"

namespace octomesh::testing {

/// Runs `octomesh ARGS -o DIR/NAME.EXT --report DIR/NAME.json`; returns the parsed report, or an
/// empty object (and a test failure) when the run fails.
inline nlohmann::json run_with_report(const std::string& args, const std::string& dir,
                                      const std::string& name, const std::string& ext) {
  const std::string report = dir + "/" + name + ".json";
  const RunResult r =
      run_octomesh(args + " -o " + dir + "/" + name + "." + ext + " --report " + report, dir);
  EXPECT_EQ(r.code, 0) << args << "\n" << r.err;
  if (r.code != 0) return nlohmann::json::object();
  return nlohmann::json::parse(slurp(report));
}

}  // namespace octomesh::testing
