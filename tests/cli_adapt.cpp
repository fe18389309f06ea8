// octomesh adapt on the command line: the Lp metric of an image's Hessian (--complexity --field)
// end to end, and its usage errors (exit 2, one line).
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_support.h"
#include "mesh/mesh_io.h"

namespace octomesh::testing {
namespace {

// A 24^3 image of 400 - |x - c|^2 (a paraboloid: constant Hessian -2 I, in voxel units).
void write_paraboloid(const std::string& path) {
  const int n = 24;
  std::vector<float> v(static_cast<size_t>(n) * n * n);
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const double d2 = (i - 11.5) * (i - 11.5) + (j - 11.5) * (j - 11.5) + (k - 11.5) * (k - 11.5);
        v[static_cast<size_t>(i + n * (j + n * k))] = static_cast<float>(400.0 - d2);
      }
    }
  }
  write_nrrd(path, "float", {n, n, n}, v);
}

TEST(CliAdapt, HessianMetricOfAnImageReachesItsComplexity) {
  const std::string dir = scratch("adapt_hessian");
  write_paraboloid(dir + "/p.nrrd");
  // The ball of radius 12 voxels: value >= 256.
  RunResult r = run_octomesh("tet " + dir + "/p.nrrd --iso 256 -o " + dir + "/t.mesh --quiet", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_octomesh("adapt " + dir + "/t.mesh -o " + dir + "/a.vtu --complexity 800 --field " + dir +
                       "/p.nrrd --report " + dir + "/r.json --quiet",
                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto report = nlohmann::json::parse(slurp(dir + "/r.json"));
  EXPECT_TRUE(report["valid"].get<bool>());
  // The metric at the output vertices is the Lp metric of complexity 800 on the output mesh.
  EXPECT_NEAR(report["metric_quality"]["complexity"].get<double>(), 800.0, 800.0 * 1e-9);
  const Mesh out = read_mesh(dir + "/a.vtu");
  EXPECT_EQ(report["counts"]["tets"].get<size_t>(), out.tets.size());
  // A constant Hessian gives an isotropic, uniform metric: most edges near unit length.
  EXPECT_GE(report["metric_quality"]["unit_edge_share"].get<double>(), 0.6);
}

TEST(CliAdapt, UsageErrorsExitWithTwo) {
  const std::string dir = scratch("adapt_usage");
  write_paraboloid(dir + "/p.nrrd");
  RunResult r = run_octomesh("tet " + dir + "/p.nrrd --iso 256 -o " + dir + "/t.mesh --quiet", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string in = "adapt " + dir + "/t.mesh -o " + dir + "/a.vtu ";
  for (const std::string& args :
       {std::string("--complexity 100"), std::string("--field ") + dir + "/p.nrrd",
        std::string("--metric ugawg-linear --complexity 100 --field ") + dir + "/p.nrrd",
        std::string(""), std::string("--complexity 100 --norm 0.5 --field ") + dir + "/p.nrrd",
        std::string("--complexity -3 --field ") + dir + "/p.nrrd"}) {
    r = run_octomesh(in + args, dir);
    EXPECT_EQ(r.code, 2) << args << ": " << r.err;
    EXPECT_TRUE(contains(r.err, "\n") && r.err.find('\n') == r.err.size() - 1) << args << r.err;
    EXPECT_FALSE(exists(dir + "/a.vtu")) << args;
  }
}

}  // namespace
}  // namespace octomesh::testing
