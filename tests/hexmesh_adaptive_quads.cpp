// hexmesh/adaptive_quads: the adaptive quad surface (9-trees over a coarse uniform quad surface,
// split by the 2-D 3-refinement templates) of implicit shapes and of a Colin27 block is all
// quads, closed, 2-manifold, outward oriented, of the right Euler characteristic, without
// degenerate or folded quads, with its vertices on the isosurface, and has a fraction of the
// uniform quad surface's quads.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "common/errors.h"
#include "contour/surface.h"
#include "hexmesh/adaptive_quads.h"
#include "hexmesh/hexahedralize.h"
#include "quality/validate.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

struct Measured {
  AdaptiveQuadStats stats;
  SurfaceCheck check;
  std::int64_t uniform_quads = 0;
  double max_vertex = 0;  // voxels
  double max_centre = 0;  // voxels: the quads' bilinear centres
};

Measured measure(const GridField& field, const AdaptiveQuadOptions& options, const char* name) {
  Measured r;
  const Mesh m = adaptive_quad_surface(field, options, &r.stats);
  r.check = check_surface(m);
  SurfaceOptions so;
  so.iso = options.iso;
  so.quads = true;
  r.uniform_quads = static_cast<std::int64_t>(extract_surface(field, so).quads.size());
  const SurfaceDistance d = hex_isosurface_distance(field, options.iso);
  const double voxel = field.geometry().spacing.minCoeff();
  for (const Vec3& p : m.points) r.max_vertex = std::max(r.max_vertex, d(p) / voxel);
  for (const auto& q : m.quads.cells) {
    Vec3 c = Vec3::Zero();
    for (const std::int32_t v : q) c += 0.25 * m.points[static_cast<size_t>(v)];
    r.max_centre = std::max(r.max_centre, d(c) / voxel);
  }
  const auto& l = r.stats.leaves_per_level;
  std::printf("%s: level %d (%lld voxels), %d refinements, %lld coarse quads, leaves %lld %lld "
              "%lld %lld, split distance %lld closure %lld folds %lld, %lld quads (uniform "
              "%lld, %.2fx), pulled %lld folded %lld, chi %lld, vertices within %.2e, centres %.3f voxel, "
              "%.2f s\n",
              name, r.stats.level, static_cast<long long>(r.stats.cell_voxels),
              r.stats.refinement_levels, static_cast<long long>(r.stats.coarse_quads),
              static_cast<long long>(l[0]), static_cast<long long>(l[1]),
              static_cast<long long>(l[2]), static_cast<long long>(l[3]),
              static_cast<long long>(r.stats.split_for_distance),
              static_cast<long long>(r.stats.split_for_closure),
              static_cast<long long>(r.stats.split_for_folds),
              static_cast<long long>(r.stats.quads), static_cast<long long>(r.uniform_quads),
              static_cast<double>(r.uniform_quads) / static_cast<double>(r.stats.quads),
              static_cast<long long>(r.stats.pulled_points), static_cast<long long>(r.stats.folded_quads),
              static_cast<long long>(r.check.euler_characteristic), r.max_vertex, r.max_centre,
              r.stats.seconds);
  return r;
}

void expect_surface(const Measured& r, std::int64_t euler, double min_factor) {
  EXPECT_EQ(r.check.triangles, 0);
  EXPECT_EQ(r.check.quads, r.stats.quads);
  EXPECT_TRUE(r.check.closed_manifold());
  EXPECT_EQ(r.check.boundary_edges, 0);
  EXPECT_EQ(r.check.nonmanifold_edges, 0);
  EXPECT_TRUE(r.check.oriented());
  EXPECT_EQ(r.check.degenerate_faces, 0);
  EXPECT_EQ(r.check.unreferenced_vertices, 0);
  EXPECT_EQ(r.check.components, 1);
  EXPECT_EQ(r.check.euler_characteristic, euler);
  EXPECT_GT(r.check.enclosed_volume, 0.0);  // outward
  EXPECT_EQ(r.stats.folded_quads, 0);
  EXPECT_EQ(r.stats.pulled_points, 0);
  EXPECT_LE(static_cast<double>(r.stats.quads) * min_factor, static_cast<double>(r.uniform_quads));
  EXPECT_LE(r.max_vertex, 1e-3);
}

// The shape's adaptive quad surface at 64^3 with the default options: expect_surface, centres
// within the tolerance, the enclosed volume within 1 % of the exact one.
Measured shape(const ImplicitPtr& f, const char* name, std::int64_t euler, double min_factor) {
  const ImplicitField field(f, grid_for(*f, 64));
  const AdaptiveQuadOptions o;
  const Measured r = measure(field, o, name);
  expect_surface(r, euler, min_factor);
  EXPECT_LE(r.max_centre, o.tolerance);
  EXPECT_NEAR(r.check.enclosed_volume, f->exact_volume(), 0.01 * f->exact_volume());
  return r;
}

TEST(HexmeshAdaptiveQuads, Sphere) {
  // Measured: cells of 8 voxels, 258 coarse quads, each split once: 2,322 quads against 16,344
  // (7.04x), centres within 0.071 voxel.
  const Measured r = shape(make_sphere(Vec3::Zero(), 24.0), "sphere 64", 2, 6.0);
  EXPECT_GT(r.stats.split_for_distance, 0);
}

TEST(HexmeshAdaptiveQuads, Torus) {
  // Measured: cells of 4 voxels, 628 coarse quads, 233 kept, the others split (193 of them for
  // the closure): 4,828 quads against 9,824 (2.03x), centres within 0.217 voxel.
  const Measured r = shape(make_torus(Vec3::Zero(), 20.0, 8.0), "torus 64", 0, 1.9);
  EXPECT_GT(r.stats.split_for_distance, 0);
  EXPECT_GT(r.stats.split_for_closure, 0);
  EXPECT_GT(r.stats.leaves_per_level[0], 0);
}

TEST(HexmeshAdaptiveQuads, Box) {
  // Measured: cells of 8 voxels whose QEF points are the box's corners and edges: no coarse quad
  // strays, 166 quads against 11,312.
  const Measured r = shape(make_box(Vec3::Zero(), Vec3(20, 15, 10)), "box 64", 2, 50.0);
  EXPECT_EQ(r.stats.split_for_distance, 0);
}

TEST(HexmeshAdaptiveQuads, BrainBlockKeepsTheCoarseTopology) {
  // A ch2bet block (the hex_bench --block 55 84 28 32 region): the sign test keeps the voxel
  // level (no refinement, no gain: measured 8,532 quads against 9,628 uniform ones); at cells of
  // 2 and 4 voxels the split surface stays closed, oriented and of the coarse surface's topology,
  // but splitting to 2/3 and 4/9 voxel costs more quads than the voxel level (measured 16,362 and
  // 34,344), and the coarse levels lose small components (the brain needs coarsening from the
  // voxel level instead).
  const Volume v = crop_padded(read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz"),
                               {55, 84, 28}, 32);
  const VolumeField field(v);
  for (const int level : {-1, 5}) {
    AdaptiveQuadOptions o;
    o.iso = 60;
    o.level = level;
    const Measured r = measure(field, o, "ch2bet block");
    HexOptions ho;
    ho.iso = 60;
    ho.level = r.stats.level;
    ho.max_cell_voxels = o.max_cell_voxels;
    const SurfaceCheck coarse = check_surface(boundary_surface(hexahedralize(field, ho)));
    EXPECT_EQ(r.stats.level, level < 0 ? 6 : level);
    EXPECT_EQ(r.check.triangles, 0);
    EXPECT_TRUE(r.check.closed_manifold());
    EXPECT_TRUE(r.check.oriented());
    EXPECT_EQ(r.check.unreferenced_vertices, 0);
    EXPECT_EQ(r.check.components, coarse.components);
    EXPECT_EQ(r.check.euler_characteristic, coarse.euler_characteristic);
    EXPECT_GT(r.check.enclosed_volume, 0.0);
  }
}

TEST(HexmeshAdaptiveQuads, BadOptions) {
  const ImplicitPtr f = make_sphere(Vec3::Zero(), 10.0);
  const ImplicitField field(f, grid_for(*f, 24));
  AdaptiveQuadOptions o;
  o.refinement_levels = 5;
  EXPECT_THROW(adaptive_quad_surface(field, o), InputError);
  o.refinement_levels = -2;
  EXPECT_THROW(adaptive_quad_surface(field, o), InputError);
  o.refinement_levels = 0;  // the coarse surface itself, projected
  o.tolerance = 0;
  EXPECT_THROW(adaptive_quad_surface(field, o), InputError);
  o.tolerance = 0.25;
  AdaptiveQuadStats st;
  const Mesh m = adaptive_quad_surface(field, o, &st);
  EXPECT_EQ(st.quads, st.coarse_quads);
  EXPECT_EQ(static_cast<std::int64_t>(m.quads.size()), st.coarse_quads);
}

}  // namespace
}  // namespace octomesh
