// improve_tets (quality/tet_improve.h) with the options of `octomesh tet` on a block of the
// Colin27 brain (ch2bet, iso 60): the floor it reaches, the mesh stays valid, the boundary
// vertices move onto the isosurface; the collapse of clusters of almost coincident vertices.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "quality/metrics.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"
#include "volumes/volume.h"

namespace octomesh {
namespace {

// Newton steps along the gradient onto value = iso (index coordinates inside), or the point
// itself when the walk does not converge within 2 voxels.
std::function<Vec3(const Vec3&)> onto_isosurface(const GridField& f, double iso) {
  return [&f, iso](const Vec3& x) {
    const Vec3 start = f.geometry().to_index(x);
    Vec3 p = start;
    for (int it = 0; it < 20; ++it) {
      const double r = f.value(p) - iso;
      const Vec3 g = f.gradient(p);
      const double gg = g.squaredNorm();
      if (!(gg > 0.0)) break;
      if (std::abs(r) < 1e-6 * std::sqrt(gg)) return f.geometry().to_physical(p);
      Vec3 step = r * g / gg;
      if (step.norm() > 1.0) step.normalize();
      p -= step;
      if ((p - start).norm() > 2.0) break;
    }
    return x;
  };
}

struct Shape {
  double min_dihedral = 180.0;
  std::int64_t under_10 = 0;
  double max_distance = 0.0;  // boundary vertices away from the block's faces, voxels (first
                              // order: |f - iso| / |grad f|)
  std::int64_t beyond_half = 0;
};

Shape measure(const Mesh& m, const GridField& field, double iso) {
  Shape s;
  for (const auto& t : m.tets.cells) {
    const double d = tet_metrics({m.points[static_cast<size_t>(t[0])],
                                  m.points[static_cast<size_t>(t[1])],
                                  m.points[static_cast<size_t>(t[2])],
                                  m.points[static_cast<size_t>(t[3])]})
                         .min_dihedral;
    s.min_dihedral = std::min(s.min_dihedral, d);
    s.under_10 += d < 10.0;
  }
  const GridGeometry& g = field.geometry();
  for (size_t v = 0; v < m.points.size(); ++v) {
    if (!(m.point_tags[v] & kTagBoundary)) continue;
    const Vec3 p = g.to_index(m.points[v]);
    bool at_face = false;  // where the block cuts the brain the surface is not the isosurface
    for (int a = 0; a < 3; ++a) at_face = at_face || p[a] < 1.5 || p[a] > g.dims[a] - 2.5;
    if (at_face) continue;
    const double d = std::abs(field.value(p) - iso) / std::max(field.gradient(p).norm(), 1e-12);
    s.max_distance = std::max(s.max_distance, d);
    s.beyond_half += d > 0.5;
  }
  return s;
}

TEST(TetImproveBrain, BlockOfColin27ReachesTenDegreesWithTheSurfaceOperations) {
  const Volume full = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  // A 40^3 block of the left hemisphere's cortex.
  const Volume brain = block_average(full, {20, 80, 70}, {40, 40, 40}, 1);
  const VolumeField field(brain);
  TetOptions o;
  o.iso = 60.0;
  Mesh mesh = tetrahedralize(field, o);
  const Shape before = measure(mesh, field, o.iso);
  const VolumeCheck check_before = check_volume(mesh);
  // As `octomesh tet` does inside an isosurface.
  TetImproveOptions io;
  io.project = onto_isosurface(field, o.iso);
  const double voxel = field.geometry().spacing.minCoeff();
  io.fit_distance = 0.1 * voxel;
  io.surface_tolerance = 0.5 * voxel;
  io.optimise_below = 15.0;
  const TetImproveStats s = improve_tets(mesh, io);
  const Shape after = measure(mesh, field, o.iso);
  std::printf(
      "brain block: %lld -> %lld tets, min dihedral %.3f -> %.3f, under 10 deg %lld -> %lld, "
      "boundary max %.3f -> %.3f voxel (%lld -> %lld beyond 0.5), %lld fits, %lld caps, %lld "
      "boundary contractions, %lld optimised\n",
      static_cast<long long>(s.tets_before), static_cast<long long>(s.tets_after),
      before.min_dihedral, after.min_dihedral, static_cast<long long>(before.under_10),
      static_cast<long long>(after.under_10), before.max_distance, after.max_distance,
      static_cast<long long>(before.beyond_half), static_cast<long long>(after.beyond_half),
      static_cast<long long>(s.fits), static_cast<long long>(s.caps_removed),
      static_cast<long long>(s.boundary_contractions), static_cast<long long>(s.optimised));
  EXPECT_LT(before.min_dihedral, 0.1);
  EXPECT_GT(before.under_10, 30000);
  // The floor: the tracker's target of 10 degrees, no tet under it.
  EXPECT_GE(after.min_dihedral, 10.0);
  EXPECT_EQ(after.under_10, 0);
  EXPECT_GE(s.min_dihedral_after, s.min_dihedral_before);
  EXPECT_GE(s.min_mean_ratio_after, s.min_mean_ratio_before);
  EXPECT_GT(s.fits, 1000);
  EXPECT_GT(s.boundary_contractions, 0);
  // Boundary vertices no farther than before; the few left beyond half a voxel are the ones whose
  // fit would have gone under the floor.
  EXPECT_LE(after.max_distance, before.max_distance + 1e-9);
  EXPECT_LE(after.beyond_half, before.beyond_half);
  const VolumeCheck c = check_volume(mesh);
  EXPECT_EQ(c.inverted, 0);
  EXPECT_TRUE(c.valid());
  EXPECT_TRUE(c.boundary.closed_manifold());
  // The boundary's topology is kept: no void filled in.
  EXPECT_EQ(s.voids_filled, 0);
  EXPECT_EQ(c.boundary.components, check_before.boundary.components);
  EXPECT_EQ(c.boundary.euler_characteristic, check_before.boundary.euler_characteristic);
}

TEST(TetImproveBrain, ClusterCollapseRemovesTheNeedlesOfAlmostCoincidentVertices) {
  const Volume full = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  // A 32^3 block with clusters of dual-contouring vertices pressed against samples of value 60.
  const Volume brain = block_average(full, {118, 126, 42}, {32, 32, 32}, 1);
  const VolumeField field(brain);
  TetOptions o;
  o.iso = 60.0;
  const Mesh mesh = tetrahedralize(field, o);
  const double voxel = field.geometry().spacing.minCoeff();
  const auto improved = [&](double cluster_length, bool fill_voids, TetImproveStats* s) {
    Mesh m = mesh;
    TetImproveOptions io;
    io.fill_voids = fill_voids;
    io.project = onto_isosurface(field, o.iso);
    io.fit_distance = 0.1 * voxel;
    io.surface_tolerance = 0.5 * voxel;
    io.optimise_below = 15.0;
    io.cluster_length = cluster_length;
    *s = improve_tets(m, io);
    return m;
  };
  TetImproveStats plain_stats, cluster_stats, filled_stats;
  const Mesh plain = improved(0.0, false, &plain_stats);
  const Mesh clustered = improved(0.1 * voxel, false, &cluster_stats);
  const Mesh filled = improved(0.1 * voxel, true, &filled_stats);
  const Shape a = measure(plain, field, o.iso), b = measure(clustered, field, o.iso),
              bf = measure(filled, field, o.iso);
  std::printf("cluster block, voids filled: min dihedral %.4f, %lld clusters (%lld voids filled); "
              "kept: %lld collapses refused\n",
              bf.min_dihedral, static_cast<long long>(filled_stats.clusters),
              static_cast<long long>(filled_stats.voids_filled),
              static_cast<long long>(cluster_stats.void_refusals));
  std::printf("cluster block: under 10 deg %lld -> %lld, min dihedral %.4f -> %.4f, %lld clusters "
              "(%lld voids filled), boundary beyond 0.5 %lld -> %lld\n",
              static_cast<long long>(a.under_10), static_cast<long long>(b.under_10),
              a.min_dihedral, b.min_dihedral, static_cast<long long>(cluster_stats.clusters),
              static_cast<long long>(cluster_stats.voids_filled),
              static_cast<long long>(a.beyond_half), static_cast<long long>(b.beyond_half));
  EXPECT_EQ(plain_stats.clusters, 0);
  EXPECT_GT(cluster_stats.clusters, 50);
  // Measured: 26 -> 0 tets under 10 degrees, floor 0.07 -> 10.36 degrees with the voids kept
  // (the two voids' needles are the floor), 13.97 with them filled in.
  EXPECT_GT(a.under_10, 20);
  EXPECT_LT(a.min_dihedral, 0.1);
  EXPECT_EQ(b.under_10, 0);
  EXPECT_GE(b.min_dihedral, 10.0);
  EXPECT_EQ(bf.under_10, 0);
  EXPECT_GE(bf.min_dihedral, 13.0);
  EXPECT_GE(cluster_stats.min_dihedral_after, cluster_stats.min_dihedral_before);
  EXPECT_GE(cluster_stats.min_mean_ratio_after, cluster_stats.min_mean_ratio_before);
  const VolumeCheck c = check_volume(clustered);
  EXPECT_EQ(c.inverted, 0);
  EXPECT_TRUE(c.valid());
  EXPECT_TRUE(c.boundary.closed_manifold());
  // Every kTagBoundary vertex is on a boundary face and every boundary face's vertices are
  // tagged (voids filled in untag their vertex).
  const auto mismatched = [](const Mesh& m) {
    const Mesh surface = boundary_surface(m);
    std::vector<char> on(m.points.size(), 0);
    for (const auto& t : surface.tris.cells)
      for (std::int32_t v : t) on[static_cast<size_t>(v)] = 1;
    std::int64_t n = 0;
    for (size_t v = 0; v < m.points.size(); ++v) {
      const bool tagged = (m.point_tags[v] & kTagBoundary) != 0;
      n += (on[v] != 0) != tagged;
    }
    return n;
  };
  EXPECT_EQ(mismatched(plain), 0);
  EXPECT_EQ(mismatched(clustered), 0);
  EXPECT_EQ(mismatched(filled), 0);
  // fill_voids off (the default): collapses that would fill a void in are refused and the
  // boundary keeps its components and Euler characteristic; on: each void filled is a sphere
  // less.
  const VolumeCheck c0 = check_volume(mesh), cf = check_volume(filled);
  EXPECT_EQ(cluster_stats.voids_filled, 0);
  EXPECT_GT(cluster_stats.void_refusals, 0);
  EXPECT_EQ(c.boundary.components, c0.boundary.components);
  EXPECT_EQ(c.boundary.euler_characteristic, c0.boundary.euler_characteristic);
  EXPECT_GT(filled_stats.voids_filled, 0);
  EXPECT_EQ(cf.inverted, 0);
  EXPECT_TRUE(cf.valid());
  EXPECT_EQ(cf.boundary.components, c0.boundary.components - filled_stats.voids_filled);
  EXPECT_EQ(cf.boundary.euler_characteristic,
            c0.boundary.euler_characteristic - 2 * filled_stats.voids_filled);
  EXPECT_GE(bf.min_dihedral, b.min_dihedral - 1e-9);
}

}  // namespace
}  // namespace octomesh
