// Inputs and checks shared by the tet mesher's library and CLI tests: a small hashed image whose
// adaptive surface intersects itself among voxel leaves (so its tets keep inverted ones), blocks
// of an image, and the check that a tet mesh is conforming and bounded by exactly its surface.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "mesh/mesh.h"
#include "quality/validate.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/volume.h"

namespace octomesh::tet_fixtures {

/// n^3 samples (x fastest) of the values 0, 50 and 100 picked by the lowbias32 integer hash of
/// seed * n^3 + the flat index, inside a border of 0. With n = 12 and seed 4, at iso 50, the
/// adaptive surface of tet_surface_options (error_tol 16) has self-intersecting face pairs among
/// voxel leaves (which no leaf split removes) and the tets next to them stay inverted
/// (tests/tetmesh_adaptive.cpp).
inline std::vector<float> hashed_values(int n, int seed) {
  auto hash = [](std::uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
  };
  std::vector<float> v;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const bool border = i == 0 || j == 0 || k == 0 || i == n - 1 || j == n - 1 || k == n - 1;
        const auto h = hash(static_cast<std::uint32_t>(((seed * n + k) * n + j) * n + i));
        v.push_back(border ? 0.0f : static_cast<float>(h % 3) * 50.0f);
      }
  return v;
}

/// The box [lo, lo + n) of a volume, placed where it was (no padding: a solid cut by the box is
/// closed by the surface's border rule).
inline Volume crop(const Volume& v, const Index3& lo, const Index3& n) {
  Volume out;
  out.geometry = v.geometry;
  out.geometry.dims = n;
  out.geometry.origin = v.geometry.to_physical(
      Vec3(static_cast<double>(lo[0]), static_cast<double>(lo[1]), static_cast<double>(lo[2])));
  out.values.resize(static_cast<size_t>(n[0] * n[1] * n[2]));
  size_t at = 0;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i)
        out.values[at++] = v.at(lo[0] + i, lo[1] + j, lo[2] + k);
  return out;
}

/// Oriented triangle as its rotation starting at the smallest id.
inline std::array<std::int32_t, 3> canonical(std::array<std::int32_t, 3> t) {
  while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
  return t;
}

inline std::vector<std::array<std::int32_t, 3>> sorted_tris(const Mesh& m) {
  std::vector<std::array<std::int32_t, 3>> out;
  for (const auto& t : m.tris.cells) out.push_back(canonical(t));
  std::sort(out.begin(), out.end());
  return out;
}

/// Everything tetrahedralize promises about `tets` built with `stats` against the surface that
/// bounds them: the exact inverted count equal to stats' (at most `max_inverted`; 0: the mesh
/// valid), conforming with no overshared face, hanging node or open boundary edge, the first
/// points the surface's bit for bit, the boundary triangles the surface's with their orientation
/// and the tets' volume the enclosed one. `closed` false (tetrahedralize left gaps: unresolved
/// cavities): only that the surface's triangles are among the boundary's, the gaps being the only
/// extra boundary and removing less than 0.1 % of the volume.
inline VolumeCheck expect_bounded_by(const Mesh& surface, const Mesh& tets, const TetStats& stats,
                                     std::int64_t max_inverted = 0, bool closed = true) {
  const VolumeCheck check = check_volume(tets);
  EXPECT_EQ(check.inverted, stats.non_positive_tets);
  EXPECT_LE(check.inverted, max_inverted);
  if (max_inverted == 0 && closed) {
    EXPECT_TRUE(check.valid());
  }
  EXPECT_TRUE(check.conforming());
  EXPECT_EQ(check.overshared_faces, 0);
  EXPECT_EQ(check.hanging_nodes, 0);
  EXPECT_EQ(check.boundary.boundary_edges, 0);
  if (closed) {
    EXPECT_EQ(check.boundary.nonmanifold_edges, 0);
    EXPECT_TRUE(check.boundary.oriented());
  }
  EXPECT_EQ(stats.boundary_points, static_cast<std::int64_t>(surface.points.size()));
  bool same_points = tets.points.size() >= surface.points.size();
  for (size_t v = 0; same_points && v < surface.points.size(); ++v)
    same_points = tets.points[v] == surface.points[v];
  EXPECT_TRUE(same_points);
  const Mesh boundary = boundary_surface(tets);
  const auto tris_b = sorted_tris(boundary), tris_s = sorted_tris(surface);
  EXPECT_TRUE(std::includes(tris_b.begin(), tris_b.end(), tris_s.begin(), tris_s.end()));
  const SurfaceCheck s = check_surface(surface);
  if (closed) {
    EXPECT_EQ(stats.unresolved_cavities, 0);
    EXPECT_EQ(boundary.tris.size(), surface.tris.size());
    EXPECT_TRUE(tris_b == tris_s);
    EXPECT_NEAR(check.total_volume, s.enclosed_volume, 1e-9 * std::abs(s.enclosed_volume));
  } else {
    EXPECT_EQ(boundary.tris.size() > surface.tris.size(), stats.unresolved_cavities > 0);
    EXPECT_LT(check.total_volume, s.enclosed_volume * (1.0 + 1e-9));
    EXPECT_GT(check.total_volume, s.enclosed_volume * (1.0 - 1e-3));
  }
  return check;
}

}  // namespace octomesh::tet_fixtures
