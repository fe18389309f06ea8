// The adaptive signed octree: tiling, balance, level bounds, regions of interest, collapse of
// homogeneous regions, key queries and minimal edges, on analytic fields.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <set>

#include "common/errors.h"
#include "octree/octree.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

// A sphere of `radius` voxels centred in a grid of n^3 samples with 1 mm spacing.
GridGeometry cube_grid(std::int64_t n) {
  GridGeometry g;
  g.dims = {n, n, n};
  g.origin = Vec3::Constant(-0.5 * static_cast<double>(n - 1));
  return g;
}

std::uint64_t spread(std::uint64_t a) {
  std::uint64_t r = 0;
  for (int b = 0; b < 21; ++b) r |= (a >> b & 1u) << (3 * b);
  return r;
}
std::uint64_t morton_of(const Index3& p) {
  return spread(static_cast<std::uint64_t>(p[0])) | spread(static_cast<std::uint64_t>(p[1])) << 1 |
         spread(static_cast<std::uint64_t>(p[2])) << 2;
}

// The leaves tile the root exactly: in Morton order each leaf's range of voxel codes starts where
// the previous one ended, the first at 0 and the last at the end of the root.
void expect_exact_tiling(const Octree& t) {
  std::uint64_t next = 0;
  std::uint64_t volume = 0;
  for (size_t i = 0; i < t.leaf_count(); ++i) {
    const std::uint64_t s = static_cast<std::uint64_t>(t.leaf_size(i));
    ASSERT_EQ(morton_of(t.leaf_origin(i)), next) << "leaf " << i;
    next += s * s * s;
    volume += s * s * s;
    for (int a = 0; a < 3; ++a)
      ASSERT_EQ(t.leaf_origin(i)[static_cast<size_t>(a)] % t.leaf_size(i), 0);
  }
  const std::uint64_t r = static_cast<std::uint64_t>(t.root_size());
  EXPECT_EQ(volume, r * r * r);
  EXPECT_EQ(next, r * r * r);
}

void expect_balanced(const Octree& t, int d) {
  std::int64_t checked = 0;
  for (size_t i = 0; i < t.leaf_count(); ++i) {
    const auto levels = t.neighbour_levels(i);
    for (int k = 0; k < 26; ++k) {
      const int l = levels[static_cast<size_t>(k)];
      if (l < 0) continue;
      ++checked;
      ASSERT_LE(std::abs(l - t.leaf_level(i)), d) << "leaf " << i << " direction " << k;
    }
  }
  EXPECT_GT(checked, 0);
}

TEST(OctreeAdaptive, VoxelLevelLeavesRoomForTheOutsideLayer) {
  GridGeometry g = cube_grid(63);
  EXPECT_EQ(octree_voxel_level(g), 6);  // 63 + 1 = 64
  g.dims = {64, 10, 10};
  EXPECT_EQ(octree_voxel_level(g), 7);  // 65 > 64
  g.dims = {2, 2, 2};
  EXPECT_EQ(octree_voxel_level(g), 2);
  g.dims = {1, 5, 5};
  EXPECT_THROW(octree_voxel_level(g), InputError);
}

TEST(OctreeAdaptive, SphereTilesBalancesAndCollapses) {
  for (int d : {1, 2}) {
    const GridGeometry g = cube_grid(96);
    ImplicitField field(make_sphere(Vec3::Zero(), 30.0), g);
    OctreeOptions o;
    o.max_level_difference = d;
    const Octree t(field, 0.0, o);
    SCOPED_TRACE(d);
    EXPECT_EQ(t.voxel_level(), 7);
    expect_exact_tiling(t);
    expect_balanced(t, d);
    // Key queries agree with the leaves.
    for (size_t i = 0; i < t.leaf_count(); i += 7) {
      ASSERT_EQ(t.find_leaf(t.leaf(i)), static_cast<std::int64_t>(i));
      const Index3 o3 = t.leaf_origin(i);
      const std::int64_t s = t.leaf_size(i) - 1;
      ASSERT_EQ(t.leaf_containing({o3[0] + s, o3[1], o3[2] + s}), static_cast<std::int64_t>(i));
    }
    EXPECT_EQ(t.leaf_containing({-1, 0, 0}), -1);
    EXPECT_EQ(t.leaf_containing({0, 0, t.root_size()}), -1);
    // Homogeneous regions are collapsed: the leaves are far fewer than the sphere's voxels and
    // within a constant of its surface area (4 pi 30^2 = 11310 voxels^2).
    const double area = 4.0 * M_PI * 30.0 * 30.0;
    // Surface cells end at level 6 (2 voxels): about 1.5 area / 4 of them.
    EXPECT_LT(static_cast<double>(t.leaf_count()), 1.5 * area);
    EXPECT_GT(t.stats().heterogeneous_leaves, 0);
    EXPECT_LT(static_cast<double>(t.stats().heterogeneous_leaves), 0.5 * area);
  }
}

TEST(OctreeAdaptive, LeafCountGrowsWithTheAreaNotTheVolume) {
  // Doubling the radius (and the grid) multiplies the area by 4 and the volume by 8.
  std::int64_t leaves[2];
  for (int k = 0; k < 2; ++k) {
    const std::int64_t n = 60 << k;
    ImplicitField field(make_sphere(Vec3::Zero(), 25.0 * (1 << k)), cube_grid(n));
    OctreeOptions o;
    o.error_tol = 0.0;  // every surface cell down to the voxel level
    const Octree t(field, 0.0, o);
    leaves[k] = static_cast<std::int64_t>(t.leaf_count());
    // Surface leaves all at the voxel level: the heterogeneous leaves are exactly the voxel cells
    // whose corners straddle the surface.
    std::int64_t crossed = 0;
    for (std::int64_t k2 = 0; k2 + 1 < n; ++k2)
      for (std::int64_t j = 0; j + 1 < n; ++j)
        for (std::int64_t i = 0; i + 1 < n; ++i) {
          bool in = false, out = false;
          for (int c = 0; c < 8; ++c)
            (field.sample(i + (c & 1), j + (c >> 1 & 1), k2 + (c >> 2)) >= 0.0f ? in : out) = true;
          crossed += in && out;
        }
    EXPECT_EQ(t.stats().heterogeneous_leaves, crossed);
  }
  const double ratio = static_cast<double>(leaves[1]) / static_cast<double>(leaves[0]);
  EXPECT_GT(ratio, 3.5);
  EXPECT_LT(ratio, 4.5);
}

TEST(OctreeAdaptive, LevelBoundsAndRegionsOfInterest) {
  const GridGeometry g = cube_grid(64);
  ImplicitField field(make_sphere(Vec3::Zero(), 20.0), g);
  OctreeOptions o;
  o.min_level = 3;
  o.max_level = 5;
  {
    const Octree t(field, 0.0, o);
    expect_exact_tiling(t);
    for (size_t i = 0; i < t.leaf_count(); ++i) {
      ASSERT_GE(t.leaf_level(i), 3);
      ASSERT_LE(t.leaf_level(i), 5);
    }
    EXPECT_GT(t.stats().leaves_per_level[5], 0);
  }
  // A box region far from the surface (inside the sphere) and a sphere region on it.
  o.min_level = 0;
  o.max_level = -1;
  RegionOfInterest box;
  box.a = Vec3(-6, -6, -6);
  box.b = Vec3(2, 3, 4);
  box.level = 6;
  RegionOfInterest ball;
  ball.shape = RegionOfInterest::Shape::kSphere;
  ball.a = Vec3(20, 0, 0);
  ball.b = Vec3(4, 0, 0);
  ball.level = 7;
  o.regions = {box, ball};
  const Octree t(field, 0.0, o);
  expect_exact_tiling(t);
  expect_balanced(t, 1);
  std::int64_t in_box = 0, in_ball = 0;
  for (size_t i = 0; i < t.leaf_count(); ++i) {
    const Index3 c = t.leaf_origin(i);
    const double s = static_cast<double>(t.leaf_size(i));
    Vec3 lo = g.to_physical(Octree::to_index(
        Vec3(static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2]))));
    Vec3 hi = lo + Vec3::Constant(s);
    bool meets_box = true;
    for (int a = 0; a < 3; ++a)
      if (hi[a] < box.a[a] || lo[a] > box.b[a]) meets_box = false;
    const Vec3 nearest = ball.a.cwiseMax(lo).cwiseMin(hi);
    const bool meets_ball = (nearest - ball.a).norm() <= ball.b.x();
    if (meets_box) {
      ++in_box;
      ASSERT_GE(t.leaf_level(i), 6);
    }
    if (meets_ball) {
      ++in_ball;
      ASSERT_EQ(t.leaf_level(i), 7);
    }
  }
  // The box spans 8 x 9 x 10 mm: at least that many voxel pairs' worth of level-6 cells.
  EXPECT_GE(in_box, 4 * 4 * 5);
  EXPECT_GE(in_ball, 4 * 4 * 4);
}

TEST(OctreeAdaptive, StoredAndComputedFieldsGiveTheSameTree) {
  // With seed_level at the voxel level the computed field's homogeneity test is exact too.
  const GridGeometry g = cube_grid(50);
  const ImplicitPtr f = make_torus(Vec3(0.5, -0.3, 0.2), 14.0, 6.0);
  const Volume v = sample_implicit(*f, g);
  VolumeField stored(v);
  ImplicitField computed(f, g);
  OctreeOptions o;
  o.seed_level = 19;
  o.distance_tol = 0.0;  // a test on stored data only
  const Octree a(stored, 0.0, o), b(computed, 0.0, o);
  ASSERT_EQ(a.leaf_count(), b.leaf_count());
  for (size_t i = 0; i < a.leaf_count(); ++i) ASSERT_EQ(a.leaf_key(i), b.leaf_key(i));
  EXPECT_LT(a.leaf_count(), static_cast<size_t>(50 * 50 * 50 / 4));
}

TEST(OctreeAdaptive, MinimalEdgesHaveRingsOfThreeOrFourTouchingLeaves) {
  const GridGeometry g = cube_grid(72);
  ImplicitField field(make_double_torus(Vec3::Zero(), 12.0, 5.0), g);
  OctreeOptions o;
  o.error_tol = 2.0;
  const Octree t(field, 0.0, o);
  const auto edges = t.minimal_edges(true);
  ASSERT_GT(edges.size(), 1000u);
  std::set<std::tuple<std::int64_t, std::int64_t, std::int64_t, int>> seen;
  std::int64_t triangles = 0;
  for (const MinimalEdge& e : edges) {
    ASSERT_TRUE(e.sign_change());
    ASSERT_TRUE(seen.insert({e.start[0], e.start[1], e.start[2], e.axis}).second);
    const std::int64_t len = std::int64_t{1} << (t.voxel_level() - e.level);
    std::set<std::int32_t> distinct(e.ring.begin(), e.ring.end());
    ASSERT_GE(distinct.size(), 3u);
    triangles += distinct.size() == 3;
    for (std::int32_t l : e.ring) {
      ASSERT_GE(l, 0);
      // The leaf contains the edge on its boundary and is no finer than the edge.
      const Index3 o3 = t.leaf_origin(static_cast<size_t>(l));
      const std::int64_t s = t.leaf_size(static_cast<size_t>(l));
      ASSERT_GE(s, len);
      for (int a = 0; a < 3; ++a) {
        const std::int64_t lo = e.start[static_cast<size_t>(a)];
        const std::int64_t hi = lo + (a == e.axis ? len : 0);
        ASSERT_GE(lo, o3[static_cast<size_t>(a)]);
        ASSERT_LE(hi, o3[static_cast<size_t>(a)] + s);
      }
    }
    ASSERT_EQ(e.start_inside, t.inside(e.start));
  }
  // Coarse leaves next to fine ones give triangles.
  EXPECT_GT(triangles, 0);
}

TEST(OctreeAdaptive, BadOptionsAreRejected) {
  ImplicitField field(make_sphere(Vec3::Zero(), 5.0), cube_grid(16));
  OctreeOptions o;
  o.max_level = 9;
  EXPECT_THROW(Octree(field, 0.0, o), InputError);
  o = OctreeOptions();
  o.min_level = 4;
  o.max_level = 3;
  EXPECT_THROW(Octree(field, 0.0, o), InputError);
  o = OctreeOptions();
  o.error_tol = -1.0;
  EXPECT_THROW(Octree(field, 0.0, o), InputError);
  o = OctreeOptions();
  o.max_level_difference = 3;
  EXPECT_THROW(Octree(field, 0.0, o), InputError);
  o = OctreeOptions();
  EXPECT_THROW(Octree(field, std::nan(""), o), InputError);
}

}  // namespace
}  // namespace octomesh
