// improve_tets (quality/tet_improve.h) on meshes from tetrahedralize: a property test over random
// volumes (the minimum quality never drops, no tet is inverted, the boundary never moves) and the
// gain on a sphere.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "common/errors.h"
#include "quality/metrics.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

// A sum of Gaussian blobs at random places on an n^3 grid, unit spacing.
Volume random_blobs(unsigned seed, int n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> at(4.0, n - 5.0), width(2.0, 5.0), height(0.6, 1.5);
  struct Blob {
    Vec3 c;
    double w, h;
  };
  std::vector<Blob> blobs;
  for (int b = 0; b < 5; ++b)
    blobs.push_back({Vec3(at(rng), at(rng), at(rng)), width(rng), height(rng)});
  Volume v;
  v.geometry.dims = {n, n, n};
  v.values.resize(static_cast<size_t>(n) * n * n);
  size_t i = 0;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        double f = 0.0;
        for (const Blob& b : blobs)
          f += b.h * std::exp(-(Vec3(x, y, z) - b.c).squaredNorm() / (b.w * b.w));
        v.values[i++] = static_cast<float>(f);
      }
  return v;
}

TEST(TetImprove, NeverLowersTheMinimumQualityNorInvertsNorMovesTheBoundary) {
  int meshed = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    const Volume volume = random_blobs(seed, 22);
    const VolumeField field(volume);
    TetOptions o;
    o.iso = 0.5;
    o.adaptive = seed % 2 == 0;
    Mesh mesh;
    try {
      mesh = tetrahedralize(field, o);
    } catch (const MeshingError&) {
      continue;  // iso 0.5 above every blob: nothing inside
    }
    ++meshed;
    const VolumeCheck before = check_volume(mesh);
    const Mesh original = mesh;
    const TetImproveStats s = improve_tets(mesh);
    const VolumeCheck after = check_volume(mesh);
    EXPECT_GE(s.min_mean_ratio_after, s.min_mean_ratio_before) << "seed " << seed;
    EXPECT_LE(after.inverted, before.inverted) << "seed " << seed;
    EXPECT_EQ(after.boundary_faces, before.boundary_faces);
    EXPECT_NEAR(after.total_volume, before.total_volume, 1e-9 * before.total_volume);
    EXPECT_GT(s.moves, 0);
    EXPECT_TRUE(mesh.tets.cells == original.tets.cells);
    const Mesh boundary = boundary_surface(original);
    bool still = true;
    for (const auto& f : boundary.tris.cells)
      for (std::int32_t v : f)
        still =
            still && mesh.points[static_cast<size_t>(v)] == original.points[static_cast<size_t>(v)];
    EXPECT_TRUE(still) << "seed " << seed;
  }
  EXPECT_GE(meshed, 8);
}

TEST(TetImprove, RaisesTheWorstInteriorQualityOfTheSphere) {
  const auto sphere = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(sphere, grid_for(*sphere, 48));
  TetOptions o;
  Mesh mesh = tetrahedralize(field, o);
  const TetImproveStats s = improve_tets(mesh);
  std::printf("sphere: mean ratio %.4f -> %.4f, min dihedral %.3f -> %.3f, %lld moves\n",
              s.min_mean_ratio_before, s.min_mean_ratio_after, s.min_dihedral_before,
              s.min_dihedral_after, static_cast<long long>(s.moves));
  EXPECT_GT(s.min_mean_ratio_after, s.min_mean_ratio_before);
  // The tracker's target (aim 15 degrees): reached on the sphere by interior smoothing alone.
  EXPECT_GE(s.min_dihedral_after, 15.0);
  EXPECT_GE(s.min_mean_ratio_after, 0.4);
  EXPECT_EQ(check_volume(mesh).inverted, 0);
}

}  // namespace
}  // namespace octomesh
