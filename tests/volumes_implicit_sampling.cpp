// ImplicitFunction::sample_box (the gyroid's per-axis sine and cosine tables, the point-by-point
// default of the other shapes) against value() at every grid vertex: the same floats, on every
// shape, on sub-boxes at random offsets, on anisotropic, shifted, mirrored and oblique grids.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "volumes/grid_field.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

// Samples of box [lo, lo + n) that differ from float(value(to_physical)) (a +0 / -0 pair counts
// as equal: the float comparison).
std::int64_t mismatches(const ImplicitFunction& f, const GridGeometry& g, const Index3& lo,
                        const Index3& n) {
  std::vector<float> box(static_cast<size_t>(n[0] * n[1] * n[2]));
  f.sample_box(g, lo, n, box.data());
  std::int64_t bad = 0;
  size_t at = 0;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i, ++at) {
        const float want = static_cast<float>(f.value(g.to_physical(
            Vec3(double(lo[0] + i), double(lo[1] + j), double(lo[2] + k)))));
        bad += !(box[at] == want);
      }
  return bad;
}

std::vector<GridGeometry> test_grids(const ImplicitFunction& f) {
  std::vector<GridGeometry> grids;
  grids.push_back(grid_for(f, 37, 2));
  GridGeometry g = grid_for(f, 29, 1);
  g.spacing = Vec3(1.1 * g.spacing[0], 0.7 * g.spacing[1], 1.3 * g.spacing[2]);
  g.origin += Vec3(0.37, -1.21, 2.9);
  grids.push_back(g);
  GridGeometry mirrored = g;  // diagonal with a negative entry: still tabled
  mirrored.direction = Vec3(1.0, -1.0, 1.0).asDiagonal();
  grids.push_back(mirrored);
  GridGeometry oblique = g;  // not diagonal: point by point
  oblique.direction << 0.8, -0.6, 0.0, 0.6, 0.8, 0.0, 0.0, 0.0, 1.0;
  grids.push_back(oblique);
  return grids;
}

TEST(VolumesImplicitSampling, SampleBoxEqualsValueOnEveryShape) {
  std::vector<std::string> specs = implicit_names();
  specs.push_back("gyroid:period=7.3,t=0.4,cx=1.5,cy=-2,cz=0.25");
  specs.push_back("gyroid:hx=30,hy=11,hz=17,period=23,t=-0.9");
  std::mt19937 rng(2026);
  for (const std::string& spec : specs) {
    SCOPED_TRACE(spec);
    const ImplicitPtr f = parse_implicit(spec);
    for (const GridGeometry& g : test_grids(*f)) {
      EXPECT_EQ(mismatches(*f, g, {0, 0, 0}, g.dims), 0);
      for (int trial = 0; trial < 4; ++trial) {
        Index3 lo, n;
        for (size_t a = 0; a < 3; ++a) {
          lo[a] = std::uniform_int_distribution<std::int64_t>(0, g.dims[a] - 1)(rng);
          n[a] = std::uniform_int_distribution<std::int64_t>(1, g.dims[a] - lo[a])(rng);
        }
        EXPECT_EQ(mismatches(*f, g, lo, n), 0);
      }
    }
  }
}

TEST(VolumesImplicitSampling, ImplicitFieldBlocksAndSampledVolumeAgreeWithSample) {
  const ImplicitPtr f = parse_implicit("gyroid:period=9");
  const GridGeometry g = grid_for(*f, 45, 2);
  const ImplicitField field(f, g);
  const Volume v = sample_implicit(*f, g);
  const Index3 lo{3, 5, 7}, n{31, 9, 17};
  std::vector<float> block(static_cast<size_t>(n[0] * n[1] * n[2]));
  field.sample_block(lo, n, block.data());
  std::int64_t bad = 0, inside = 0;
  size_t at = 0;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i, ++at) {
        const float want = field.sample(lo[0] + i, lo[1] + j, lo[2] + k);
        bad += !(block[at] == want) + !(v.at(lo[0] + i, lo[1] + j, lo[2] + k) == want);
        inside += want >= 0.0f;
      }
  EXPECT_EQ(bad, 0);
  // The box holds both phases of the gyroid.
  EXPECT_GT(inside, 1000);
  EXPECT_LT(inside, n[0] * n[1] * n[2] - 1000);
}

}  // namespace
}  // namespace octomesh
