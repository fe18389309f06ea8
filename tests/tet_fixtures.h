// Inputs shared by the tet mesher's library and CLI tests: a small hashed image whose adaptive
// surface intersects itself among voxel leaves (so its tets keep inverted ones).
#pragma once

#include <cstdint>
#include <vector>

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

}  // namespace octomesh::tet_fixtures
