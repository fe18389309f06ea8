// repair_by_kernels: an interior vertex pushed out of its star's kernel comes back into it; two
// interior vertices whose stars have no kernel each are replaced by one fan point; boundary
// vertices never move; a region whose boundary no point sees is left alone and counted.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "quality/predicates.h"
#include "quality/validate.h"
#include "tetmesh/kernel_repair.h"

namespace octomesh {
namespace {

using Tet = std::array<std::int32_t, 4>;
using Tri = std::array<std::int32_t, 3>;

std::int64_t non_positive(const std::vector<Vec3>& p, const std::vector<Tet>& tets) {
  std::int64_t n = 0;
  for (const Tet& t : tets) n += orient3d(p[t[0]], p[t[1]], p[t[2]], p[t[3]]) > 0 ? 0 : 1;
  return n;
}

// The boundary faces (once in the tets) as sorted triples, for comparison.
std::vector<Tri> boundary_keys(const std::vector<Tet>& tets) {
  std::vector<Tri> all;
  for (const Tet& t : tets)
    for (const auto& f : kTetFaces) {
      Tri k{t[f[0]], t[f[1]], t[f[2]]};
      std::sort(k.begin(), k.end());
      all.push_back(k);
    }
  std::sort(all.begin(), all.end());
  std::vector<Tri> once;
  for (size_t i = 0; i < all.size();) {
    size_t j = i;
    while (j < all.size() && all[j] == all[i]) ++j;
    if (j - i == 1) once.push_back(all[i]);
    i = j;
  }
  return once;
}

// An octahedron (6 boundary vertices, ids 0..5) fanned from interior vertex 6: 8 tets.
void octahedron(std::vector<Vec3>* p, std::vector<Tet>* tets) {
  *p = {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1), Vec3(0, 0, -1),
        Vec3(0, 0, 0)};
  tets->clear();
  for (int sx : {0, 1})
    for (int sy : {2, 3})
      for (int sz : {4, 5}) {
        Tet t{sx, sy, sz, 6};
        if (orient3d((*p)[t[0]], (*p)[t[1]], (*p)[t[2]], (*p)[t[3]]) < 0) std::swap(t[0], t[1]);
        tets->push_back(t);
      }
}

TEST(KernelRepair, AVertexOutsideItsKernelIsMovedBackAndTheBoundaryKept) {
  std::vector<Vec3> p;
  std::vector<Tet> tets;
  octahedron(&p, &tets);
  const std::vector<Tri> boundary = boundary_keys(tets);
  p[6] = Vec3(0.9, 0.8, 0.1);  // outside the face (0, 2, 4)'s plane: some tets inverted
  ASSERT_GT(non_positive(p, tets), 0);
  const std::vector<Vec3> before = p;
  const KernelRepairStats s = repair_by_kernels(p, tets, 6);
  EXPECT_EQ(s.moved, 1);
  EXPECT_EQ(s.refanned, 0);
  EXPECT_EQ(s.removed, 0);
  EXPECT_EQ(s.left, 0);
  EXPECT_EQ(non_positive(p, tets), 0);
  EXPECT_EQ(tets.size(), 8u);
  for (int v = 0; v < 6; ++v) EXPECT_EQ(p[v], before[v]);
  // The kernel of a convex octahedron is the octahedron: the centre found is well inside.
  EXPECT_LT(std::abs(p[6].x()) + std::abs(p[6].y()) + std::abs(p[6].z()), 0.9);
  EXPECT_TRUE(boundary_keys(tets) == boundary);
}

TEST(KernelRepair, TwoVerticesWithoutKernelsAreReplacedByOneFanPoint) {
  // The octahedron split into two stars: interior vertices 6 and 7 near (-0.5, 0, 0) and
  // (0.5, 0, 0), tets (face, nearer vertex) for the faces of each half and the 4 tets around
  // the edge 6-7. Then 6 and 7 are pushed far out on opposite sides (past the faces' planes), so
  // that neither has a kernel with the other where it is (7's ring faces leave 6 a cone beyond
  // x = -1.2, outside the octahedron, and the other way round).
  std::vector<Vec3> p = {Vec3(1, 0, 0),  Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0),
                         Vec3(0, 0, 1),  Vec3(0, 0, -1), Vec3(-0.3, 0, 0), Vec3(0.3, 0, 0)};
  std::vector<Tet> tets;
  auto add = [&](Tet t) {
    if (orient3d(p[t[0]], p[t[1]], p[t[2]], p[t[3]]) < 0) std::swap(t[0], t[1]);
    tets.push_back(t);
  };
  for (int sy : {2, 3})
    for (int sz : {4, 5}) {
      add({1, sy, sz, 6});
      add({0, sy, sz, 7});
    }
  // Around the edge 6-7: the ring 2, 4, 3, 5.
  const int ring[4] = {2, 4, 3, 5};
  for (int i = 0; i < 4; ++i) add({6, 7, ring[i], ring[(i + 1) % 4]});
  ASSERT_EQ(non_positive(p, tets), 0);
  const std::vector<Tri> boundary = boundary_keys(tets);
  p[6] = Vec3(1.2, 0.0, 0.0);
  p[7] = Vec3(-1.2, 0.0, 0.0);
  ASSERT_GT(non_positive(p, tets), 0);
  const KernelRepairStats s = repair_by_kernels(p, tets, 6);
  EXPECT_EQ(s.left, 0);
  EXPECT_EQ(non_positive(p, tets), 0);
  EXPECT_EQ(s.refanned, 1);
  EXPECT_EQ(s.removed, 1);
  EXPECT_EQ(p.size(), 7u);
  EXPECT_EQ(tets.size(), 8u);  // the octahedron fanned from one point
  EXPECT_TRUE(boundary_keys(tets) == boundary);
}

TEST(KernelRepair, ARegionThatNoPointSeesIsLeftAndCounted) {
  std::vector<Vec3> p;
  std::vector<Tet> tets;
  octahedron(&p, &tets);
  // Pull boundary vertex 4 (the top) down through the bottom: the octahedron's top half folds
  // over its bottom half, no point sees every face and the boundary intersects itself (so the
  // advancing front refuses it too).
  p[4] = Vec3(0, 0, -2);
  const std::int64_t bad = non_positive(p, tets);
  ASSERT_GT(bad, 0);
  const std::vector<Vec3> before = p;
  const KernelRepairStats s = repair_by_kernels(p, tets, 6);
  EXPECT_EQ(s.left, non_positive(p, tets));
  EXPECT_GT(s.left, 0);
  for (int v = 0; v < 6; ++v) EXPECT_EQ(p[v], before[v]);
}

TEST(KernelRepair, KernelCentreOfACubeIsInsideAndOfAFlatFaceIsNone) {
  // The 12 triangles of the unit cube, counter-clockwise seen from inside.
  std::vector<Vec3> p;
  for (int c = 0; c < 8; ++c) p.push_back(Vec3(c & 1, c >> 1 & 1, c >> 2 & 1));
  std::vector<Tri> faces;
  for (const auto& q : kHexFaces) {
    // kHexFaces are outward for the hex numbering 0,1,2,3 / 4,5,6,7 counter-clockwise: map them.
    const int hex_to_cube[8] = {0, 1, 3, 2, 4, 5, 7, 6};
    const int a = hex_to_cube[q[0]], b = hex_to_cube[q[1]], c = hex_to_cube[q[2]],
              d = hex_to_cube[q[3]];
    faces.push_back({a, c, b});
    faces.push_back({a, d, c});
  }
  Vec3 at(9, 9, 9);
  ASSERT_TRUE(kernel_centre(p, faces, &at));
  for (int a = 0; a < 3; ++a) {
    EXPECT_GT(at[a], 0.25);
    EXPECT_LT(at[a], 0.75);
  }
  std::vector<Tri> flat = faces;
  flat.push_back({0, 1, 1});
  Vec3 none(9, 9, 9);
  EXPECT_FALSE(kernel_centre(p, flat, &none));
  EXPECT_EQ(none, Vec3(9, 9, 9));
}

}  // namespace
}  // namespace octomesh
