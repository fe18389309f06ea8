// Round trips through every mesh writer and reader, and the failure modes of the dispatch.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "common/errors.h"
#include "mesh/mesh.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_utils.h"
#include "mesh/obj_io.h"
#include "mesh/off_io.h"
#include "mesh/ply_io.h"
#include "mesh/stl_io.h"
#include "mesh/vtk_xml_io.h"
#include "tests/test_meshes.h"

namespace octomesh {
namespace {

namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) {
  const fs::path dir = fs::path(OCTOMESH_TEST_TMP) / "mesh_formats";
  fs::create_directories(dir);
  return (dir / name).string();
}

/// Coordinates that need all 17 digits (thirds, tenths) so that any rounding shows.
Vec3 odd_point(double x, double y, double z) {
  return Vec3(x / 3.0 + 0.1, y * 0.7 - 1.0 / 7.0, z * 1e-3 + 1e5 / 3.0);
}

/// 2 tets (materials 7 and 3) + 1 hex (material 3), and 2 tris (materials 5 and 0) + 2 quads
/// (materials -2 and 5) on the hex's faces; point tags and other_material on the tris.
Mesh mixed_mesh() {
  Mesh m;
  const int corners[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                             {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  for (const auto& c : corners) m.points.push_back(odd_point(c[0], c[1], c[2]));
  m.points.push_back(odd_point(0.5, 0.5, 2.0));   // 8: apex above the top face
  m.points.push_back(odd_point(0.5, 0.5, -1.0));  // 9: apex below the bottom face
  m.hexes.add({0, 1, 2, 3, 4, 5, 6, 7}, 3);
  m.tets.add({4, 5, 7, 8}, 7);
  m.tets.add({0, 3, 1, 9}, 3);
  m.tris.add({0, 1, 5}, 5);
  m.tris.add({0, 5, 4}, 0);
  m.tris.other_material = {3, -1};
  m.quads.add({1, 2, 6, 5}, -2);
  m.quads.add({3, 7, 6, 2}, 5);
  m.point_tags = {1, 0, 2, 3, 4, 5, 6, 7, 0, 1};
  return m;
}

/// A closed-ish surface of 2 tris and 3 quads with materials 1, 2, 4, on coordinates exactly
/// representable as float (so STL keeps them).
Mesh surface_mesh() {
  Mesh m;
  const double c[8][3] = {{0, 0, 0},      {1.5, 0, 0},   {1.5, 2.25, 0}, {0, 2.25, 0},
                          {0, 0, -0.125}, {1.5, 0, 0.5}, {1.5, 2.25, 3}, {0.75, 1, 8}};
  for (const auto& p : c) m.points.emplace_back(p[0], p[1], p[2]);
  m.tris.add({0, 1, 2}, 1);
  m.tris.add({0, 2, 3}, 2);
  m.quads.add({0, 4, 5, 1}, 4);
  m.quads.add({1, 5, 6, 2}, 1);
  m.quads.add({2, 6, 7, 3}, 2);
  return m;
}

/// `mesh` with only its tris and quads and the points they use (what surface formats keep).
Mesh surface_part(const Mesh& mesh) {
  Mesh s = mesh;
  s.tets = {};
  s.hexes = {};
  return remove_unused_points(s);
}

template <int N>
void expect_same_block(const CellBlock<N>& want, const CellBlock<N>& got, bool materials,
                       const char* name) {
  ASSERT_EQ(want.size(), got.size()) << name;
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(want.cells[i], got.cells[i]) << name << " " << i;
    EXPECT_EQ(materials ? want.material_of(i) : 0, got.material_of(i)) << name << " " << i;
  }
}

/// Exact comparison: counts per type, every coordinate bit for bit, connectivity, materials
/// (or material 0 everywhere for formats without materials).
void expect_same(const Mesh& want, const Mesh& got, bool materials = true) {
  ASSERT_EQ(want.points.size(), got.points.size());
  for (size_t i = 0; i < want.points.size(); ++i) {
    for (int k = 0; k < 3; ++k) EXPECT_EQ(want.points[i][k], got.points[i][k]) << i << "," << k;
  }
  expect_same_block(want.tris, got.tris, materials, "tri");
  expect_same_block(want.quads, got.quads, materials, "quad");
  expect_same_block(want.tets, got.tets, materials, "tet");
  expect_same_block(want.hexes, got.hexes, materials, "hex");
}

Mesh round_trip(const Mesh& mesh, const std::string& name) {
  const std::string path = tmp_path(name);
  fs::remove(path);
  write_mesh(mesh, path);
  EXPECT_TRUE(fs::is_regular_file(path));
  return read_mesh(path);
}

/// The message of the InputError `f` throws ("" and a test failure if it throws nothing else).
template <typename F>
std::string input_error(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return "";
}

// ---- volume formats: every cell type, materials, exact doubles ---------------------------

class VolumeFormat : public ::testing::TestWithParam<const char*> {};

TEST_P(VolumeFormat, RoundTripIsExact) {
  const Mesh mesh = mixed_mesh();
  const Mesh back = round_trip(mesh, std::string("mixed") + GetParam());
  expect_same(mesh, back);
  EXPECT_EQ(back.tets.size(), 2u);
  EXPECT_EQ(back.hexes.size(), 1u);
  EXPECT_EQ(back.tris.size(), 2u);
  EXPECT_EQ(back.quads.size(), 2u);
  EXPECT_EQ(mesh_materials(back), (std::vector<std::int32_t>{-2, 0, 3, 5, 7}));
}

INSTANTIATE_TEST_SUITE_P(Mesh, VolumeFormat,
                         ::testing::Values(".vtu", ".msh", ".mesh", ".meshb", ".inp", ".exo"),
                         [](const auto& p) { return std::string(p.param).substr(1); });

TEST(MeshFormats, VtuKeepsPointTagsAndOtherMaterial) {
  const Mesh mesh = mixed_mesh();
  const Mesh back = round_trip(mesh, "tags.vtu");
  EXPECT_EQ(back.point_tags, mesh.point_tags);
  EXPECT_EQ(back.tris.other_material, mesh.tris.other_material);
  // The quads had none: VTK's single array fills them with -1 (outside).
  EXPECT_EQ(back.quads.other_material, (std::vector<std::int32_t>{-1, -1}));
  EXPECT_TRUE(back.tets.other_material.empty());
}

// The streamed .vtu writer on a mesh of every cell type large enough for several batches of
// compressed blocks (the connectivity alone is 92 blocks of 32 KiB): VTK's reader gives every
// point bit for bit, every cell, material, other_material and tag back.
TEST(MeshFormats, VtuOfManyBlocksRoundTripsExactly) {
  Mesh m = test_meshes::kuhn_grid(25);
  const size_t nt = m.tets.size();
  for (size_t t = 0; t < nt; ++t) m.tets.material.push_back(static_cast<std::int32_t>(t % 7) - 3);
  for (Vec3& p : m.points) p = odd_point(p.x(), p.y(), p.z());
  const Mesh hexes = test_meshes::hex_grid(20);
  const auto base = static_cast<std::int32_t>(m.points.size());
  for (const Vec3& p : hexes.points) m.points.push_back(odd_point(p.x() + 30, p.y(), p.z()));
  for (size_t h = 0; h < hexes.hexes.size(); ++h) {
    auto c = hexes.hexes.cells[h];
    for (auto& v : c) v += base;
    m.hexes.add(c, static_cast<std::int32_t>(h % 5));
    m.quads.add({c[0], c[1], c[2], c[3]}, static_cast<std::int32_t>(h % 3));
  }
  for (size_t t = 0; t < 50000; ++t) {
    const auto& c = m.tets.cells[t];
    m.tris.add({c[0], c[1], c[2]}, static_cast<std::int32_t>(t % 11));
    m.tris.other_material.push_back(static_cast<std::int32_t>(t % 13) - 1);
  }
  m.point_tags.resize(m.points.size());
  for (size_t v = 0; v < m.points.size(); ++v) m.point_tags[v] = static_cast<std::uint32_t>(v % 8);
  ASSERT_GT(4 * nt * 8, size_t{64} * 32768);  // more than one batch of 64 blocks
  const Mesh back = round_trip(m, "many_blocks.vtu");
  ASSERT_EQ(back.points.size(), m.points.size());
  for (size_t v = 0; v < m.points.size(); ++v) ASSERT_EQ(back.points[v], m.points[v]) << v;
  EXPECT_EQ(back.point_tags, m.point_tags);
  EXPECT_EQ(back.tris.cells, m.tris.cells);
  EXPECT_EQ(back.tris.material, m.tris.material);
  EXPECT_EQ(back.tris.other_material, m.tris.other_material);
  EXPECT_EQ(back.quads.cells, m.quads.cells);
  EXPECT_EQ(back.quads.material, m.quads.material);
  EXPECT_EQ(back.quads.other_material, std::vector<std::int32_t>(m.quads.size(), -1));
  EXPECT_EQ(back.tets.cells, m.tets.cells);
  EXPECT_EQ(back.tets.material, m.tets.material);
  EXPECT_EQ(back.hexes.cells, m.hexes.cells);
  EXPECT_EQ(back.hexes.material, m.hexes.material);
}

TEST(MeshFormats, ExodusKeepsPointTags) {
  const Mesh mesh = mixed_mesh();
  EXPECT_EQ(round_trip(mesh, "tags.exo").point_tags, mesh.point_tags);
}

// ---- surface formats ---------------------------------------------------------------------

class SurfaceFormat : public ::testing::TestWithParam<std::pair<const char*, bool>> {};

TEST_P(SurfaceFormat, RoundTripIsExact) {
  const auto [ext, has_materials] = GetParam();
  const Mesh mesh = surface_mesh();
  expect_same(mesh, round_trip(mesh, std::string("surface") + ext), has_materials);
  // A mixed mesh: its surface cells are written, the volume cells dropped without a word, and
  // with them the 2 apexes that only tets use.
  const Mesh mixed = mixed_mesh();
  ASSERT_EQ(surface_part(mixed).points.size(), 8u);
  expect_same(surface_part(mixed), round_trip(mixed, std::string("mixed_surface") + ext),
              has_materials);
}

INSTANTIATE_TEST_SUITE_P(Mesh, SurfaceFormat,
                         ::testing::Values(std::make_pair(".vtp", true),
                                           std::make_pair(".ply", true),
                                           std::make_pair(".obj", true),
                                           std::make_pair(".off", false)),
                         [](const auto& p) { return std::string(p.param.first).substr(1); });

TEST(MeshFormats, StlSplitsQuadsAndMergesEqualCorners) {
  const Mesh mesh = surface_mesh();
  const Mesh back = round_trip(mesh, "surface.stl");
  // 2 tris + 3 quads -> 8 triangles; the 8 distinct corners merge back into 8 points, in order of
  // first appearance, which here is the original order.
  ASSERT_EQ(back.tris.size(), 8u);
  EXPECT_TRUE(back.quads.empty());
  ASSERT_EQ(back.points.size(), 8u);
  for (size_t i = 0; i < 8; ++i) EXPECT_EQ(back.points[i], mesh.points[i]) << i;
  std::vector<std::array<std::int32_t, 3>> want;
  for (const auto& t : mesh.tris.cells) want.push_back(t);
  for (const auto& q : mesh.quads.cells) {
    want.push_back({q[0], q[1], q[2]});
    want.push_back({q[0], q[2], q[3]});
  }
  EXPECT_EQ(back.tris.cells, want);
  EXPECT_EQ(mesh_materials(back), std::vector<std::int32_t>{0});
}

TEST(MeshFormats, StlRoundsToFloatAndReadsAscii) {
  // Coordinates that are not floats come back as their float roundings.
  Mesh mesh;
  mesh.points = {Vec3(0.1, 0.2, 0.3), Vec3(1.0 / 3.0, 0, 0), Vec3(0, -0.0, 2.0 / 3.0)};
  mesh.tris.add({0, 1, 2});
  const Mesh back = round_trip(mesh, "float.stl");
  ASSERT_EQ(back.points.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(back.points[i][k], static_cast<double>(static_cast<float>(mesh.points[i][k])));
    }
  }
  // ASCII STL, two facets sharing an edge, one corner written as -0 and 0: 4 points.
  const std::string path = tmp_path("ascii.stl");
  std::ofstream(path) << "solid two\n"
                         "facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n"
                         "  vertex 1 1 0\n endloop\nendfacet\n"
                         "facet normal 0 0 1\n outer loop\n  vertex -0 0 0\n  vertex 1 1 0\n"
                         "  vertex 0 1 0.5\n endloop\nendfacet\nendsolid two\n";
  const Mesh ascii = read_mesh(path);
  ASSERT_EQ(ascii.points.size(), 4u);
  ASSERT_EQ(ascii.tris.size(), 2u);
  EXPECT_EQ(ascii.tris.cells[0], (std::array<std::int32_t, 3>{0, 1, 2}));
  EXPECT_EQ(ascii.tris.cells[1], (std::array<std::int32_t, 3>{0, 2, 3}));
  EXPECT_EQ(ascii.points[3], Vec3(0, 1, 0.5));
}

TEST(MeshFormats, PlyReadsAsciiWithExtraProperties) {
  const std::string path = tmp_path("ascii.ply");
  std::ofstream(path) << "ply\nformat ascii 1.0\ncomment by hand\nelement vertex 5\n"
                         "property float x\nproperty float y\nproperty float z\n"
                         "property uchar red\nelement face 2\n"
                         "property list uchar int vertex_indices\nproperty int material\n"
                         "property float quality\nend_header\n"
                         "0 0 0 9\n1 0 0 9\n1 1 0 9\n0 1 0 9\n0.5 0.5 1.25 9\n"
                         "4 0 1 2 3 6 0.5\n3 0 1 4 -3 0.25\n";
  const Mesh m = read_mesh(path);
  ASSERT_EQ(m.points.size(), 5u);
  EXPECT_EQ(m.points[4], Vec3(0.5, 0.5, 1.25));
  ASSERT_EQ(m.quads.size(), 1u);
  ASSERT_EQ(m.tris.size(), 1u);
  EXPECT_EQ(m.quads.cells[0], (std::array<std::int32_t, 4>{0, 1, 2, 3}));
  EXPECT_EQ(m.tris.cells[0], (std::array<std::int32_t, 3>{0, 1, 4}));
  EXPECT_EQ(m.quads.material_of(0), 6);
  EXPECT_EQ(m.tris.material_of(0), -3);
}

TEST(MeshFormats, SurfaceFormatsRefuseVolumeOnlyMeshes) {
  Mesh volume = mixed_mesh();
  volume.tris = {};
  volume.quads = {};
  for (const char* ext : {".stl", ".ply", ".obj", ".off", ".vtp"}) {
    const std::string path = tmp_path(std::string("volume_only") + ext);
    fs::remove(path);
    const std::string message = input_error([&] { write_mesh(volume, path); });
    EXPECT_NE(message.find("holds surfaces only"), std::string::npos) << message;
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_FALSE(fs::exists(path)) << path;
  }
}

// write_mesh checks once and calls the unchecked surface writers; the format's own write_<x>
// (which checks itself) writes the same bytes, and both refuse bad arrays naming the file.
TEST(MeshFormats, WriteMeshAndTheSurfaceWritersAgree) {
  const Mesh mixed = mixed_mesh();
  const struct {
    const char* ext;
    void (*write)(const Mesh&, const std::string&);
  } writers[] = {{".stl", write_stl},
                 {".ply", write_ply},
                 {".obj", write_obj},
                 {".off", write_off},
                 {".vtp", write_vtp}};
  auto bytes = [](const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  Mesh bad = mixed;
  bad.points[3] = Vec3(0, std::nan(""), 0);
  for (const auto& w : writers) {
    const std::string by_dispatch = tmp_path(std::string("dispatch") + w.ext);
    const std::string direct = tmp_path(std::string("direct") + w.ext);
    write_mesh(mixed, by_dispatch);
    w.write(mixed, direct);
    EXPECT_EQ(bytes(by_dispatch), bytes(direct)) << w.ext;
    const std::string bad_path = tmp_path(std::string("bad_point") + w.ext);
    fs::remove(bad_path);
    const std::string m1 = input_error([&] { write_mesh(bad, bad_path); });
    EXPECT_NE(m1.find("'" + bad_path + "'"), std::string::npos) << m1;
    EXPECT_NE(m1.find("point 3 "), std::string::npos) << m1;
    EXPECT_FALSE(fs::exists(bad_path)) << bad_path;
    const std::string m2 = input_error([&] { w.write(bad, bad_path); });
    EXPECT_NE(m2.find("'" + bad_path + "'"), std::string::npos) << m2;
    EXPECT_NE(m2.find("point 3 "), std::string::npos) << m2;
  }
}

// ---- hand-written files of other tools -----------------------------------------------------

TEST(MeshFormats, ReadsGmsh22) {
  const std::string path = tmp_path("hand22.msh");
  std::ofstream(path) << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n"
                         "$PhysicalNames\n3\n2 5 \"skin\"\n3 2 \"bone\"\n3 9 \"material_0\"\n"
                         "$EndPhysicalNames\n"
                         "$Nodes\n9\n"
                         "10 0 0 0\n20 1 0 0\n30 1 1 0\n40 0 1 0\n"
                         "50 0 0 1\n60 1 0 1\n70 1 1 1\n80 0 1 1\n90 0.25 0.5 -0.75\n"
                         "$EndNodes\n"
                         "$Comments\nanything $Nodes here\n$EndComments\n"
                         "$Elements\n6\n"
                         "1 15 2 0 1 10\n"
                         "2 1 2 0 1 10 20\n"
                         "7 5 2 9 1 10 20 30 40 50 60 70 80\n"
                         "4 2 2 5 3 10 20 60\n"
                         "3 4 2 2 1 10 40 20 90\n"
                         "5 3 0 10 20 30 40\n"
                         "$EndElements\n";
  const Mesh m = read_mesh(path);
  ASSERT_EQ(m.points.size(), 9u);
  EXPECT_EQ(m.points[8], Vec3(0.25, 0.5, -0.75));
  ASSERT_EQ(m.tris.size(), 1u);
  ASSERT_EQ(m.quads.size(), 1u);
  ASSERT_EQ(m.tets.size(), 1u);
  ASSERT_EQ(m.hexes.size(), 1u);
  EXPECT_EQ(m.tris.cells[0], (std::array<std::int32_t, 3>{0, 1, 5}));
  EXPECT_EQ(m.tets.cells[0], (std::array<std::int32_t, 4>{0, 3, 1, 8}));
  EXPECT_EQ(m.hexes.cells[0], (std::array<std::int32_t, 8>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(m.quads.cells[0], (std::array<std::int32_t, 4>{0, 1, 2, 3}));
  EXPECT_EQ(m.tris.material_of(0), 5);   // physical 5, named "skin": the tag
  EXPECT_EQ(m.tets.material_of(0), 2);   // physical 2
  EXPECT_EQ(m.hexes.material_of(0), 0);  // physical 9 named material_0
  EXPECT_EQ(m.quads.material_of(0), 0);  // no tags
}

TEST(MeshFormats, ReadsGmsh41WithSeveralNodeBlocks) {
  // As Gmsh writes it: nodes classified on points, curves and the volume (parametric 0),
  // elements in blocks per entity, a curve element block to skip.
  const std::string path = tmp_path("hand41.msh");
  std::ofstream(path) << "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n"
                         "$Entities\n1 1 0 1\n"
                         "1 0 0 0 0\n"
                         "1 0 0 0 1 0 0 0 2 1 -2\n"
                         "1 0 0 0 1 1 1 1 4 0\n"
                         "$EndEntities\n"
                         "$Nodes\n3 5 1 7\n"
                         "0 1 0 1\n1\n0 0 0\n"
                         "1 1 0 1\n7\n1 0 0\n"
                         "3 1 0 3\n3\n4\n5\n0 1 0\n0 0 1\n0.5 0.5 0.5\n"
                         "$EndNodes\n"
                         "$Elements\n2 3 1 3\n"
                         "1 1 1 1\n1 1 7\n"
                         "3 1 4 2\n3 1 7 3 4\n2 7 3 1 5\n"
                         "$EndElements\n";
  const Mesh m = read_mesh(path);
  // Points in node tag order: tags 1, 3, 4, 5, 7.
  ASSERT_EQ(m.points.size(), 5u);
  EXPECT_EQ(m.points[1], Vec3(0, 1, 0));
  EXPECT_EQ(m.points[3], Vec3(0.5, 0.5, 0.5));
  EXPECT_EQ(m.points[4], Vec3(1, 0, 0));
  ASSERT_EQ(m.tets.size(), 2u);
  EXPECT_EQ(m.tets.cells[0], (std::array<std::int32_t, 4>{4, 1, 0, 3}));  // tag 2 first
  EXPECT_EQ(m.tets.cells[1], (std::array<std::int32_t, 4>{0, 4, 1, 2}));
  EXPECT_EQ(m.tets.material_of(0), 4);
  EXPECT_TRUE(m.tris.empty());
}

TEST(MeshFormats, ReadsMeditWithSkippedKeywords) {
  const std::string path = tmp_path("hand.mesh");
  std::ofstream(path) << "# comment\nMeshVersionFormatted 1\nDimension\n3\nVertices\n4\n"
                         "0 0 0 1\n1 0 0 1\n0 1 0 2\n0 0 1 0\n"
                         "Edges\n1\n1 2 5\nCorners\n2\n1 2\n"
                         "Triangles\n1\n1 2 3 4\nTetrahedra\n1\n1 2 3 4 11\nEnd\n";
  const Mesh m = read_mesh(path);
  ASSERT_EQ(m.points.size(), 4u);
  ASSERT_EQ(m.tris.size(), 1u);
  ASSERT_EQ(m.tets.size(), 1u);
  EXPECT_EQ(m.tets.cells[0], (std::array<std::int32_t, 4>{0, 1, 2, 3}));
  EXPECT_EQ(m.tets.material_of(0), 11);
  EXPECT_EQ(m.tris.material_of(0), 4);
}

TEST(MeshFormats, ReadsObjCornerForms) {
  const std::string path = tmp_path("hand.obj");
  std::ofstream(path) << "mtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                         "vt 0 0\nvn 0 0 1\nusemtl material_9\nf 1/1/1 2/1/1 3/1/1\n"
                         "usemtl skin\nf -4//1 -3//1 -2//1 -1//1\n";
  const Mesh m = read_mesh(path);
  ASSERT_EQ(m.tris.size(), 1u);
  ASSERT_EQ(m.quads.size(), 1u);
  EXPECT_EQ(m.tris.material_of(0), 9);
  EXPECT_EQ(m.quads.material_of(0), 0);
  EXPECT_EQ(m.quads.cells[0], (std::array<std::int32_t, 4>{0, 1, 2, 3}));
}

/// (cell, material) pairs of a block, sorted: the block up to the order of its cells.
template <int N>
std::vector<std::pair<std::array<std::int32_t, N>, std::int32_t>> sorted_cells(
    const CellBlock<N>& block) {
  std::vector<std::pair<std::array<std::int32_t, N>, std::int32_t>> out;
  for (size_t i = 0; i < block.size(); ++i) out.emplace_back(block.cells[i], block.material_of(i));
  std::sort(out.begin(), out.end());
  return out;
}

TEST(MeshFormats, GmshOpensOurMshAndWeReadWhatGmshWrites) {
  // Gmsh (Debian package gmsh, installed by scripts/setup.sh) reads our MSH 4.1 and saves it as
  // 4.1 and 2.2; reading those gives our mesh back: the same nodes (Gmsh keeps node tags and
  // writes 16 digits), the same cells and materials (Gmsh regroups the elements by entity).
  const Mesh mesh = mixed_mesh();
  const std::string ours = tmp_path("for_gmsh.msh");
  write_mesh(mesh, ours);
  for (const char* format : {"msh41", "msh22"}) {
    SCOPED_TRACE(format);
    const std::string theirs = tmp_path(std::string("from_gmsh_") + format + ".msh");
    const std::string log = tmp_path("gmsh.log");
    fs::remove(theirs);
    const std::string command =
        "gmsh '" + ours + "' -0 -format " + format + " -o '" + theirs + "' > '" + log + "' 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    std::ifstream in(log);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text.find("Error"), std::string::npos) << text;
    EXPECT_EQ(text.find("Warning"), std::string::npos) << text;
    const Mesh back = read_mesh(theirs);
    ASSERT_EQ(back.points.size(), mesh.points.size());
    for (size_t i = 0; i < mesh.points.size(); ++i) {
      EXPECT_LE((back.points[i] - mesh.points[i]).norm(), 1e-15 * mesh.points[i].norm()) << i;
    }
    EXPECT_EQ(sorted_cells(back.tris), sorted_cells(mesh.tris));
    EXPECT_EQ(sorted_cells(back.quads), sorted_cells(mesh.quads));
    EXPECT_EQ(sorted_cells(back.tets), sorted_cells(mesh.tets));
    EXPECT_EQ(sorted_cells(back.hexes), sorted_cells(mesh.hexes));
  }
}

/// How many elements `gmsh -check` reports with a negative volume in the .msh file `path`.
int gmsh_negative_volumes(const std::string& path) {
  const std::string log = tmp_path("gmsh_check.log");
  const std::string command = "gmsh '" + path + "' -check > '" + log + "' 2>&1";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream in(log);
  int count = 0;
  for (std::string line; std::getline(in, line);) {
    count += line.find("has negative volume") != std::string::npos;
  }
  return count;
}

TEST(MeshFormats, GmshSeesOurPositiveCellsAsPositive) {
  // VTK order = Gmsh order: Gmsh finds no negative volume in our positive tets and hex, and
  // exactly the two cells we turn inside out.
  Mesh mesh = mixed_mesh();
  const std::string path = tmp_path("orientation.msh");
  write_mesh(mesh, path);
  EXPECT_EQ(gmsh_negative_volumes(path), 0);
  std::swap(mesh.tets.cells[0][1], mesh.tets.cells[0][2]);
  auto& h = mesh.hexes.cells[0];
  std::swap(h[1], h[3]);
  std::swap(h[5], h[7]);
  write_mesh(mesh, path);
  EXPECT_EQ(gmsh_negative_volumes(path), 2);
}

// ---- failures ----------------------------------------------------------------------------

TEST(MeshFormats, TruncatedFilesNameTheFile) {
  const Mesh mixed = mixed_mesh();
  const Mesh surface = surface_mesh();
  for (const char* ext :
       {".msh", ".mesh", ".meshb", ".vtu", ".exo", ".stl", ".ply", ".off", ".vtp"}) {
    const bool is_surface = std::string(ext) == ".stl" || std::string(ext) == ".ply" ||
                            std::string(ext) == ".off" || std::string(ext) == ".vtp";
    const std::string path = tmp_path(std::string("truncated") + ext);
    write_mesh(is_surface ? surface : mixed, path);
    fs::resize_file(path, fs::file_size(path) * 6 / 10);
    const std::string message = input_error([&] { read_mesh(path); });
    EXPECT_NE(message.find(path), std::string::npos) << ext << ": " << message;
  }
}

TEST(MeshFormats, TruncatedTextFilesGiveTheLine) {
  const Mesh mixed = mixed_mesh();
  // Cut inside a cell's node list: the reader names the line where the data stops.
  struct Case {
    const char* ext;
    const char* marker;  // the cut falls 4 characters after this text
  };
  for (const Case& c : {Case{".inp", "TYPE=C3D8\n"}, Case{".obj", "\nf "}, Case{".msh", " 5 1\n"},
                        Case{".mesh", "Hexahedra\n1\n"}}) {
    const std::string path = tmp_path(std::string("cut") + c.ext);
    write_mesh(c.ext == std::string(".obj") ? surface_mesh() : mixed, path);
    std::ifstream in(path);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = text.find(c.marker);
    ASSERT_NE(at, std::string::npos) << c.ext;
    fs::resize_file(path, at + std::string(c.marker).size() + 4);
    const std::string message = input_error([&] { read_mesh(path); });
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(" line "), std::string::npos) << message;
  }
}

TEST(MeshFormats, UnknownExtensionListsTheKnownOnes) {
  const Mesh mesh = mixed_mesh();
  const std::string path = tmp_path("mesh.xyz");
  for (const std::string& message :
       {input_error([&] { write_mesh(mesh, path); }), input_error([&] { read_mesh(path); })}) {
    EXPECT_NE(message.find(".xyz"), std::string::npos) << message;
    for (const std::string& ext : mesh_extensions()) {
      EXPECT_NE(message.find(ext), std::string::npos) << ext << " in " << message;
    }
  }
  EXPECT_EQ(mesh_extensions().size(), 11u);
  EXPECT_FALSE(fs::exists(path));
}

TEST(MeshFormats, MissingFolderIsAnInputErrorAndLeavesNoFile) {
  const Mesh mesh = mixed_mesh();
  const std::string dir = tmp_path("no_such_folder");
  fs::remove_all(dir);
  for (const std::string& ext : mesh_extensions()) {
    const std::string path = dir + "/out" + ext;
    const std::string message = input_error([&] { write_mesh(mesh, path); });
    EXPECT_NE(message.find("no_such_folder"), std::string::npos) << message;
    EXPECT_FALSE(fs::exists(dir));
  }
}

TEST(MeshFormats, FailedWriteLeavesNoPartialFile) {
  const std::string dir = tmp_path("partial");
  fs::remove_all(dir);
  fs::create_directories(dir);
  Mesh bad = mixed_mesh();
  bad.tets.cells[1][2] = 99;  // out of range
  for (const std::string& ext : mesh_extensions()) {
    const std::string message = input_error([&] { write_mesh(bad, dir + "/bad" + ext); });
    EXPECT_NE(message.find("99"), std::string::npos) << message;
  }
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(MeshFormats, MissingAndCorruptInputs) {
  for (const std::string& ext : mesh_extensions()) {
    const std::string missing = tmp_path("missing" + ext);
    fs::remove(missing);
    EXPECT_NE(input_error([&] { read_mesh(missing); }).find(missing), std::string::npos) << ext;
    const std::string garbage = tmp_path("garbage" + ext);
    std::ofstream(garbage) << "this is not a mesh\n1 2 3\n";
    EXPECT_NE(input_error([&] { read_mesh(garbage); }).find(garbage), std::string::npos) << ext;
  }
}

TEST(MeshFormats, ReadIndexOutOfRangeIsAnInputError) {
  const std::string path = tmp_path("bad_index.off");
  std::ofstream(path) << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n";
  const std::string message = input_error([&] { read_mesh(path); });
  EXPECT_NE(message.find("line 6"), std::string::npos) << message;
  EXPECT_NE(message.find("vertex 3"), std::string::npos) << message;
}

TEST(MeshFormats, NonFiniteCoordinatesAreAnInputError) {
  const std::string off = tmp_path("nan_point.off");
  std::ofstream(off) << "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n";
  const std::string off_message = input_error([&] { read_mesh(off); });
  EXPECT_NE(off_message.find("'" + off + "'"), std::string::npos) << off_message;
  EXPECT_NE(off_message.find("point 1 "), std::string::npos) << off_message;
  const std::string obj = tmp_path("huge_point.obj");
  std::ofstream(obj) << "v 0 0 0\nv 1 0 0\nv 0 1e999 0\nf 1 2 3\n";
  const std::string obj_message = input_error([&] { read_mesh(obj); });
  EXPECT_NE(obj_message.find("'" + obj + "'"), std::string::npos) << obj_message;
  EXPECT_NE(obj_message.find("point 2 "), std::string::npos) << obj_message;
  EXPECT_NE(obj_message.find("finite"), std::string::npos) << obj_message;
}

// ---- a larger mesh: exact at scale ---------------------------------------------------------

/// An n^3 grid of hexes whose material is the octant, the first layer split into 6 tets each,
/// boundary quads on z = 0.
Mesh grid_mesh(int n) {
  Mesh m;
  auto id = [n](int i, int j, int k) { return i + (n + 1) * (j + (n + 1) * k); };
  for (int k = 0; k <= n; ++k) {
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i <= n; ++i) m.points.push_back(odd_point(i * 1.1, j * 0.9, k * 1e3));
    }
  }
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const std::int32_t c[8] = {
            id(i, j, k),     id(i + 1, j, k),     id(i + 1, j + 1, k),     id(i, j + 1, k),
            id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1), id(i, j + 1, k + 1)};
        const std::int32_t mat = (i * 2 / n) + 2 * (j * 2 / n) + 4 * (k * 2 / n) + 1;
        if (k == 0) {
          // Kuhn split along the 0-6 diagonal.
          const int tets[6][4] = {{0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6},
                                  {0, 7, 4, 6}, {0, 4, 5, 6}, {0, 5, 1, 6}};
          for (const auto& t : tets) m.tets.add({c[t[0]], c[t[1]], c[t[2]], c[t[3]]}, mat);
          m.quads.add({c[0], c[3], c[2], c[1]}, 100 + mat);
        } else {
          m.hexes.add({c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]}, mat);
        }
      }
    }
  }
  return m;
}

TEST(MeshFormats, LargerGridRoundTripsExactly) {
  const Mesh mesh = grid_mesh(16);  // 4913 points, 3840 hexes, 1536 tets, 256 quads
  ASSERT_EQ(mesh.points.size(), 4913u);
  ASSERT_EQ(mesh.hexes.size(), 3840u);
  ASSERT_EQ(mesh.tets.size(), 1536u);
  for (const char* ext : {".vtu", ".msh", ".mesh", ".meshb", ".inp", ".exo"}) {
    SCOPED_TRACE(ext);
    expect_same(mesh, round_trip(mesh, std::string("grid") + ext));
  }
}

}  // namespace
}  // namespace octomesh
