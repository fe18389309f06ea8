// hexmesh/hex_templates: the 3-refinement templates are valid hex meshes of the cube, and two
// cubes whose marks agree on their shared face (or edge) meet without a hanging node.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "hexmesh/hex_templates.h"
#include "quality/hex_improve.h"
#include "quality/validate.h"

namespace octomesh {
namespace {

// Adds the template of `marks` for the cube with minimum corner `at` (units of the cube side) to
// `mesh`, sharing points by position.
void add_cube(Mesh& mesh, std::map<std::array<int, 3>, std::int32_t>& ids, std::uint8_t marks,
              const std::array<int, 3>& at) {
  const HexTemplate& t = hex_template(marks);
  std::vector<std::int32_t> local;
  for (const auto& p : t.points) {
    const std::array<int, 3> q{p[0] + 6 * at[0], p[1] + 6 * at[1], p[2] + 6 * at[2]};
    auto [it, fresh] = ids.emplace(q, static_cast<std::int32_t>(mesh.points.size()));
    if (fresh) mesh.points.emplace_back(q[0], q[1], q[2]);
    local.push_back(it->second);
  }
  for (const auto& h : t.hexes) {
    std::array<std::int32_t, 8> c;
    for (int i = 0; i < 8; ++i) c[i] = local[static_cast<size_t>(h[i])];
    mesh.hexes.add(c);
  }
}

TEST(HexmeshTemplates, KindsCountsAndValidity) {
  std::map<HexTemplateKind, int> masks;
  for (int m = 0; m < 256; ++m) {
    const HexTemplate& t = hex_template(static_cast<std::uint8_t>(m));
    ++masks[t.kind];
    if (t.kind == HexTemplateKind::kInvalid) {
      EXPECT_TRUE(t.hexes.empty());
      continue;
    }
    const size_t expected[] = {1, 4, 11, 22, 27};
    EXPECT_EQ(t.hexes.size(), expected[static_cast<int>(t.kind)]) << m;
    Mesh mesh;
    std::map<std::array<int, 3>, std::int32_t> ids;
    add_cube(mesh, ids, static_cast<std::uint8_t>(m), {0, 0, 0});
    EXPECT_EQ(mesh.points.size(), t.points.size());
    double min_sj = 1;
    for (const auto& h : mesh.hexes.cells) {
      std::array<Vec3, 8> p;
      for (int i = 0; i < 8; ++i) p[i] = mesh.points[static_cast<size_t>(h[i])];
      min_sj = std::min(min_sj, hex_scaled_jacobian9(p));
    }
    EXPECT_GT(min_sj, 0.2) << m;
    const VolumeCheck vc = check_volume(mesh);
    EXPECT_TRUE(vc.valid()) << m;
    EXPECT_EQ(vc.hanging_nodes, 0) << m;
    EXPECT_NEAR(vc.total_volume, 216.0, 1e-9) << m;
    EXPECT_TRUE(vc.boundary.closed_manifold()) << m;
    EXPECT_EQ(vc.boundary.genus, 0) << m;
    // Each face of the cube is split as its marks say: 1, 3, 7 or 9 quads.
    int faces_expected = 0;
    static constexpr int kFaceCorners[6][4] = {{0, 2, 4, 6}, {1, 3, 5, 7}, {0, 1, 4, 5},
                                               {2, 3, 6, 7}, {0, 1, 2, 3}, {4, 5, 6, 7}};
    for (const auto& f : kFaceCorners) {
      int marked = 0;
      for (int c : f) marked += m >> c & 1;
      faces_expected += marked == 0 ? 1 : marked == 1 ? 3 : marked == 2 ? 7 : 9;
    }
    EXPECT_EQ(vc.boundary_faces, faces_expected) << m;
  }
  // 1 + 8 corners + 12 edges + 6 faces + 1 full; the remaining 228 have no template.
  EXPECT_EQ(masks[HexTemplateKind::kNone], 1);
  EXPECT_EQ(masks[HexTemplateKind::kCorner], 8);
  EXPECT_EQ(masks[HexTemplateKind::kEdge], 12);
  EXPECT_EQ(masks[HexTemplateKind::kFace], 6);
  EXPECT_EQ(masks[HexTemplateKind::kFull], 1);
  EXPECT_EQ(masks[HexTemplateKind::kInvalid], 228);
}

// Two cubes side by side along x (the first's corners 1, 3, 5, 7 are the second's 0, 2, 4, 6):
// every pair of templates that agree on the shared face gives a conforming pair.
TEST(HexmeshTemplates, NeighboursAgreeingOnTheirFaceConform) {
  int pairs = 0;
  for (int a = 0; a < 256; ++a) {
    if (hex_template(static_cast<std::uint8_t>(a)).kind == HexTemplateKind::kInvalid) continue;
    for (int b = 0; b < 256; ++b) {
      if (hex_template(static_cast<std::uint8_t>(b)).kind == HexTemplateKind::kInvalid) continue;
      bool agree = true;
      for (int c = 0; c < 8; c += 2)
        if ((a >> (c + 1) & 1) != (b >> c & 1)) agree = false;
      if (!agree) continue;
      Mesh mesh;
      std::map<std::array<int, 3>, std::int32_t> ids;
      add_cube(mesh, ids, static_cast<std::uint8_t>(a), {0, 0, 0});
      add_cube(mesh, ids, static_cast<std::uint8_t>(b), {1, 0, 0});
      const VolumeCheck vc = check_volume(mesh);
      ASSERT_TRUE(vc.valid()) << a << " " << b;
      ASSERT_EQ(vc.hanging_nodes, 0) << a << " " << b;
      EXPECT_NEAR(vc.total_volume, 432.0, 1e-9);
      ++pairs;
    }
  }
  EXPECT_GT(pairs, 100);
}

// Four cubes around an edge along z (corner numbering of each cube by its own axes): marks that
// agree on every shared face conform around the edge too.
TEST(HexmeshTemplates, FourCubesAroundAnEdgeConform) {
  // The 9 lattice vertices of the 3 x 3 x 2 block, z = 0 and 1: mark every subset of the four
  // vertices on the shared edge line and of one ring of the others, keep the combinations whose
  // four cubes all have templates.
  int blocks = 0;
  for (int bits = 0; bits < (1 << 18); bits += 7) {
    auto mark = [&](int x, int y, int z) { return bits >> (x + 3 * y + 9 * z) & 1; };
    std::uint8_t m[4];
    bool ok = true;
    for (int q = 0; q < 4; ++q) {
      const int qx = q & 1, qy = q >> 1;
      int mm = 0;
      for (int c = 0; c < 8; ++c)
        if (mark(qx + (c & 1), qy + (c >> 1 & 1), c >> 2 & 1)) mm |= 1 << c;
      m[q] = static_cast<std::uint8_t>(mm);
      if (hex_template(m[q]).kind == HexTemplateKind::kInvalid) ok = false;
    }
    if (!ok) continue;
    Mesh mesh;
    std::map<std::array<int, 3>, std::int32_t> ids;
    for (int q = 0; q < 4; ++q) add_cube(mesh, ids, m[q], {q & 1, q >> 1, 0});
    const VolumeCheck vc = check_volume(mesh);
    ASSERT_TRUE(vc.valid()) << bits;
    ASSERT_EQ(vc.hanging_nodes, 0) << bits;
    ++blocks;
  }
  EXPECT_GT(blocks, 50);
}

// The 2-D templates (the faces of the 3-D ones on z = 0): 1, 3, 7, 9 positive quads tiling the
// square, each edge split at the thirds next to its marked ends (so a face's split depends only
// on its own corners' marks), no template for two opposite corners or three.
TEST(HexmeshTemplates, QuadTemplatesTileTheSquareAndSplitEdgesByTheirMarks) {
  for (int m = 0; m < 16; ++m) {
    const QuadTemplate& t = quad_template(static_cast<std::uint8_t>(m));
    const int marks = __builtin_popcount(static_cast<unsigned>(m));
    const bool opposite = m == 0x9 || m == 0x6;
    if (marks == 3 || opposite) {
      EXPECT_EQ(t.kind, HexTemplateKind::kInvalid) << m;
      EXPECT_TRUE(t.quads.empty()) << m;
      continue;
    }
    const size_t expected = marks == 0 ? 1 : marks == 1 ? 3 : marks == 2 ? 7 : 9;
    ASSERT_EQ(t.quads.size(), expected) << m;
    int area2 = 0;  // twice the area, in ninths of the square
    std::map<std::pair<std::array<int, 2>, std::array<int, 2>>, int> edges;
    for (const auto& q : t.quads) {
      for (int c = 0; c < 4; ++c) {
        const auto& a = q[static_cast<size_t>(c)];
        const auto& b = q[static_cast<size_t>((c + 1) % 4)];
        const auto& z = q[static_cast<size_t>((c + 3) % 4)];
        // Every corner convex or flat-free: the corner's cross product is positive.
        EXPECT_GT((b[0] - a[0]) * (z[1] - a[1]) - (b[1] - a[1]) * (z[0] - a[0]), 0) << m;
        area2 += a[0] * b[1] - a[1] * b[0];
        ++edges[{a, b}];
      }
    }
    EXPECT_EQ(area2, 18) << m;
    // Interior edges are used once each way; the boundary edges cover the square's sides once.
    std::array<std::set<int>, 4> splits;  // per side (y = 0, x = 3, y = 3, x = 0): inner points
    for (const auto& [e, n] : edges) {
      EXPECT_EQ(n, 1) << m;
      const auto& [a, b] = e;
      int side = -1;
      if (a[1] == 0 && b[1] == 0) side = 0;
      if (a[0] == 3 && b[0] == 3) side = 1;
      if (a[1] == 3 && b[1] == 3) side = 2;
      if (a[0] == 0 && b[0] == 0) side = 3;
      if (side < 0) {
        EXPECT_EQ(edges.count({b, a}), 1u) << m;
        continue;
      }
      for (const auto* p : {&a, &b}) {
        const int at = side % 2 == 0 ? (*p)[0] : (*p)[1];
        if (at != 0 && at != 3) splits[static_cast<size_t>(side)].insert(at);
      }
    }
    // The corner bits at the low and the high end of each side.
    static constexpr int kSideEnds[4][2] = {{0, 1}, {1, 3}, {2, 3}, {0, 2}};
    for (int side = 0; side < 4; ++side) {
      std::set<int> want;
      if (m >> kSideEnds[side][0] & 1) want.insert(1);
      if (m >> kSideEnds[side][1] & 1) want.insert(2);
      EXPECT_EQ(splits[static_cast<size_t>(side)], want) << m << " side " << side;
    }
  }
}

}  // namespace
}  // namespace octomesh
