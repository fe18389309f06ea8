// Label images shared by the label tests (tests/tetmesh_labels.cpp, tests/contour_labels.cpp,
// tests/hexmesh_labels.cpp, tests/cli_tet_labels.cpp, tests/cli_labels_surface.cpp): a label
// volume from a function of the sample, and the "two halves" image of the CLI tests (written as
// NRRD in the CLI suites, which define OCTOMESH_BINARY).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "volumes/volume.h"
#ifdef OCTOMESH_BINARY  // the CLI suites
#include "tests/cli_support.h"
#endif

namespace octomesh::testing {

/// A label volume of nx x ny x nz samples, label(i, j, k) at sample (i, j, k).
inline Volume label_volume(int nx, int ny, int nz,
                           const std::function<std::int32_t(int, int, int)>& label,
                           const Vec3& spacing = Vec3::Ones(), const Vec3& origin = Vec3::Zero()) {
  Volume v;
  v.geometry.dims = {nx, ny, nz};
  v.geometry.spacing = spacing;
  v.geometry.origin = origin;
  v.labels.resize(static_cast<size_t>(nx) * static_cast<size_t>(ny) * static_cast<size_t>(nz));
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        v.labels[static_cast<size_t>(v.geometry.flat_index(i, j, k))] = label(i, j, k);
  return v;
}

/// 10^3 voxels (flat index i + 10 (j + 10 k)): label 2 in x < 5, label 6 in x >= 5, inside a
/// background border; a box of label 9 (2 x 3 x 3 voxels, i 2-3, j 3-5, k 3-5) inside label 2.
inline std::vector<std::uint8_t> two_halves_labels() {
  std::vector<std::uint8_t> v(1000, 0);
  for (int k = 1; k < 9; ++k)
    for (int j = 1; j < 9; ++j)
      for (int i = 1; i < 9; ++i) {
        std::uint8_t l = i < 5 ? 2 : 6;
        if (i >= 2 && i <= 3 && j >= 3 && j <= 5 && k >= 3 && k <= 5) l = 9;
        v[static_cast<size_t>(i + 10 * (j + 10 * k))] = l;
      }
  return v;
}

#ifdef OCTOMESH_BINARY
/// two_halves_labels() as a uint8 NRRD of 1.5 x 1.5 x 2 mm voxels.
inline void write_two_halves(const std::string& path) {
  write_nrrd<std::uint8_t>(path, "uint8", {10, 10, 10}, two_halves_labels(),
                           "spacings: 1.5 1.5 2\n");
}
#endif

}  // namespace octomesh::testing
