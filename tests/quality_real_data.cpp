// Validators on real data: the voxel meshes of the Colin27 brain mask (ch2bet.nii.gz >= 60, from
// mricron-data). Every voxel inside becomes a hexahedron (1 mm) and, on the 2 mm subsampled mask,
// 6 Kuhn tetrahedra. The expected counts (boundary faces, non-manifold edges where two voxels
// touch along an edge only, Euler characteristic of the voxel surface) are computed here directly
// from the mask, independently of the validators.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "quality/validate.h"

namespace octomesh {
namespace {

struct Mask {
  int nx = 0, ny = 0, nz = 0;
  std::vector<std::uint8_t> in;  // x fastest
  bool at(int i, int j, int k) const {
    if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) return false;
    return in[(static_cast<size_t>(k) * ny + j) * nx + i] != 0;
  }
};

// Reads a gzip-compressed uint8 NIfTI-1 file through the gzip tool and thresholds it. Only the
// header fields this test needs (dim, datatype, vox_offset) are read.
Mask read_mask(const std::string& path, int threshold) {
  Mask m;
  const std::string command = "gzip -dc '" + path + "'";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return m;
  std::vector<unsigned char> bytes;
  unsigned char chunk[1 << 16];
  size_t got = 0;
  while ((got = std::fread(chunk, 1, sizeof(chunk), pipe.get())) > 0) {
    bytes.insert(bytes.end(), chunk, chunk + got);
  }
  if (bytes.size() < 352) return m;
  std::int16_t dim[8], datatype = 0;
  float vox_offset = 0;
  std::memcpy(dim, &bytes[40], sizeof(dim));
  std::memcpy(&datatype, &bytes[70], sizeof(datatype));
  std::memcpy(&vox_offset, &bytes[108], sizeof(vox_offset));
  if (datatype != 2) return m;  // uint8 expected for ch2bet
  m.nx = dim[1];
  m.ny = dim[2];
  m.nz = dim[3];
  const size_t n = static_cast<size_t>(m.nx) * m.ny * m.nz;
  const auto offset = static_cast<size_t>(vox_offset);
  if (bytes.size() < offset + n) return Mask{};
  m.in.resize(n);
  for (size_t v = 0; v < n; ++v) m.in[v] = bytes[offset + v] >= threshold ? 1 : 0;
  return m;
}

Mask subsample(const Mask& m, int step) {
  Mask s;
  s.nx = (m.nx + step - 1) / step;
  s.ny = (m.ny + step - 1) / step;
  s.nz = (m.nz + step - 1) / step;
  s.in.resize(static_cast<size_t>(s.nx) * s.ny * s.nz);
  for (int k = 0; k < s.nz; ++k) {
    for (int j = 0; j < s.ny; ++j) {
      for (int i = 0; i < s.nx; ++i) {
        s.in[(static_cast<size_t>(k) * s.ny + j) * s.nx + i] = m.at(i * step, j * step, k * step);
      }
    }
  }
  return s;
}

// Counts of the voxel surface computed from the mask alone.
struct Expected {
  std::int64_t voxels = 0, faces = 0, nonmanifold_edges = 0, surface_edges = 0,
               surface_vertices = 0;
};

Expected count_surface(const Mask& m) {
  Expected e;
  for (int k = -1; k <= m.nz; ++k) {
    for (int j = -1; j <= m.ny; ++j) {
      for (int i = -1; i <= m.nx; ++i) {
        const bool c = m.at(i, j, k);
        if (i >= 0 && j >= 0 && k >= 0 && c) ++e.voxels;
        // Faces between (i,j,k) and its +x, +y, +z neighbours.
        e.faces += (c != m.at(i + 1, j, k)) + (c != m.at(i, j + 1, k)) + (c != m.at(i, j, k + 1));
        // Grid edges along x, y, z with the 4 voxels around them: (i,j,k) is the one with the
        // smallest indices; an edge is on the surface if the 4 are mixed, non-manifold if exactly
        // two diagonal ones are inside.
        for (int axis = 0; axis < 3; ++axis) {
          bool v[4];
          if (axis == 0) {
            v[0] = m.at(i, j, k), v[1] = m.at(i, j + 1, k), v[2] = m.at(i, j + 1, k + 1),
            v[3] = m.at(i, j, k + 1);
          } else if (axis == 1) {
            v[0] = m.at(i, j, k), v[1] = m.at(i + 1, j, k), v[2] = m.at(i + 1, j, k + 1),
            v[3] = m.at(i, j, k + 1);
          } else {
            v[0] = m.at(i, j, k), v[1] = m.at(i + 1, j, k), v[2] = m.at(i + 1, j + 1, k),
            v[3] = m.at(i, j + 1, k);
          }
          const int inside = v[0] + v[1] + v[2] + v[3];
          if (inside == 0 || inside == 4) continue;
          ++e.surface_edges;
          if (inside == 2 && v[0] == v[2]) ++e.nonmanifold_edges;
        }
        // The grid vertex at the far corner of (i,j,k): on the surface if its 8 voxels are mixed.
        int inside = 0;
        for (int d = 0; d < 8; ++d) inside += m.at(i + (d & 1), j + ((d >> 1) & 1), k + (d >> 2));
        if (inside > 0 && inside < 8) ++e.surface_vertices;
      }
    }
  }
  return e;
}

// Hexes (or 6 Kuhn tets each) for the voxels of the mask, with shared grid vertices; voxel size
// `h` mm.
Mesh voxel_mesh(const Mask& m, double h, bool tets) {
  Mesh mesh;
  const int vx = m.nx + 1, vy = m.ny + 1, vz = m.nz + 1;
  std::vector<std::int32_t> id(static_cast<size_t>(vx) * vy * vz, -1);
  auto vertex = [&](int i, int j, int k) {
    std::int32_t& slot = id[(static_cast<size_t>(k) * vy + j) * vx + i];
    if (slot < 0) {
      slot = static_cast<std::int32_t>(mesh.points.size());
      mesh.points.emplace_back(i * h, j * h, k * h);
    }
    return slot;
  };
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  const bool odd[6] = {false, true, true, false, false, true};
  for (int k = 0; k < m.nz; ++k) {
    for (int j = 0; j < m.ny; ++j) {
      for (int i = 0; i < m.nx; ++i) {
        if (!m.at(i, j, k)) continue;
        if (!tets) {
          mesh.hexes.add({vertex(i, j, k), vertex(i + 1, j, k), vertex(i + 1, j + 1, k),
                          vertex(i, j + 1, k), vertex(i, j, k + 1), vertex(i + 1, j, k + 1),
                          vertex(i + 1, j + 1, k + 1), vertex(i, j + 1, k + 1)});
          continue;
        }
        for (int p = 0; p < 6; ++p) {
          int c[3] = {i, j, k};
          std::int32_t t[4] = {vertex(i, j, k), 0, 0, 0};
          for (int s = 0; s < 3; ++s) {
            ++c[perms[p][s]];
            t[s + 1] = vertex(c[0], c[1], c[2]);
          }
          if (odd[p]) std::swap(t[1], t[2]);
          mesh.tets.add({t[0], t[1], t[2], t[3]});
        }
      }
    }
  }
  return mesh;
}

const Mask& brain_mask() {
  static const Mask mask = read_mask(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz", 60);
  return mask;
}

TEST(QualityRealData, Ch2betVoxelHexMesh) {
  const Mask& mask = brain_mask();
  ASSERT_EQ(mask.nx, 181);
  ASSERT_EQ(mask.ny, 217);
  ASSERT_EQ(mask.nz, 181);
  const Expected e = count_surface(mask);
  ASSERT_GT(e.voxels, 100000);
  const Mesh mesh = voxel_mesh(mask, 1.0, false);
  const VolumeCheck v = check_volume(mesh);
  std::printf(
      "ch2bet >= 60: %lld hexes, %lld boundary quads, %lld non-manifold edges, %lld "
      "non-manifold vertices, %lld components\n",
      static_cast<long long>(v.hexes), static_cast<long long>(v.boundary_faces),
      static_cast<long long>(v.boundary.nonmanifold_edges),
      static_cast<long long>(v.boundary.nonmanifold_vertices),
      static_cast<long long>(v.boundary.components));
  EXPECT_EQ(v.hexes, e.voxels);
  EXPECT_EQ(v.inverted, 0);
  EXPECT_EQ(v.overshared_faces, 0);
  EXPECT_EQ(v.misoriented_faces, 0);
  EXPECT_EQ(v.hanging_nodes, 0);
  EXPECT_EQ(v.boundary_faces, e.faces);
  EXPECT_EQ(v.interior_faces, (6 * e.voxels - e.faces) / 2);
  EXPECT_EQ(v.boundary.boundary_edges, 0);
  EXPECT_EQ(v.boundary.misoriented_edges, 0);
  EXPECT_EQ(v.boundary.nonmanifold_edges, e.nonmanifold_edges);
  EXPECT_EQ(v.boundary.edges, e.surface_edges);
  EXPECT_EQ(v.boundary.vertices, e.surface_vertices);
  EXPECT_EQ(v.boundary.euler_characteristic, e.surface_vertices - e.surface_edges + e.faces);
  EXPECT_NEAR(v.total_volume, static_cast<double>(e.voxels), 1e-6);
  EXPECT_NEAR(v.boundary.enclosed_volume, static_cast<double>(e.voxels), 1e-6);
  EXPECT_NEAR(v.boundary.area, static_cast<double>(e.faces), 1e-6);
  EXPECT_EQ(v.conforming(), true);
  EXPECT_EQ(v.valid(), e.nonmanifold_edges == 0);
}

TEST(QualityRealData, Ch2betKuhnTetMeshAt2mm) {
  const Mask mask = subsample(brain_mask(), 2);
  ASSERT_EQ(mask.nx, 91);
  const Expected e = count_surface(mask);
  const Mesh mesh = voxel_mesh(mask, 2.0, true);
  const VolumeCheck v = check_volume(mesh);
  EXPECT_EQ(v.tets, 6 * e.voxels);
  EXPECT_EQ(v.inverted, 0);
  EXPECT_EQ(v.hanging_nodes, 0);
  EXPECT_EQ(v.overshared_faces, 0);
  EXPECT_EQ(v.misoriented_faces, 0);
  EXPECT_EQ(v.boundary_faces, 2 * e.faces);
  EXPECT_EQ(v.interior_faces, (24 * e.voxels - 2 * e.faces) / 2);
  // Each boundary square adds one diagonal edge; the grid edges are those of the hex surface.
  EXPECT_EQ(v.boundary.edges, e.surface_edges + e.faces);
  EXPECT_EQ(v.boundary.nonmanifold_edges, e.nonmanifold_edges);
  EXPECT_EQ(v.boundary.euler_characteristic, e.surface_vertices - e.surface_edges + e.faces);
  EXPECT_NEAR(v.total_volume, 8.0 * static_cast<double>(e.voxels), 1e-9 * v.total_volume);
  EXPECT_NEAR(v.boundary.enclosed_volume, 8.0 * static_cast<double>(e.voxels), 1e-5);
}

}  // namespace
}  // namespace octomesh
