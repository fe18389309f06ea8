// Meshes with known exact answers, shared by the test suites.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "mesh/mesh.h"

namespace octomesh::test_meshes {

// The Kuhn (Freudenthal) triangulation of an n^3 grid of unit cubes: each cube split into the 6
// tets around its diagonal from (i,j,k) to (i+1,j+1,k+1), all positively oriented.
inline Mesh kuhn_grid(int n) {
  Mesh m;
  const int v = n + 1;
  m.points.reserve(static_cast<size_t>(v) * v * v);
  for (int k = 0; k <= n; ++k) {
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i <= n; ++i) m.points.emplace_back(i, j, k);
    }
  }
  auto id = [v](int i, int j, int k) { return static_cast<std::int32_t>((k * v + j) * v + i); };
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  const bool odd[6] = {false, true, true, false, false, true};
  m.tets.cells.reserve(static_cast<size_t>(6) * n * n * n);
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        for (int p = 0; p < 6; ++p) {
          int c[3] = {i, j, k};
          std::int32_t t[4];
          t[0] = id(c[0], c[1], c[2]);
          for (int s = 0; s < 3; ++s) {
            ++c[perms[p][s]];
            t[s + 1] = id(c[0], c[1], c[2]);
          }
          if (odd[p]) std::swap(t[1], t[2]);
          m.tets.add({t[0], t[1], t[2], t[3]});
        }
      }
    }
  }
  return m;
}

// An n^3 grid of unit hexes with shared vertices.
inline Mesh hex_grid(int n) {
  Mesh m;
  const int v = n + 1;
  for (int k = 0; k <= n; ++k) {
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i <= n; ++i) m.points.emplace_back(i, j, k);
    }
  }
  auto id = [v](int i, int j, int k) { return static_cast<std::int32_t>((k * v + j) * v + i); };
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        m.hexes.add({id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k),
                     id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1),
                     id(i, j + 1, k + 1)});
      }
    }
  }
  return m;
}

// An icosphere (icosahedron subdivided `levels` times) of the given radius.
inline Mesh icosphere(int levels, double radius) {
  Mesh m;
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  const double v[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                           {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                           {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (const auto& p : v) m.points.push_back(Vec3(p[0], p[1], p[2]).normalized() * radius);
  std::vector<std::array<std::int32_t, 3>> faces = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      if (auto it = mid.find(key); it != mid.end()) return it->second;
      m.points.push_back((m.points[size_t(a)] + m.points[size_t(b)]).normalized() * radius);
      return mid[key] = static_cast<int>(m.points.size()) - 1;
    };
    std::vector<std::array<std::int32_t, 3>> next;
    for (const auto& f : faces) {
      const int ab = midpoint(f[0], f[1]), bc = midpoint(f[1], f[2]), ca = midpoint(f[2], f[0]);
      next.push_back({f[0], ab, ca});
      next.push_back({f[1], bc, ab});
      next.push_back({f[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    faces = std::move(next);
  }
  for (const auto& f : faces) m.tris.add(f);
  return m;
}

}  // namespace octomesh::test_meshes
