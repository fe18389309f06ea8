// Round trips of a mesh built from real data: the voxels of Colin27's brain (ch2bet >= 60,
// mricron-data), as hexes and tets with materials from intensity bands and the boundary quads.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "mesh/mesh.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_utils.h"

namespace octomesh {
namespace {

namespace fs = std::filesystem;

struct Image {
  int nx = 0, ny = 0, nz = 0;
  std::vector<std::uint8_t> voxels;
  std::uint8_t at(int i, int j, int k) const {
    return voxels[static_cast<size_t>(i) +
                  static_cast<size_t>(nx) * (j + static_cast<size_t>(ny) * k)];
  }
};

/// Reads a gzipped NIfTI-1 image of uint8 voxels (ch2bet is one) through `gzip -dc`.
Image read_uint8_nifti_gz(const std::string& path) {
  Image image;
  std::FILE* pipe = popen(("gzip -dc '" + path + "'").c_str(), "r");
  if (pipe == nullptr) {
    ADD_FAILURE() << "cannot run gzip on " << path;
    return image;
  }
  std::string data;
  char buffer[1 << 16];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) data.append(buffer, n);
  pclose(pipe);
  if (data.size() < 352) {
    ADD_FAILURE() << path << ": " << data.size() << " bytes, not a NIfTI-1 file";
    return image;
  }
  std::int16_t dim[8];
  std::int16_t datatype;
  float vox_offset;
  std::memcpy(dim, data.data() + 40, sizeof(dim));
  std::memcpy(&datatype, data.data() + 70, sizeof(datatype));
  std::memcpy(&vox_offset, data.data() + 108, sizeof(vox_offset));
  const size_t count = static_cast<size_t>(dim[1]) * dim[2] * dim[3];
  const size_t offset = static_cast<size_t>(vox_offset);
  if (datatype != 2 || data.size() < offset + count) {
    ADD_FAILURE() << path << ": expected uint8 voxels (datatype 2), got datatype " << datatype;
    return image;
  }
  image.nx = dim[1];
  image.ny = dim[2];
  image.nz = dim[3];
  image.voxels.assign(data.begin() + static_cast<std::ptrdiff_t>(offset),
                      data.begin() + static_cast<std::ptrdiff_t>(offset + count));
  return image;
}

/// Voxel mesh of the voxels >= `iso`, taking every `step`-th voxel: a hex per inside voxel with
/// material 1 + value / 64, except the voxels of material 2, split in 6 tets; a quad for every
/// face between an inside and an outside voxel, with the inside voxel's material + 10.
Mesh voxel_mesh(const Image& image, int step, int iso) {
  const int nx = image.nx / step, ny = image.ny / step, nz = image.nz / step;
  auto value = [&](int i, int j, int k) -> int {
    if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) return 0;
    return image.at(i * step, j * step, k * step);
  };
  auto corner = [&](int i, int j, int k) { return i + (nx + 1) * (j + (ny + 1) * k); };
  Mesh m;
  for (int k = 0; k <= nz; ++k) {
    for (int j = 0; j <= ny; ++j) {
      for (int i = 0; i <= nx; ++i) m.points.emplace_back(i * step, j * step, k * step * 1.0);
    }
  }
  // The 6 faces of a voxel: the neighbour offset and the corners, counter-clockwise seen from
  // outside.
  const int faces[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
  const int face_corners[6][4] = {{0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4},
                                  {3, 7, 6, 2}, {0, 3, 2, 1}, {4, 5, 6, 7}};
  const int kuhn[6][4] = {{0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6},
                          {0, 7, 4, 6}, {0, 4, 5, 6}, {0, 5, 1, 6}};
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const int v = value(i, j, k);
        if (v < iso) continue;
        const std::int32_t c[8] = {corner(i, j, k),
                                   corner(i + 1, j, k),
                                   corner(i + 1, j + 1, k),
                                   corner(i, j + 1, k),
                                   corner(i, j, k + 1),
                                   corner(i + 1, j, k + 1),
                                   corner(i + 1, j + 1, k + 1),
                                   corner(i, j + 1, k + 1)};
        const std::int32_t material = 1 + v / 64;
        if (material == 2) {
          for (const auto& t : kuhn) m.tets.add({c[t[0]], c[t[1]], c[t[2]], c[t[3]]}, material);
        } else {
          m.hexes.add({c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]}, material);
        }
        for (int f = 0; f < 6; ++f) {
          if (value(i + faces[f][0], j + faces[f][1], k + faces[f][2]) >= iso) continue;
          const auto& q = face_corners[f];
          m.quads.add({c[q[0]], c[q[1]], c[q[2]], c[q[3]]}, material + 10);
        }
      }
    }
  }
  return remove_unused_points(m);
}

template <int N>
void expect_same_block(const CellBlock<N>& want, const CellBlock<N>& got, bool materials) {
  ASSERT_EQ(want.size(), got.size());
  size_t wrong_cells = 0;
  size_t wrong_materials = 0;
  for (size_t i = 0; i < want.size(); ++i) {
    wrong_cells += want.cells[i] != got.cells[i];
    wrong_materials += (materials ? want.material_of(i) : 0) != got.material_of(i);
  }
  EXPECT_EQ(wrong_cells, 0u);
  EXPECT_EQ(wrong_materials, 0u);
}

void expect_same(const Mesh& want, const Mesh& got, bool materials) {
  ASSERT_EQ(want.points.size(), got.points.size());
  size_t wrong_points = 0;
  for (size_t i = 0; i < want.points.size(); ++i) wrong_points += want.points[i] != got.points[i];
  EXPECT_EQ(wrong_points, 0u);
  expect_same_block(want.tris, got.tris, materials);
  expect_same_block(want.quads, got.quads, materials);
  expect_same_block(want.tets, got.tets, materials);
  expect_same_block(want.hexes, got.hexes, materials);
}

class Colin27 : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const Image image = read_uint8_nifti_gz(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
    mesh_ = new Mesh(voxel_mesh(image, 3, 60));
  }
  static void TearDownTestSuite() { delete mesh_; }
  static std::string path(const std::string& name) {
    const fs::path dir = fs::path(OCTOMESH_TEST_TMP) / "mesh_colin27";
    fs::create_directories(dir);
    return (dir / name).string();
  }
  static Mesh* mesh_;
};

Mesh* Colin27::mesh_ = nullptr;

TEST_F(Colin27, TheVoxelMeshIsClosedAndLargeEnough) {
  const Mesh& m = *mesh_;
  // ch2bet's brain at 3 mm: tens of thousands of cells in 2 or more materials.
  EXPECT_GT(m.hexes.size() + m.tets.size() / 6, 20000u);
  EXPECT_GT(m.tets.size(), 0u);
  EXPECT_GE(mesh_materials(m).size(), 4u);
  // The boundary quads close up: every edge is used by an even number of quads, each direction
  // as often as the other (consistent outward orientation).
  std::map<std::pair<std::int32_t, std::int32_t>, int> directed;
  for (const auto& q : m.quads.cells) {
    for (int e = 0; e < 4; ++e) ++directed[{q[e], q[(e + 1) % 4]}];
  }
  size_t unmatched = 0;
  for (const auto& [edge, count] : directed) {
    const auto back = directed.find({edge.second, edge.first});
    unmatched += back == directed.end() || back->second != count;
  }
  EXPECT_EQ(unmatched, 0u);
}

TEST_F(Colin27, VolumeFormatsRoundTripExactly) {
  for (const char* ext : {".vtu", ".msh", ".mesh", ".meshb", ".inp", ".exo"}) {
    SCOPED_TRACE(ext);
    const std::string p = path(std::string("brain") + ext);
    write_mesh(*mesh_, p);
    expect_same(*mesh_, read_mesh(p), true);
  }
}

TEST_F(Colin27, SurfaceFormatsRoundTripTheBoundary) {
  Mesh surface = *mesh_;
  surface.tets = {};
  surface.hexes = {};
  surface = remove_unused_points(surface);
  for (const auto& [ext, materials] : std::vector<std::pair<const char*, bool>>{
           {".vtp", true}, {".ply", true}, {".obj", true}, {".off", false}}) {
    SCOPED_TRACE(ext);
    const std::string p = path(std::string("brain") + ext);
    write_mesh(*mesh_, p);  // the volume cells are dropped, the quads written
    expect_same(surface, read_mesh(p), materials);
  }
  // STL: two triangles per quad; the corners (integers in mm, exact in float) merge back into
  // exactly the surface's points, in order of first appearance.
  const std::string p = path("brain.stl");
  write_mesh(*mesh_, p);
  const Mesh stl = read_mesh(p);
  ASSERT_EQ(stl.tris.size(), 2 * surface.quads.size());
  EXPECT_EQ(stl.points.size(), surface.points.size());
  size_t wrong = 0;
  for (size_t i = 0; i < surface.quads.size(); ++i) {
    const auto& q = surface.quads.cells[i];
    const auto& t0 = stl.tris.cells[2 * i];
    const auto& t1 = stl.tris.cells[2 * i + 1];
    const std::array<std::int32_t, 6> want = {q[0], q[1], q[2], q[0], q[2], q[3]};
    const std::array<std::int32_t, 6> got = {t0[0], t0[1], t0[2], t1[0], t1[1], t1[2]};
    for (int c = 0; c < 6; ++c) {
      wrong +=
          stl.points[static_cast<size_t>(got[c])] != surface.points[static_cast<size_t>(want[c])];
    }
  }
  EXPECT_EQ(wrong, 0u);
}

}  // namespace
}  // namespace octomesh
