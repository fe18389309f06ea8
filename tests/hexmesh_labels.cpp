// hexmesh/label_hexes: multi-material dual hexes of label images: synthetic volumes (split box,
// nested spheres, three labels meeting on a line, random blobs) and a few AAL labels; exact
// per-label volumes, conforming interfaces, then pillowing along the interfaces and smoothing.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <random>
#include <string>

#include "common/errors.h"
#include "hexmesh/label_hexes.h"
#include "quality/hex_improve.h"
#include "quality/pillow.h"
#include "quality/validate.h"
#include "tests/label_fixtures.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

// A label volume of n^3 samples, all background (label 0).
Volume background(int n) {
  return testing::label_volume(n, n, n, [](int, int, int) { return 0; });
}

// The hexes of one material as a mesh (same point ids).
Mesh material_mesh(const Mesh& m, std::int32_t label) {
  Mesh out;
  out.points = m.points;
  for (size_t h = 0; h < m.hexes.size(); ++h)
    if (m.hexes.material[h] == label) out.hexes.add(m.hexes.cells[h], label);
  return out;
}

std::map<std::int32_t, double> volumes_by_material(const Mesh& m) {
  std::map<std::int32_t, double> out;
  for (std::int32_t l : m.hexes.material) out[l] = 0.0;
  for (auto& [l, v] : out) v = check_volume(material_mesh(m, l)).total_volume;
  return out;
}

struct LabelRun {
  LabelHexStats stats;
  VolumeCheck raw, pillowed, improved;
  bool with_materials = true;  // the layer went along the interfaces too
  Mesh raw_mesh, final_mesh;
};

LabelRun run(const Volume& v, const LabelHexOptions& o) {
  LabelRun r;
  r.raw_mesh = hexahedralize_labels(v, o, &r.stats);
  r.raw = check_volume(r.raw_mesh);
  Mesh m;
  try {
    m = pillow(r.raw_mesh, PillowOptions{}, nullptr);
  } catch (const MeshingError&) {
    r.with_materials = false;
    PillowOptions po;
    po.materials = false;
    m = pillow(r.raw_mesh, po, nullptr);
  }
  r.pillowed = check_volume(m);
  HexImproveOptions io;
  io.feature_angle_deg = 180.0;
  improve_hexes(m, io, nullptr);
  r.improved = check_volume(m);
  r.final_mesh = std::move(m);
  return r;
}

void expect_valid(const LabelRun& r) {
  for (const VolumeCheck* c : {&r.raw, &r.pillowed, &r.improved}) {
    EXPECT_TRUE(c->valid());
    EXPECT_EQ(c->inverted, 0);
    EXPECT_EQ(c->hanging_nodes, 0);
    EXPECT_EQ(c->overshared_faces, 0);
    EXPECT_TRUE(c->boundary.closed_manifold());
  }
  EXPECT_EQ(r.final_mesh.hexes.material.size(), r.final_mesh.hexes.size());
}

// Voxel counts per label of the samples at least one voxel from the image border.
std::map<std::int32_t, std::int64_t> voxel_counts(const Volume& v) {
  std::map<std::int32_t, std::int64_t> out;
  for (std::int32_t l : v.labels)
    if (l != 0) ++out[l];
  return out;
}

TEST(HexmeshLabels, SplitBoxHasExactVolumesAndOneInterface) {
  Volume v = background(32);
  for (std::int64_t k = 4; k < 28; ++k)
    for (std::int64_t j = 4; j < 28; ++j)
      for (std::int64_t i = 4; i < 28; ++i)
        v.labels[static_cast<size_t>(v.geometry.flat_index(i, j, k))] = i < 16 ? 1 : 2;
  const LabelRun r = run(v, {});
  expect_valid(r);
  EXPECT_TRUE(r.with_materials);
  EXPECT_EQ(r.stats.hexes, 24 * 24 * 24);
  EXPECT_EQ(r.stats.labels, 2);
  const auto vol = volumes_by_material(r.raw_mesh);
  EXPECT_NEAR(vol.at(1), 12.0 * 24 * 24, 1e-9);
  EXPECT_NEAR(vol.at(2), 12.0 * 24 * 24, 1e-9);
  // Each label's hexes alone: a closed box surface; together they share the 24 x 24 interface.
  const VolumeCheck a = check_volume(material_mesh(r.raw_mesh, 1));
  const VolumeCheck b = check_volume(material_mesh(r.raw_mesh, 2));
  EXPECT_TRUE(a.valid());
  EXPECT_TRUE(b.valid());
  EXPECT_EQ(a.boundary_faces + b.boundary_faces - r.raw.boundary_faces, 2 * 24 * 24);
  // The layer goes along the boundary and both sides of the interface: no hex has two faces on
  // the boundary, and the interface's points stay where they were.
  EXPECT_EQ(r.pillowed.hexes_by_boundary_faces[2] + r.pillowed.hexes_by_boundary_faces[3], 0);
  for (size_t p = 0; p < r.raw_mesh.points.size(); ++p)
    if (r.raw_mesh.point_tags[p] & kTagInterface) {
      EXPECT_EQ((r.final_mesh.points[p] - r.raw_mesh.points[p]).norm(), 0.0);
    }
}

TEST(HexmeshLabels, NestedSpheresAndThreeLabelJunction) {
  Volume v = background(40);
  for (std::int64_t k = 0; k < 40; ++k)
    for (std::int64_t j = 0; j < 40; ++j)
      for (std::int64_t i = 0; i < 40; ++i) {
        const double r2 = (i - 19.5) * (i - 19.5) + (j - 19.5) * (j - 19.5) + (k - 19.5) * (k - 19.5);
        std::int32_t l = r2 < 64 ? 1 : r2 < 256 ? 2 : 0;
        // A third label on the half x > 24 of the shell: three labels meet on a circle.
        if (l == 2 && i > 24) l = 3;
        v.labels[static_cast<size_t>(v.geometry.flat_index(i, j, k))] = l;
      }
  const LabelRun r = run(v, {});
  expect_valid(r);
  EXPECT_EQ(r.stats.labels, 3);
  const auto counts = voxel_counts(v);
  const auto vol = volumes_by_material(r.raw_mesh);
  for (const auto& [l, n] : counts) {
    EXPECT_NEAR(vol.at(l), static_cast<double>(n), 1e-9) << l;
    EXPECT_TRUE(check_volume(material_mesh(r.raw_mesh, l)).valid()) << l;
  }
  EXPECT_EQ(r.raw.boundary.components, 1);
  EXPECT_GT(r.stats.interface_points, 0);
  std::printf("nested: %lld hexes, %lld interface points, pillowed along interfaces %d, %lld -> %lld\n",
              static_cast<long long>(r.stats.hexes),
              static_cast<long long>(r.stats.interface_points), r.with_materials,
              static_cast<long long>(r.raw.hexes), static_cast<long long>(r.pillowed.hexes));
}

TEST(HexmeshLabels, RandomBlobsStayConforming) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 6; ++trial) {
    Volume v = background(20);
    std::uniform_int_distribution<int> pos(3, 16), lab(1, 3), rad(2, 5);
    for (int b = 0; b < 6; ++b) {
      const int cx = pos(rng), cy = pos(rng), cz = pos(rng), rr = rad(rng), l = lab(rng);
      for (std::int64_t k = 1; k < 19; ++k)
        for (std::int64_t j = 1; j < 19; ++j)
          for (std::int64_t i = 1; i < 19; ++i)
            if ((i - cx) * (i - cx) + (j - cy) * (j - cy) + (k - cz) * (k - cz) <= rr * rr)
              v.labels[static_cast<size_t>(v.geometry.flat_index(i, j, k))] = l;
    }
    const LabelRun r = run(v, {});
    SCOPED_TRACE(trial);
    expect_valid(r);
    const auto vol = volumes_by_material(r.raw_mesh);
    double total = 0;
    for (const auto& [l, x] : vol) total += x;
    EXPECT_NEAR(total, r.raw.total_volume, 1e-6 * r.raw.total_volume);
    // Without pinch fixes every label keeps exactly its voxels.
    if (r.stats.manifold_fixes == 0) {
      for (const auto& [l, n] : voxel_counts(v)) {
        EXPECT_NEAR(vol.at(l), static_cast<double>(n), 1e-9);
      }
    }
  }
}

TEST(HexmeshLabels, BadLabelsAreInputErrors) {
  Volume v = background(8);
  v.labels[100] = 4;
  LabelHexOptions o;
  o.labels = {5};
  EXPECT_THROW(hexahedralize_labels(v, o), InputError);
  o.labels = {0};
  EXPECT_THROW(hexahedralize_labels(v, o), InputError);
  Volume f;
  f.geometry.dims = {8, 8, 8};
  f.values.assign(512, 0.0f);
  EXPECT_THROW(hexahedralize_labels(f, {}), InputError);
}

TEST(HexmeshLabels, AalLabels) {
  // Six neighbouring AAL regions (hippocampus 37, 38, parahippocampal gyrus 39, 40, amygdala
  // 41, 42) at 1 mm: valid and conforming; every hex is one voxel, so each label's volume is
  // its voxel count plus the vertices the pinch removal gave it, and the total is exact.
  VolumeReadOptions ro;
  ro.labels = true;
  const Volume v = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/aal.nii.gz", ro);
  ASSERT_TRUE(v.is_labels());
  LabelHexOptions o;
  o.labels = {37, 38, 39, 40, 41, 42};
  const LabelRun r = run(v, o);
  expect_valid(r);
  EXPECT_EQ(r.stats.labels, 6);
  const double voxel = std::abs(v.geometry.spacing.prod());
  const auto vol = volumes_by_material(r.raw_mesh);
  std::map<std::int32_t, std::int64_t> counts;
  std::int64_t total = 0;
  for (std::int32_t l : v.labels)
    if (l >= 37 && l <= 42) ++counts[l];
  for (const auto& [l, n] : counts) {
    EXPECT_GE(vol.at(l), voxel * static_cast<double>(n) * (1 - 1e-9)) << l;
    EXPECT_LE(vol.at(l), voxel * static_cast<double>(n + r.stats.manifold_fixes) * (1 + 1e-9)) << l;
    total += n;
  }
  EXPECT_EQ(r.stats.hexes, total + r.stats.manifold_fixes);
  EXPECT_NEAR(r.raw.total_volume, voxel * static_cast<double>(r.stats.hexes),
              1e-9 * r.raw.total_volume);
  for (const auto& [l, n] : counts)
    EXPECT_TRUE(check_volume(material_mesh(r.raw_mesh, l)).conforming()) << l;
  std::printf("aal 37-42: %lld hexes, fixes %lld, interface points %lld, along interfaces %d, "
              "%lld after the layer\n",
              static_cast<long long>(r.stats.hexes), static_cast<long long>(r.stats.manifold_fixes),
              static_cast<long long>(r.stats.interface_points), r.with_materials,
              static_cast<long long>(r.pillowed.hexes));
}

}  // namespace
}  // namespace octomesh
