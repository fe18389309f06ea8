// The CLI end to end: surface -> report -> convert -> quality -> render, on implicit shapes and on
// the real Colin27 brain; the report's numbers must match the files written.
#include <gtest/gtest.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>

#include <nlohmann/json.hpp>
#include <set>

#include "mesh/mesh_io.h"
#include "tests/cli_support.h"

namespace octomesh::testing {
namespace {

nlohmann::json read_json(const std::string& path) { return nlohmann::json::parse(slurp(path)); }

TEST(CliWorkflow, SurfaceReportMatchesTheFileWritten) {
  const std::string dir = scratch("surface_report");
  const RunResult r = run_octomesh("surface --implicit sphere:r=10 --resolution 32 -o " + dir +
                                       "/s.vtp --report " + dir + "/r.json --quiet",
                                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;  // --quiet
  const Mesh mesh = read_mesh(dir + "/s.vtp");
  const auto report = read_json(dir + "/r.json");
  EXPECT_EQ(report["command"], "surface");
  EXPECT_EQ(report["counts"]["points"].get<size_t>(), mesh.points.size());
  EXPECT_EQ(report["counts"]["triangles"].get<size_t>(), mesh.tris.size());
  EXPECT_GT(mesh.tris.size(), 500u);
  EXPECT_TRUE(report["quality"]["surface"]["closed_manifold"].get<bool>());
  EXPECT_EQ(report["quality"]["surface"]["euler_characteristic"].get<int>(), 2);
  for (const char* phase : {"read", "contour", "quality", "write"}) {
    EXPECT_TRUE(report["timings"].contains(phase)) << phase;
  }
  // The sphere of radius 10 mm on a grid of about 0.8 mm: every vertex within 0.2 mm of it.
  for (const auto& p : mesh.points) EXPECT_NEAR(p.norm(), 10.0, 0.2);
}

TEST(CliWorkflow, QuadsAndCoordinateFrames) {
  const std::string dir = scratch("frames");
  ASSERT_EQ(run_octomesh("surface --implicit sphere:r=10 --resolution 24 --quads -o " + dir + "/lps.obj", dir).code, 0);
  ASSERT_EQ(run_octomesh("surface --implicit sphere:r=10 --resolution 24 --quads --coords ras -o " + dir + "/ras.obj", dir).code, 0);
  const Mesh lps = read_mesh(dir + "/lps.obj");
  const Mesh ras = read_mesh(dir + "/ras.obj");
  EXPECT_TRUE(lps.tris.empty());
  ASSERT_FALSE(lps.quads.empty());
  ASSERT_EQ(lps.points.size(), ras.points.size());
  for (size_t i = 0; i < lps.points.size(); ++i) {
    EXPECT_EQ(ras.points[i].x(), -lps.points[i].x());
    EXPECT_EQ(ras.points[i].y(), -lps.points[i].y());
    EXPECT_EQ(ras.points[i].z(), lps.points[i].z());
  }
  EXPECT_EQ(ras.quads.cells, lps.quads.cells);  // a rotation keeps the orientation
}

TEST(CliWorkflow, ResultDoesNotDependOnTheThreadCount) {
  const std::string dir = scratch("threads");
  ASSERT_EQ(run_octomesh("surface --implicit gyroid --resolution 48 --threads 1 -o " + dir + "/one.msh", dir).code, 0);
  ASSERT_EQ(run_octomesh("surface --implicit gyroid --resolution 48 --threads 2 -o " + dir + "/two.msh", dir).code, 0);
  const std::string one = slurp(dir + "/one.msh");
  EXPECT_GT(one.size(), 10000u);
  EXPECT_EQ(one, slurp(dir + "/two.msh"));
}

TEST(CliWorkflow, ConvertKeepsEverythingAndQualityReadsIt) {
  const std::string dir = scratch("convert");
  ASSERT_EQ(run_octomesh("surface --implicit torus --resolution 32 -o " + dir + "/t.vtp", dir).code, 0);
  ASSERT_EQ(run_octomesh("convert " + dir + "/t.vtp " + dir + "/t.msh", dir).code, 0);
  ASSERT_EQ(run_octomesh("convert " + dir + "/t.msh " + dir + "/t.mesh", dir).code, 0);
  const Mesh a = read_mesh(dir + "/t.vtp");
  const Mesh b = read_mesh(dir + "/t.mesh");
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.tris.cells, b.tris.cells);
  const RunResult q = run_octomesh("quality " + dir + "/t.mesh --report " + dir + "/q.json", dir);
  ASSERT_EQ(q.code, 0) << q.err;
  EXPECT_TRUE(contains(q.out, "triangle")) << q.out;
  const auto report = read_json(dir + "/q.json");
  EXPECT_EQ(report["quality"]["surface"]["faces"].get<size_t>(), a.tris.size());
  EXPECT_EQ(report["quality"]["surface"]["euler_characteristic"].get<int>(), 0);  // a torus
}

// Distinct colours in a PNG: a blank picture (background only) has the few of its gradient.
size_t distinct_colours(const std::string& png, int* width, int* height) {
  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(png.c_str());
  reader->Update();
  vtkImageData* image = reader->GetOutput();
  int dims[3];
  image->GetDimensions(dims);
  *width = dims[0];
  *height = dims[1];
  std::set<std::uint32_t> colours;
  const auto* p = static_cast<const unsigned char*>(image->GetScalarPointer());
  const int n = image->GetNumberOfScalarComponents();
  for (int i = 0; i < dims[0] * dims[1]; ++i, p += n) {
    colours.insert(static_cast<std::uint32_t>(p[0] << 16 | p[1] << 8 | p[2]));
  }
  return colours.size();
}

TEST(CliWorkflow, RenderSurfaceAndCutVolume) {
  const std::string dir = scratch("render");
  ASSERT_EQ(run_octomesh("surface --implicit torus --resolution 32 -o " + dir + "/t.vtp", dir).code, 0);
  const RunResult r = run_octomesh("render " + dir + "/t.vtp -o " + dir + "/t.png --size 320", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  int w = 0, h = 0;
  const size_t shaded = distinct_colours(dir + "/t.png", &w, &h);
  EXPECT_EQ(w, 320);
  EXPECT_EQ(h, 240);
  EXPECT_GT(shaded, 300u);  // the shaded torus, not the background alone

  // A hand-made block of 4 x 4 x 4 hexes with two materials, cut open.
  Mesh hexes;
  auto id = [](int i, int j, int k) { return static_cast<std::int32_t>(i + 5 * (j + 5 * k)); };
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 5; ++i) hexes.points.emplace_back(i, j, k);
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i)
        hexes.hexes.add({id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k),
                         id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1),
                         id(i, j + 1, k + 1)},
                        k < 2 ? 1 : 2);
  write_mesh(hexes, dir + "/h.vtu");
  ASSERT_EQ(run_octomesh("render " + dir + "/h.vtu -o " + dir + "/h.png --size 256", dir).code, 0);
  EXPECT_GT(distinct_colours(dir + "/h.png", &w, &h), 100u);
  EXPECT_EQ(w, 256);
  // A wrong extension is refused before anything is drawn.
  const RunResult bad = run_octomesh("render " + dir + "/h.vtu -o " + dir + "/h.jpg", dir);
  EXPECT_EQ(bad.code, 2);
  EXPECT_FALSE(exists(dir + "/h.jpg"));
}

TEST(CliWorkflow, InfoOnTheRealBrain) {
  const std::string dir = scratch("info");
  const RunResult r = run_octomesh(std::string("info ") + OCTOMESH_MRICRON_DIR +
                                       "/ch2bet.nii.gz --report " + dir + "/i.json",
                                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "181 x 217 x 181")) << r.out;
  const auto j = read_json(dir + "/i.json");
  EXPECT_EQ(j["image"]["dims"], nlohmann::json({181, 217, 181}));
  EXPECT_EQ(j["image"]["pixel_type"], "uint8");
  EXPECT_EQ(j["image"]["spacing"], nlohmann::json({1.0, 1.0, 1.0}));
  const RunResult labels = run_octomesh(std::string("info ") + OCTOMESH_MRICRON_DIR +
                                            "/aal.nii.gz --labels --report " + dir + "/l.json",
                                        dir);
  ASSERT_EQ(labels.code, 0) << labels.err;
  const auto l = read_json(dir + "/l.json");
  EXPECT_EQ(l["image"]["label_counts"].size(), 117u);  // background 0 and the 116 AAL regions
}

TEST(CliWorkflow, BrainSurface) {
  const std::string dir = scratch("brain");
  const RunResult r = run_octomesh(std::string("surface ") + OCTOMESH_MRICRON_DIR +
                                       "/ch2bet.nii.gz --iso 60 -o " + dir + "/b.stl --report " +
                                       dir + "/r.json",
                                   dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = read_json(dir + "/r.json");
  const auto& s = j["quality"]["surface"];
  EXPECT_EQ(s["boundary_edges"].get<int>(), 0);
  EXPECT_EQ(s["nonmanifold_edges"].get<int>(), 0);
  EXPECT_EQ(s["degenerate_faces"].get<int>(), 0);
  EXPECT_EQ(s["self_intersecting_pairs"].get<int>(), 0);
  EXPECT_TRUE(j["quality"]["valid"].get<bool>()) << j["quality"]["problems"];
  EXPECT_EQ(read_mesh(dir + "/b.stl").tris.size(), j["counts"]["triangles"].get<size_t>());
}

}  // namespace
}  // namespace octomesh::testing
