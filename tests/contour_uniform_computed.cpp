// Computed fields (implicit functions) on the bit-mask fast path of uniform dual contouring:
// - with QEF vertices (the default) the mesh is the block path's, point for point and face for
//   face, with the same stats, on the implicit shapes, on grids that are no multiple of the block
//   size, mirrored and anisotropic, at 1 and 2 threads, and on noise (many ambiguous faces,
//   manifold flips, multi-sheet cells, QEF minimisers off the surface) seen through a field
//   without stored samples (none of these inputs reaches the fold rounds: reverted_vertices is
//   0 on both paths);
// - with mass-point vertices (qef_vertices off) it is the mesh of the sampled volume, bit for bit;
// - the field is sampled a band of rows at a time and about twice in all, never as a whole grid.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "common/errors.h"
#include "contour/uniform_dc.h"
#include "tests/contour_uniform_compare.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

using uniform_compare::expect_same_mesh;
using uniform_compare::expect_same_stats;

// The fast path and the block path on `field`; returns the fast path's stats.
SurfaceStats expect_fast_equals_blocks(const GridField& field, const SurfaceOptions& options) {
  SurfaceStats fast_stats, block_stats;
  const Mesh block = uniform_dual_contour_blocks(field, options, &block_stats);
  const Mesh fast = uniform_dual_contour(field, options, &fast_stats);
  expect_same_mesh(fast, block);
  expect_same_stats(fast_stats, block_stats);
  return fast_stats;
}

// A stored volume seen as a computed field (no dense()): samples, trilinear values and
// gradients, so the computed paths run on any data.
class ComputedView final : public GridField {
 public:
  explicit ComputedView(const Volume& v) : v_(v) {}
  const GridGeometry& geometry() const override { return v_.geometry; }
  float sample(std::int64_t i, std::int64_t j, std::int64_t k) const override {
    return v_.at(i, j, k);
  }
  double value(const Vec3& p) const override { return trilinear(v_, p); }
  Vec3 gradient(const Vec3& p) const override { return trilinear_gradient(v_, p); }

 private:
  const Volume& v_;
};

// An implicit field that counts what it is asked to sample.
class CountingField final : public GridField {
 public:
  CountingField(ImplicitPtr f, const GridGeometry& g) : field_(std::move(f), g) {}
  const GridGeometry& geometry() const override { return field_.geometry(); }
  float sample(std::int64_t i, std::int64_t j, std::int64_t k) const override {
    ++points;
    return field_.sample(i, j, k);
  }
  void sample_block(const Index3& lo, const Index3& n, float* out) const override {
    const std::int64_t count = n[0] * n[1] * n[2];
    block_samples += count;
    std::int64_t seen = largest_block.load();
    while (count > seen && !largest_block.compare_exchange_weak(seen, count)) {
    }
    field_.sample_block(lo, n, out);
  }
  double value(const Vec3& p) const override { return field_.value(p); }
  Vec3 gradient(const Vec3& p) const override { return field_.gradient(p); }
  mutable std::atomic<std::int64_t> points{0}, block_samples{0}, largest_block{0};

 private:
  ImplicitField field_;
};

const char* const kShapes[] = {"sphere", "torus", "box", "cylinder", "gyroid:period=11",
                               "csg", "double-torus", "shell"};

TEST(UniformDcComputed, ImplicitShapesGiveTheBlockPathsMesh) {
  std::int64_t rejected = 0, meshes = 0;
  for (const char* spec : kShapes) {
    const ImplicitPtr f = parse_implicit(spec);
    for (int res : {21, 38}) {
      for (bool quads : {false, true}) {
        SCOPED_TRACE(std::string(spec) + " at " + std::to_string(res) + (quads ? " quads" : ""));
        const ImplicitField field(f, grid_for(*f, res));
        SurfaceOptions opt;
        opt.quads = quads;
        const SurfaceStats st = expect_fast_equals_blocks(field, opt);
        rejected += st.mass_point_vertices;
        ++meshes;
      }
    }
  }
  EXPECT_EQ(meshes, 32);
  // The QEF fallback (minimisers off the surface) was reached.
  EXPECT_GT(rejected, 0);
}

TEST(UniformDcComputed, MirroredAnisotropicGridsAtOneAndTwoThreads) {
  const ImplicitPtr f = parse_implicit("gyroid:period=13,t=0.3");
  GridGeometry g = grid_for(*f, 33);
  g.spacing = Vec3(1.3 * g.spacing[0], 0.8 * g.spacing[1], g.spacing[2]);
  g.direction << 0, 1, 0, 1, 0, 0, 0, 0, 1;  // determinant -1
  const ImplicitField field(f, g);
  for (int threads : {1, 2}) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    tbb::global_control c(tbb::global_control::max_allowed_parallelism,
                          static_cast<size_t>(threads));
    SurfaceOptions opt;
    EXPECT_GT(expect_fast_equals_blocks(field, opt).triangles, 5000);
    opt.quads = true;
    expect_fast_equals_blocks(field, opt);
  }
}

TEST(UniformDcComputed, NoiseThroughAComputedFieldGivesTheBlockPathsMesh) {
  std::mt19937 rng(99);
  std::int64_t ambiguous = 0, flipped = 0, multi = 0, rejected = 0;
  for (int trial = 0; trial < 8; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    Volume v;
    v.geometry.dims = Index3{2 + (trial * 7) % 23, 9 + (trial * 5) % 19, 3 + (trial * 3) % 17};
    v.values.resize(static_cast<size_t>(v.geometry.sample_count()));
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (float& x : v.values) x = u(rng);
    if (trial % 2 == 1) {
      // Smoother noise (coarse noise, trilinear 3x): QEF minimisers pass the surface test more
      // often, and some fold.
      Volume coarse;
      coarse.geometry.dims = Index3{v.geometry.dims[0] / 3 + 2, v.geometry.dims[1] / 3 + 2,
                                    v.geometry.dims[2] / 3 + 2};
      coarse.values.resize(static_cast<size_t>(coarse.geometry.sample_count()));
      for (float& x : coarse.values) x = u(rng);
      for (std::int64_t k = 0; k < v.geometry.dims[2]; ++k)
        for (std::int64_t j = 0; j < v.geometry.dims[1]; ++j)
          for (std::int64_t i = 0; i < v.geometry.dims[0]; ++i)
            v.values[static_cast<size_t>(v.geometry.flat_index(i, j, k))] = static_cast<float>(
                trilinear(coarse, Vec3(double(i) / 3.0, double(j) / 3.0, double(k) / 3.0)));
    }
    const ComputedView field(v);
    SurfaceOptions opt;
    opt.iso = std::uniform_real_distribution<double>(0.3, 0.7)(rng);
    const SurfaceStats st = expect_fast_equals_blocks(field, opt);
    ambiguous += st.ambiguous_faces;
    flipped += st.flipped_faces;
    multi += st.multi_sheet_cells;
    rejected += st.mass_point_vertices;
    // Mass points: the image path's mesh of the same samples.
    opt.qef_vertices = false;
    SurfaceStats a, b;
    const VolumeField stored(v);
    expect_same_mesh(uniform_dual_contour(field, opt, &a), uniform_dual_contour(stored, opt, &b));
    expect_same_stats(a, b);
  }
  EXPECT_GT(ambiguous, 300);
  EXPECT_GT(flipped, 3);
  EXPECT_GT(multi, 100);
  EXPECT_GT(rejected, 1000);
}

TEST(UniformDcComputed, MassPointVerticesGiveTheSampledVolumesMesh) {
  for (const char* spec : kShapes) {
    for (int res : {26, 41}) {
      SCOPED_TRACE(std::string(spec) + " at " + std::to_string(res));
      const ImplicitPtr f = parse_implicit(spec);
      const GridGeometry g = grid_for(*f, res);
      const ImplicitField field(f, g);
      const Volume sampled = sample_implicit(*f, g);
      const VolumeField stored(sampled);
      SurfaceOptions opt;
      opt.qef_vertices = false;
      SurfaceStats a, b;
      const Mesh from_function = uniform_dual_contour(field, opt, &a);
      expect_same_mesh(from_function, uniform_dual_contour(stored, opt, &b));
      expect_same_stats(a, b);
      EXPECT_EQ(a.mass_point_vertices, 0);
      // The QEF mesh has the same cells, vertices and faces, in other places.
      SurfaceStats q;
      const Mesh with_qef = uniform_dual_contour(field, SurfaceOptions{}, &q);
      EXPECT_EQ(q.vertices, a.vertices);
      EXPECT_EQ(q.triangles, a.triangles);
      EXPECT_FALSE(with_qef.points == from_function.points);
    }
  }
}

TEST(UniformDcComputed, SamplesBandsOfRowsAboutTwiceNeverTheWholeGrid) {
  const ImplicitPtr f = parse_implicit("gyroid:period=12");
  const CountingField field(f, grid_for(*f, 70));
  const GridGeometry& g = field.geometry();
  SurfaceStats st;
  uniform_dual_contour(field, SurfaceOptions{}, &st);
  const std::int64_t grid = g.sample_count();
  // One band: at most 32 rows of one layer.
  EXPECT_LE(field.largest_block.load(), 32 * g.dims[0]);
  // The bits pass samples the grid once, the slabs of the vertex pass 9 layers of every 8
  // (the gyroid crosses every slab).
  const std::int64_t slabs = (g.dims[2] + 1 + 7) / 8;
  std::int64_t slab_layers = 0;
  for (std::int64_t s = 0; s < slabs; ++s)
    slab_layers += std::min<std::int64_t>(8 * s + 8, g.dims[2]) - std::max<std::int64_t>(8 * s - 1, 0);
  EXPECT_EQ(field.block_samples.load(), grid + slab_layers * g.dims[0] * g.dims[1]);
  // Point samples: the corners of cells with an ambiguous face only.
  EXPECT_LE(field.points.load(), 8 * st.ambiguous_faces * 2);
  EXPECT_GT(st.triangles, 20000);
}

}  // namespace
}  // namespace octomesh
