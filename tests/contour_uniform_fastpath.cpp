// The stored-field fast path of uniform dual contouring (bit masks, row scans) against the
// general block path on the same volumes: the meshes must be identical, point for point and face
// for face in the same order, and so must the counts in the stats. Inputs chosen to reach every
// branch: white noise (many ambiguous faces, multi-sheet cells, manifold flips), binary volumes
// with samples equal to iso, NaN samples, grids that are not multiples of the block size and grids
// of 2 samples, isovalues that no float represents, a mirroring direction, and the brain.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "common/errors.h"
#include "contour/uniform_dc.h"
#include "tests/contour_uniform_compare.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

using uniform_compare::expect_same_stats;

// Both paths on `volume`; returns the fast path's stats. When the block path throws, the fast
// path must throw the same type with the same message.
SurfaceStats expect_same_mesh(const Volume& volume, const SurfaceOptions& options) {
  const VolumeField field(volume);
  SurfaceStats fast_stats, block_stats;
  Mesh fast, block;
  std::string block_error, fast_error;
  try {
    block = uniform_dual_contour_blocks(field, options, &block_stats);
  } catch (const MeshingError& e) {
    block_error = std::string("meshing: ") + e.what();
  }
  try {
    fast = uniform_dual_contour(field, options, &fast_stats);
  } catch (const MeshingError& e) {
    fast_error = std::string("meshing: ") + e.what();
  }
  EXPECT_EQ(fast_error, block_error);
  if (!block_error.empty()) return fast_stats;
  uniform_compare::expect_same_mesh(fast, block);
  expect_same_stats(fast_stats, block_stats);
  return fast_stats;
}

Volume noise_volume(const Index3& dims, std::mt19937& rng) {
  Volume v;
  v.geometry.dims = dims;
  v.values.resize(static_cast<size_t>(dims[0] * dims[1] * dims[2]));
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (float& x : v.values) x = u(rng);
  return v;
}

TEST(UniformDcFastPath, NoiseVolumesGiveTheBlockPathsMesh) {
  std::mt19937 rng(314);
  std::int64_t ambiguous = 0, flipped = 0, multi = 0, meshes = 0;
  for (int trial = 0; trial < 24; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    // Sizes around the block size (8 cells = 9 samples) and its multiples, and 2 samples.
    const Index3 dims{2 + (trial * 7) % 23, 2 + (trial * 5) % 19, 2 + (trial * 3) % 17};
    Volume v = noise_volume(dims, rng);
    SurfaceOptions opt;
    opt.iso = std::uniform_real_distribution<double>(0.2, 0.8)(rng);
    opt.quads = trial % 4 == 3;
    const SurfaceStats st = expect_same_mesh(v, opt);
    ambiguous += st.ambiguous_faces;
    flipped += st.flipped_faces;
    multi += st.multi_sheet_cells;
    meshes += st.vertices > 0;
  }
  // The hard cases were reached.
  EXPECT_GT(meshes, 20);
  EXPECT_GT(ambiguous, 1000);
  EXPECT_GT(flipped, 10);
  EXPECT_GT(multi, 300);
}

TEST(UniformDcFastPath, SamplesOnIsoNanSamplesAndUnrepresentableIsovalues) {
  std::mt19937 rng(7);
  // Binary volume with samples exactly at iso (inside) and NaN samples (outside).
  Volume v = noise_volume({21, 18, 26}, rng);
  std::uniform_int_distribution<int> pick(0, 9);
  for (float& x : v.values) {
    const int r = pick(rng);
    x = r < 4 ? 0.0f : (r < 8 ? 0.5f : (r < 9 ? 1.0f : std::numeric_limits<float>::quiet_NaN()));
  }
  SurfaceOptions opt;
  opt.iso = 0.5;
  EXPECT_GT(expect_same_mesh(v, opt).ambiguous_faces, 100);
  // Isovalues between two floats (0.1 rounds up to a float, 0.7 down), samples at the floats
  // just below and just above.
  for (double iso : {0.1, 0.7}) {
    const float nearest = static_cast<float>(iso);
    const float below = nearest < iso ? nearest : std::nextafter(nearest, 0.0f);
    const float above = std::nextafter(below, 1.0f);
    ASSERT_LT(below, iso);
    ASSERT_GT(above, iso);
    for (float& x : v.values) {
      const int r = pick(rng);
      x = r < 4 ? below : (r < 8 ? above : (r < 9 ? 0.05f : 0.9f));
    }
    opt.iso = iso;
    EXPECT_GT(expect_same_mesh(v, opt).surface_cells, 1000);
  }
  // Isovalues beyond the float range: nothing inside (both throw), everything inside.
  opt.iso = 1e300;
  expect_same_mesh(v, opt);
  opt.iso = -1e300;
  EXPECT_EQ(expect_same_mesh(v, opt).crossings, 2 * (18 * 26 + 21 * 26 + 21 * 18));
}

TEST(UniformDcFastPath, MirroredAnisotropicGeometry) {
  std::mt19937 rng(11);
  Volume v = noise_volume({30, 17, 12}, rng);
  v.geometry.spacing = Vec3(0.7, 1.3, 2.1);
  v.geometry.origin = Vec3(-10.0, 4.0, 2.5);
  v.geometry.direction << 0, 1, 0, 1, 0, 0, 0, 0, 1;  // determinant -1
  SurfaceOptions opt;
  opt.iso = 0.55;
  expect_same_mesh(v, opt);
  opt.quads = true;
  expect_same_mesh(v, opt);
}

TEST(UniformDcFastPath, BrainGivesTheBlockPathsMeshAtOneAndTwoThreads) {
  const Volume brain = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  SurfaceOptions opt;
  opt.iso = 60.0;
  for (int threads : {1, 2}) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    tbb::global_control c(tbb::global_control::max_allowed_parallelism,
                          static_cast<size_t>(threads));
    const SurfaceStats st = expect_same_mesh(brain, opt);
    EXPECT_EQ(st.triangles, 605332);
    EXPECT_GT(st.flipped_faces, 0);
  }
}

}  // namespace
}  // namespace octomesh
