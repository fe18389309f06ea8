// octomesh tet with improvement: an interval volume's boundary vertices move along both of its
// isosurfaces (not only the one at --iso's default), and the report's improvement minima are
// numbers over the positive tets, with the inverted count, when the mesh has inverted tets.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "mesh/mesh_io.h"
#include "tests/cli_support.h"
#include "tests/tet_fixtures.h"

namespace octomesh::testing {
namespace {

// The vertices on faces that only one tet has.
std::vector<std::int32_t> boundary_vertices(const Mesh& m) {
  std::map<std::array<std::int32_t, 3>, int> count;
  for (const auto& t : m.tets.cells) {
    for (int skip = 0; skip < 4; ++skip) {
      std::array<std::int32_t, 3> f;
      int k = 0;
      for (int i = 0; i < 4; ++i)
        if (i != skip) f[static_cast<size_t>(k++)] = t[static_cast<size_t>(i)];
      std::sort(f.begin(), f.end());
      ++count[f];
    }
  }
  std::set<std::int32_t> out;
  for (const auto& [f, c] : count)
    if (c == 1) out.insert(f.begin(), f.end());
  return {out.begin(), out.end()};
}

TEST(CliTetImprove, IntervalBoundaryVerticesMoveAlongBothIsosurfaces) {
  const std::string dir = scratch("tet_improve_interval");
  // sphere:r=12 has the field 12 - |x|: the interval [0, 6] is the shell 6 <= |x| <= 12.
  const std::string common = "-q tet --implicit sphere:r=12 --resolution 40 --interval 0 6 -o ";
  const RunResult plain = run_octomesh(common + dir + "/plain.vtu --no-improve", dir);
  ASSERT_EQ(plain.code, 0) << plain.err;
  const RunResult r = run_octomesh(common + dir + "/shell.vtu --report " + dir + "/shell.json", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(dir + "/shell.json"));
  EXPECT_TRUE(j["quality"]["valid"].get<bool>()) << j["quality"]["problems"].dump();
  EXPECT_GT(j["improve"]["boundary_moves"].get<long long>(), 0);
  // The boundary distance is reported for an interval too (to the nearer isosurface).
  EXPECT_LT(j["boundary_distance"]["max_voxels"].get<double>(), 0.5);
  EXPECT_GT(j["boundary_distance"]["vertices"].get<long long>(), 1000);

  const Mesh before = read_mesh(dir + "/plain.vtu");
  const Mesh after = read_mesh(dir + "/shell.vtu");
  std::set<std::tuple<double, double, double>> old_inner;
  for (std::int32_t v : boundary_vertices(before)) {
    const Vec3& p = before.points[static_cast<size_t>(v)];
    if (p.norm() < 9.0) old_inner.insert({p.x(), p.y(), p.z()});
  }
  ASSERT_GT(old_inner.size(), 500u);
  // Every boundary vertex stays on one of the two spheres; some on the inner one moved.
  std::int64_t inner = 0, inner_moved = 0;
  double worst = 0.0;
  for (std::int32_t v : boundary_vertices(after)) {
    const Vec3& p = after.points[static_cast<size_t>(v)];
    const double r_now = p.norm();
    const bool is_inner = r_now < 9.0;
    worst = std::max(worst, std::abs(r_now - (is_inner ? 6.0 : 12.0)));
    if (!is_inner) continue;
    ++inner;
    inner_moved += old_inner.count({p.x(), p.y(), p.z()}) == 0;
  }
  EXPECT_GT(inner, 500);
  EXPECT_GT(inner_moved, 20) << "of " << inner << " inner boundary vertices";
  EXPECT_LT(worst, 0.1);
}

TEST(CliTetImprove, ReportGivesThePositiveMinimaAndTheInvertedCount) {
  const std::string dir = scratch("tet_improve_inverted");
  // A hashed 12^3 image whose adaptive surface intersects itself among voxel leaves: tets next
  // to those faces stay inverted (tests/tet_fixtures.h).
  const int n = 12;
  write_nrrd(dir + "/block.nrrd", "float", {n, n, n}, tet_fixtures::hashed_values(n, 4));
  const RunResult r = run_octomesh("-q tet " + dir + "/block.nrrd --iso 50 --adaptive --error-tol 16 -o " + dir +
                                       "/block.vtu --report " + dir + "/block.json",
                                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(dir + "/block.json"));
  const auto& im = j["improve"];
  ASSERT_TRUE(im["min_dihedral_before"].is_number()) << im.dump();
  ASSERT_TRUE(im["min_dihedral_after"].is_number()) << im.dump();
  EXPECT_EQ(im["inverted_before"].get<long long>(),
            j["tetrahedralize"]["non_positive_tets"].get<long long>());
  EXPECT_GT(im["inverted_before"].get<long long>(), 0);
  EXPECT_EQ(im["inverted_after"].get<long long>(),
            j["quality"]["volume"]["inverted"].get<long long>());
  EXPECT_GT(im["min_dihedral_before"].get<double>(), 0.0);
  EXPECT_GT(im["min_dihedral_after"].get<double>(), 0.0);
  EXPECT_GT(im["min_mean_ratio_after"].get<double>(), 0.0);
}

}  // namespace
}  // namespace octomesh::testing
