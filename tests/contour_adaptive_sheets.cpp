// Adaptive dual contouring in the voxels where ch2bet (iso 60) left samples beyond half a voxel in
// session 4: voxels crossed by two sheets whose mass points lie off their patches, and a sheet of
// samples 59, 60, 61 between zeros whose inside set has zero thickness. Blocks of the brain around
// them: closed, oriented, no self-intersecting pair, with and without the collapse; with it,
// every vertex and face centroid within 0.5 voxel (surface_error); without it, the vertices of
// those voxels where they were (pinned).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "contour/adaptive_dc.h"
#include "contour/surface_error.h"
#include "quality/self_intersection.h"
#include "quality/validate.h"
#include "tests/contour_adaptive_fixtures.h"
#include "volumes/grid_field.h"

namespace octomesh {
namespace {

using adaptive_test::brain_options;
using adaptive_test::ch2bet;
using adaptive_test::worst_sample;

struct Block {
  const char* what;
  Index3 lo;             // first sample of the block in ch2bet
  std::int64_t n;        // samples per axis
  Index3 voxel;          // the voxel of session 4's sample (ch2bet indices)
  double collapse0_bound;  // the distance of that voxel's vertices without the collapse
};

class SheetBlocks : public ::testing::TestWithParam<Block> {};

TEST_P(SheetBlocks, EverySampleWithinHalfAVoxel) {
  const Block b = GetParam();
  const Volume vol = crop_padded(ch2bet(), b.lo, b.n);
  const VolumeField field(vol);
  for (const double collapse : {0.0, kCliCollapseTol}) {
    const SurfaceOptions o = brain_options(collapse);
    AdaptiveStats st;
    const Mesh m = adaptive_dual_contour(field, o, &st);
    const SurfaceCheck c = check_surface(m);
    EXPECT_TRUE(c.closed_manifold()) << b.what;
    EXPECT_TRUE(c.oriented()) << b.what;
    EXPECT_EQ(find_self_intersections(m).pairs, 0u) << b.what << " collapse " << collapse;
    Vec3 at;
    const double worst = worst_sample(m, field, 60.0, &at);
    // The voxel of session 4's sample (block index = ch2bet index - lo + 1) holds surface.
    const Vec3 v0(static_cast<double>(b.voxel[0] - b.lo[0] + 1),
                  static_cast<double>(b.voxel[1] - b.lo[1] + 1),
                  static_cast<double>(b.voxel[2] - b.lo[2] + 1));
    double in_voxel = 0.0;
    int samples_in_voxel = 0;
    for (const Vec3& p : m.points) {
      const Vec3 q = field.geometry().to_index(p);
      if ((q - v0).minCoeff() < 0.0 || (q - v0).maxCoeff() > 1.0) continue;
      ++samples_in_voxel;
      in_voxel = std::max(in_voxel, distance_to_isosurface(field, 60.0, q));
    }
    std::printf("%s collapse %.1f: %zu triangles, worst %.4f at %.3f %.3f %.3f; %d vertices in "
                "the voxel, worst %.4f\n",
                b.what, collapse, m.tris.size(), worst, at.x(), at.y(), at.z(), samples_in_voxel,
                in_voxel);
    if (collapse > 0.0) {
      EXPECT_LE(worst, 0.5) << b.what << " at " << at.transpose();
    } else {
      // Without the collapse the vertices stay in their voxels: the zero-thickness sheet's at
      // 0.409; the two pockets' at up to 0.646 (every point of the tunnel's axis lies 0.578 or
      // more from its wall, and one vertex per pocket cannot follow a tunnel).
      EXPECT_GT(samples_in_voxel, 0) << b.what;
      EXPECT_LE(in_voxel, b.collapse0_bound) << b.what;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Ch2bet, SheetBlocks,
    ::testing::Values(
        // Two corner pockets on a body diagonal, joined through the cell by the trilinear
        // interpolant (centre value 48.75 < 60): the mass point of one lay 0.646 off.
        Block{"two-sheet voxel 136 55 31", {124, 43, 19}, 24, {136, 55, 31}, 0.646},
        // The plane x = 93 of samples 59, 60, 61 between zeros: f >= 60 only on grid edges there
        // (the lines of surface_error gave 0.579 where the distance is 0.409).
        Block{"zero-thickness sheet 93 179 113", {81, 167, 101}, 24, {92, 179, 113}, 0.41}));

}  // namespace
}  // namespace octomesh
