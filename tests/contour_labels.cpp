// Multi-material dual contouring of label images (contour/labels_dc.h): every label region's
// surface closed, manifold, oriented, with the expected Euler characteristic; interfaces shared
// exactly once; no self-intersecting triangle pair and no zero-area triangle (exact tests);
// enclosed volumes against voxel counts; on analytic label images, random ones and the AAL atlas.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "common/errors.h"
#include "contour/labels_dc.h"
#include "quality/self_intersection.h"
#include "quality/validate.h"
#include "tests/label_fixtures.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

using testing::label_volume;

/// The surface of one label region: every triangle with the label on one side, oriented outward.
Mesh region_surface(const Mesh& m, std::int32_t label) {
  Mesh r;
  r.points = m.points;
  for (size_t t = 0; t < m.tris.size(); ++t) {
    auto c = m.tris.cells[t];
    if (m.tris.material[t] == label) {
      r.tris.cells.push_back(c);
    } else if (m.tris.other_material[t] == label) {
      std::swap(c[1], c[2]);
      r.tris.cells.push_back(c);
    }
  }
  return r;
}

struct RegionFacts {
  SurfaceCheck check;
  std::int64_t voxels = 0;
};

/// Checks every invariant of the header and returns the per-label surface checks.
std::map<std::int32_t, RegionFacts> check_contour(const Volume& v, const LabelContour& c,
                                                  double volume_tolerance,
                                                  bool check_intersections = true) {
  const Mesh& m = c.mesh;
  EXPECT_EQ(m.tris.material.size(), m.tris.size());
  EXPECT_EQ(m.tris.other_material.size(), m.tris.size());
  EXPECT_EQ(c.vertex_kind.size(), m.points.size());
  // Tags: material < other_material, or other_material = -1; every label is a meshed one.
  for (size_t t = 0; t < m.tris.size(); ++t) {
    const std::int32_t a = m.tris.material[t], b = m.tris.other_material[t];
    EXPECT_GT(a, 0);
    EXPECT_TRUE(b == -1 || b > a) << a << " " << b;
    EXPECT_TRUE(std::binary_search(c.labels.begin(), c.labels.end(), a));
  }
  // Each triangle appears once (as a vertex set).
  std::vector<std::array<std::int32_t, 3>> sorted = m.tris.cells;
  for (auto& s : sorted) std::sort(s.begin(), s.end());
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end());

  std::map<std::int32_t, RegionFacts> facts;
  const double voxel = v.geometry.spacing.prod();
  for (std::int32_t l : v.labels)
    if (std::binary_search(c.labels.begin(), c.labels.end(), l)) ++facts[l].voxels;
  std::vector<std::int32_t> labels;
  for (const auto& [label, f] : facts) labels.push_back(label);
  const std::vector<Mesh> regions = label_region_surfaces(m, labels);
  for (size_t r = 0; r < labels.size(); ++r) {
    const std::int32_t label = labels[r];
    RegionFacts& f = facts[label];
    f.check = check_surface(regions[r]);
    if (regions[r].tris.size() < 20000) {
      // The compact copy matches the direct one.
      const SurfaceCheck direct = check_surface(region_surface(m, label));
      EXPECT_EQ(direct.faces, f.check.faces);
      EXPECT_EQ(direct.euler_characteristic, f.check.euler_characteristic);
      EXPECT_DOUBLE_EQ(direct.enclosed_volume, f.check.enclosed_volume);
    }
    EXPECT_TRUE(f.check.closed_manifold())
        << "label " << label << ": " << f.check.boundary_edges << " boundary edges, "
        << f.check.nonmanifold_edges << " non-manifold edges, " << f.check.nonmanifold_vertices
        << " non-manifold vertices";
    EXPECT_TRUE(f.check.oriented()) << "label " << label;
    EXPECT_EQ(f.check.degenerate_faces, 0) << "label " << label;
    const double expected = static_cast<double>(f.voxels) * voxel;
    EXPECT_NEAR(f.check.enclosed_volume, expected, volume_tolerance * expected)
        << "label " << label << " (" << f.voxels << " voxels)";
  }
  // Interior interfaces cancel: the regions' volumes add up to the volume inside the surface
  // between the labels and the background.
  Mesh outer;
  outer.points = m.points;
  double sum = 0.0;
  for (const auto& [label, f] : facts) sum += f.check.enclosed_volume;
  for (size_t t = 0; t < m.tris.size(); ++t)
    if (m.tris.other_material[t] == -1) outer.tris.cells.push_back(m.tris.cells[t]);
  EXPECT_NEAR(sum, check_surface(outer).enclosed_volume, 1e-9 * (1.0 + std::abs(sum)));
  if (check_intersections) {
    const SelfIntersection si = find_self_intersections(m);
    EXPECT_EQ(si.pairs, 0u) << "first pair " << (si.examples.empty() ? -1 : si.examples[0].first)
                            << " " << (si.examples.empty() ? -1 : si.examples[0].second);
    EXPECT_EQ(si.degenerate_faces, 0u);
  }
  return facts;
}

TEST(ContourLabels, SingleVoxelIsAnOctahedronLikeClosedSurface) {
  const Volume v = label_volume(3, 3, 3, [](int i, int j, int k) {
    return i == 1 && j == 1 && k == 1 ? 5 : 0;
  });
  const LabelContour c = contour_labels(v);
  ASSERT_EQ(c.labels, std::vector<std::int32_t>{5});
  const auto f = check_contour(v, c, 1.0);
  EXPECT_EQ(f.at(5).check.euler_characteristic, 2);
  EXPECT_EQ(f.at(5).check.components, 1);
  // 8 cells around the voxel, each with one component: 8 cell vertices at the mass points of
  // their 3 crossings, 6 edge midpoints; 3 triangles per cell.
  EXPECT_EQ(c.cone_cells, 8);
  EXPECT_EQ(c.tet_cells, 0);
  EXPECT_EQ(c.mesh.points.size(), 14u);
  EXPECT_EQ(c.mesh.tris.size(), 8u * 3u);
  ASSERT_EQ(c.cells.size(), 8u);
  for (const auto& cell : c.cells) {
    EXPECT_FALSE(cell.tets);
    ASSERT_EQ(cell.vertex_count, 1);
    EXPECT_EQ(c.vertex_kind[static_cast<size_t>(cell.first_vertex)], LabelContour::kCellVertex);
    // The vertex lies inside its cell: padded cell (i, j, k) spans [i, i + 1] (likewise j, k).
    const Vec3 p = c.padded_index[static_cast<size_t>(cell.first_vertex)];
    const std::int64_t i = cell.cell % 4, j = cell.cell / 4 % 4, k = cell.cell / 16;
    EXPECT_GT(p.x(), i);
    EXPECT_LT(p.x(), i + 1);
    EXPECT_GT(p.y(), j);
    EXPECT_LT(p.y(), j + 1);
    EXPECT_GT(p.z(), k);
    EXPECT_LT(p.z(), k + 1);
  }
  EXPECT_EQ(std::count(c.vertex_kind.begin(), c.vertex_kind.end(), LabelContour::kEdgeVertex), 6);
  // Each cell cuts the voxel's corner octant (1/8) down to 3 tetrahedra of volume 1/144.
  EXPECT_NEAR(f.at(5).check.enclosed_volume, 8.0 * 3.0 / 144.0, 1e-12);
}

TEST(ContourLabels, NestedSpheresThreeLabels) {
  const int n = 34;
  const double ctr = (n - 1) / 2.0;
  const Volume v = label_volume(n, n, n, [&](int i, int j, int k) {
    const double r = std::sqrt((i - ctr) * (i - ctr) + (j - ctr) * (j - ctr) + (k - ctr) * (k - ctr));
    return r < 7 ? 2 : (r < 14 ? 1 : 0);
  }, Vec3(0.5, 0.7, 1.1));
  const LabelContour c = contour_labels(v);
  const auto f = check_contour(v, c, 0.03);
  // The inner ball is a sphere; the shell around it has two boundary spheres.
  EXPECT_EQ(f.at(2).check.euler_characteristic, 2);
  EXPECT_EQ(f.at(2).check.components, 1);
  EXPECT_EQ(f.at(1).check.euler_characteristic, 4);
  EXPECT_EQ(f.at(1).check.components, 2);
  // The 1-2 interface is used by both regions: its triangles are those of label 2's surface.
  std::int64_t between = 0;
  for (size_t t = 0; t < c.mesh.tris.size(); ++t)
    between += c.mesh.tris.material[t] == 1 && c.mesh.tris.other_material[t] == 2;
  EXPECT_EQ(between, f.at(2).check.faces);
  EXPECT_EQ(f.at(1).check.faces, static_cast<std::int64_t>(c.mesh.tris.size()));
}

TEST(ContourLabels, BoxVolumeIsExact) {
  // A 4 x 5 x 6 box of voxels: flat sides on the voxel boundaries; each cell along an edge of the
  // box keeps 1/8 of its 1/4 voxel share (a chamfer through the mass point), each corner cell
  // 1/48 of its 1/8.
  const Volume v = label_volume(8, 9, 10, [](int i, int j, int k) {
    return i >= 2 && i < 6 && j >= 2 && j < 7 && k >= 2 && k < 8 ? 1 : 0;
  }, Vec3(1.0, 1.0, 1.0));
  const LabelContour c = contour_labels(v);
  const auto f = check_contour(v, c, 0.2);
  const double expected = 4.0 * 5.0 * 6.0 - 0.125 * 4.0 * (3 + 4 + 5) - 8.0 * 5.0 / 48.0;
  EXPECT_NEAR(f.at(1).check.enclosed_volume, expected, 1e-9);
  EXPECT_EQ(f.at(1).check.euler_characteristic, 2);
}

TEST(ContourLabels, TwoTouchingBoxes) {
  const Volume v = label_volume(12, 8, 8, [](int i, int j, int k) {
    if (j < 2 || j > 5 || k < 2 || k > 5) return 0;
    if (i >= 2 && i <= 5) return 3;
    if (i >= 6 && i <= 9) return 7;
    return 0;
  });
  const LabelContour c = contour_labels(v);
  const auto f = check_contour(v, c, 0.1);
  EXPECT_EQ(f.at(3).check.euler_characteristic, 2);
  EXPECT_EQ(f.at(7).check.euler_characteristic, 2);
  EXPECT_EQ(c.tet_cells, 0);
}

TEST(ContourLabels, CheckerboardOfEightLabelsMeetingAtOnePoint) {
  // 2x2x2 blocks of 3 voxels, eight different labels around the centre point.
  const Volume v = label_volume(8, 8, 8, [](int i, int j, int k) {
    if (i == 0 || j == 0 || k == 0 || i == 7 || j == 7 || k == 7) return 0;
    return 1 + (i >= 4) + 2 * (j >= 4) + 4 * (k >= 4);
  });
  const LabelContour c = contour_labels(v);
  const auto f = check_contour(v, c, 0.2);
  for (std::int32_t l = 1; l <= 8; ++l) EXPECT_EQ(f.at(l).check.euler_characteristic, 2) << l;
}

TEST(ContourLabels, PinchedCellIsSplitIntoTets) {
  // Two voxels of label 1 touching at one point, (1,1,1) and (2,2,2); the other six voxels of the
  // 2x2x2 block are label 2 below z = 2 and label 3 above. The cell around the point has one
  // graph component bordering both voxels of label 1: a single vertex would pinch label 1.
  const Volume v = label_volume(4, 4, 4, [](int i, int j, int k) {
    if (i < 1 || j < 1 || k < 1 || i > 2 || j > 2 || k > 2) return 0;
    if ((i == 1 && j == 1 && k == 1) || (i == 2 && j == 2 && k == 2)) return 1;
    return k == 1 ? 2 : 3;
  });
  const LabelContour c = contour_labels(v);
  EXPECT_EQ(c.tet_cells, 1);
  const auto f = check_contour(v, c, 1.0);
  // Label 1 is two separate pieces, each a sphere.
  EXPECT_EQ(f.at(1).check.components, 2);
  EXPECT_EQ(f.at(1).check.euler_characteristic, 4);
  EXPECT_EQ(f.at(2).check.euler_characteristic, 2);
  EXPECT_EQ(f.at(3).check.euler_characteristic, 2);
  size_t tet_cells = 0;
  for (const auto& cell : c.cells) {
    if (!cell.tets) continue;
    ++tet_cells;
    // The cell around the point (2, 2, 2) of the padded grid; its corners: two of label 1, three
    // of 2 and three of 3, so the centre takes the lower of the two most frequent, 2.
    EXPECT_EQ(cell.cell, 2 + 5 * (2 + 5 * 2));
    EXPECT_EQ(cell.centre_label, 2);
  }
  EXPECT_EQ(tet_cells, 1u);
  ASSERT_EQ(c.padded_dims, (Index3{6, 6, 6}));
  EXPECT_EQ(c.padded_labels[2 + 6 * (2 + 6 * 2)], 1);
  EXPECT_EQ(c.padded_labels[3 + 6 * (3 + 6 * 3)], 1);
  EXPECT_EQ(c.padded_labels[3 + 6 * (2 + 6 * 2)], 2);
  EXPECT_EQ(c.padded_labels[0], 0);
}

TEST(ContourLabels, TwoLabelCheckerboardPinches) {
  // Two labels alternating voxel by voxel (with background around): each voxel touches its
  // equals only at edges and corners, the worst case for a one-vertex-per-cell surface.
  const Volume v = label_volume(6, 6, 6, [](int i, int j, int k) {
    if (i == 0 || j == 0 || k == 0 || i == 5 || j == 5 || k == 5) return 0;
    return 1 + (i + j + k) % 2;
  });
  const LabelContour c = contour_labels(v);
  // The voxels of a label touch only at edges and points, so each region is many small
  // separate pieces whose volumes are far from the voxel counts: only topology is checked.
  const auto f = check_contour(v, c, 1.0);
  EXPECT_EQ(f.size(), 2u);
}

TEST(ContourLabels, RandomLabelVolumes) {
  std::int64_t tets = 0, cones = 0;
  for (unsigned seed = 1; seed <= 30; ++seed) {
    std::mt19937 rng(seed);
    const int labels = 2 + static_cast<int>(seed % 5);
    std::uniform_int_distribution<int> pick(0, labels - 1);
    Volume v = label_volume(7, 6, 5, [&](int, int, int) { return pick(rng); },
                            Vec3(1.0, 0.8, 1.3));
    // Every other seed on a mirrored grid: the triangles must be reversed to stay outward.
    if (seed % 2) v.geometry.direction.col(0) *= -1.0;
    const LabelContour c = contour_labels(v);
    SCOPED_TRACE("seed " + std::to_string(seed));
    check_contour(v, c, 1.0);
    tets += c.tet_cells;
    cones += c.cone_cells;
  }
  EXPECT_GT(tets, 0);  // the random volumes do reach the pinch configurations
  std::cout << "random volumes: " << cones << " cone cells, " << tets << " tet cells\n";
}

TEST(ContourLabels, SelectedLabelsAndErrors) {
  const Volume v = label_volume(6, 6, 6, [](int i, int, int) { return i < 2 ? 4 : (i < 4 ? 9 : 11); });
  LabelContourOptions o;
  o.labels = {9};
  const LabelContour c = contour_labels(v, o);
  EXPECT_EQ(c.labels, std::vector<std::int32_t>{9});
  for (size_t t = 0; t < c.mesh.tris.size(); ++t) {
    EXPECT_EQ(c.mesh.tris.material[t], 9);
    EXPECT_EQ(c.mesh.tris.other_material[t], -1);
  }
  o.labels = {9, 12};
  try {
    contour_labels(v, o);
    FAIL() << "no error for a missing label";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("label 12 is not in the image"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("4 9 11"), std::string::npos) << e.what();
  }
  EXPECT_EQ(label_ranges({1, 2, 3, 5, 7, 8, 10}), "1-3 5 7 8 10");
  const Volume negative = label_volume(3, 3, 3, [](int i, int, int) { return i - 1; });
  EXPECT_THROW(contour_labels(negative), InputError);
}

}  // namespace
}  // namespace octomesh

namespace octomesh {
namespace {

// The sub-volume [lo, lo + n) of a label volume.
Volume crop(const Volume& v, const Index3& lo, const Index3& n) {
  Volume c;
  c.geometry = v.geometry;
  c.geometry.dims = n;
  c.geometry.origin = v.geometry.to_physical(Vec3(lo[0], lo[1], lo[2]));
  c.labels.resize(static_cast<size_t>(n[0] * n[1] * n[2]));
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i)
        c.labels[static_cast<size_t>(c.geometry.flat_index(i, j, k))] =
            v.labels[static_cast<size_t>(v.geometry.flat_index(lo[0] + i, lo[1] + j, lo[2] + k))];
  return c;
}

Volume read_labels(const std::string& name) {
  VolumeReadOptions o;
  o.labels = true;
  return read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/" + name, o);
}

TEST(ContourLabelsRealData, AalAtlasEveryRegionClosedManifold) {
  const Volume v = read_labels("aal.nii.gz");
  const auto t0 = std::chrono::steady_clock::now();
  const LabelContour c = contour_labels(v);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(c.labels.size(), 116u);
  EXPECT_EQ(c.labels.front(), 1);
  EXPECT_EQ(c.labels.back(), 116);
  // Volumes: within 2.5 % of the voxel volume for every region, 0.5 % on average.
  const auto t1 = std::chrono::steady_clock::now();
  const auto facts = check_contour(v, c, 0.025, false);
  const double check_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  ASSERT_EQ(facts.size(), 116u);
  double mean = 0.0;
  for (const auto& [label, f] : facts) {
    const double expected = static_cast<double>(f.voxels) * v.geometry.spacing.prod();
    mean += std::abs(f.check.enclosed_volume - expected) / expected / 116.0;
  }
  EXPECT_LT(mean, 0.005);
  std::cout << "AAL: " << c.labels.size() << " labels, " << c.mesh.points.size() << " points, "
            << c.mesh.tris.size() << " triangles, " << c.cone_cells << " cone cells, "
            << c.tet_cells << " tet cells, contour " << seconds << " s, checks " << check_seconds
            << " s, mean volume error " << mean << "\n";
  // The exact self-intersection test on the whole atlas takes minutes (octomesh surface --labels
  // runs it); here on a 48^3 block through the middle that holds 30-odd labels.
  const Volume block = crop(v, {66, 84, 66}, {48, 48, 48});
  const LabelContour cb = contour_labels(block);
  EXPECT_GT(cb.labels.size(), 20u);
  const auto block_facts = check_contour(block, cb, 1.0, true);
  EXPECT_EQ(block_facts.size(), cb.labels.size());
  std::cout << "AAL block: " << cb.labels.size() << " labels, " << cb.mesh.tris.size()
            << " triangles, " << cb.tet_cells << " tet cells\n";
}

TEST(ContourLabelsRealData, BrainMaskFromCh2betAtIso60) {
  // ch2bet >= 60 as a one-label image: one closed surface whose volume is the voxel count's.
  const Volume brain = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  Volume v;
  v.geometry = brain.geometry;
  v.labels.resize(brain.values.size());
  for (size_t i = 0; i < brain.values.size(); ++i) v.labels[i] = brain.values[i] >= 60.0f ? 1 : 0;
  const LabelContour c = contour_labels(v);
  const auto facts = check_contour(v, c, 0.01, false);
  ASSERT_EQ(facts.size(), 1u);
  EXPECT_TRUE(facts.at(1).check.closed_manifold());
  std::cout << "ch2bet >= 60: " << c.mesh.tris.size() << " triangles, " << c.tet_cells
            << " tet cells, genus " << facts.at(1).check.genus << ", components "
            << facts.at(1).check.components << "\n";
}

}  // namespace
}  // namespace octomesh
