// surface_bench: isosurfaces of the same volumes by octomesh (uniform and adaptive dual
// contouring), VTK (vtkFlyingEdges3D, vtkMarchingCubes) and OpenVDB (volumeToMesh, adaptivity 0
// and 0.6), at 1 and 2 threads, in one run.
//
// Every (input, method, threads) runs in its own child process (fork), so the peak memory
// (VmHWM, reset after the input is loaded) is that method's alone. The child loads the input
// (not timed), runs the method `runs` times and keeps the best time, then measures the last mesh:
// triangles, zero-area triangles and non-manifold edges (quality/validate.h), intersecting
// triangle pairs (quality/self_intersection.h, exact) and the geometric error in voxels
// (contour/surface_error.h). The quality columns are measured once per method (in the child with
// the most threads) since the meshes do not depend on the thread count.
//
// Timed: for VTK the vtkImageData wrapping of the loaded samples (no copy) and the filter; for
// OpenVDB the conversion of the dense samples to a FloatGrid (column "prep s", printed apart) and
// volumeToMesh; for octomesh the field over the loaded volume and extract_surface.
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/global_control.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkMarchingCubes.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSMPTools.h>
#include <vtkSmartPointer.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "bench/child_process.h"
#include "common/errors.h"
#include "mesh/mesh.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"

#if defined(HAVE_OCTOMESH_CONTOUR) && __has_include("contour/surface.h")
#include "contour/surface.h"
#define BENCH_HAS_OCTOMESH 1
#else
#define BENCH_HAS_OCTOMESH 0
#endif
#if defined(HAVE_OCTOMESH_CONTOUR)
#include "contour/surface_error.h"
#define BENCH_HAS_ERROR 1
#else
#define BENCH_HAS_ERROR 0
#endif
#if defined(HAVE_OCTOMESH_QUALITY) && __has_include("quality/validate.h")
#include "quality/validate.h"
#define BENCH_HAS_VALIDATE 1
#else
#define BENCH_HAS_VALIDATE 0
#endif
#if defined(HAVE_OCTOMESH_QUALITY)
#include "quality/predicates.h"
#include "quality/self_intersection.h"
#define BENCH_HAS_SELF_INTERSECTION 1
#else
#define BENCH_HAS_SELF_INTERSECTION 0
#endif
#if defined(HAVE_OCTOMESH_VOLUME_IO) && __has_include("volumes/read_volume.h")
#include "volumes/read_volume.h"
#define BENCH_HAS_READER 1
#else
#define BENCH_HAS_READER 0
#endif

namespace octomesh::bench {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), f, x);
  return buf;
}

// ---- inputs ---------------------------------------------------------------------------------

struct Input {
  std::string name;
  std::string path;  // empty for the gyroid
  double iso = 0.0;
  int gyroid_resolution = 0;
};

Volume load(const Input& in) {
  if (in.path.empty()) {
    const ImplicitPtr f = parse_implicit("gyroid");
    return sample_implicit(*f, grid_for(*f, in.gyroid_resolution));
  }
#if BENCH_HAS_READER
  return read_volume(in.path);
#else
  throw InputError("surface_bench was built without volumes/read_volume.h; cannot read " + in.path);
#endif
}

// ---- methods --------------------------------------------------------------------------------

enum class Kind { kFlyingEdges, kMarchingCubes, kOpenVdb, kOctomesh };

// What octomesh meshes for an implicit input (images: always the stored samples). kFunction: the
// implicit function itself (QEF vertices; the sampling is part of the mesh time); kSamples: the
// pre-sampled grid, as the peers do; kFunctionMassPoints: the function with mass-point vertices
// (SurfaceOptions::qef_vertices off), the same mesh as kSamples with the sampling in the time.
enum class Source { kFunction, kSamples, kFunctionMassPoints };

struct Method {
  std::string name;
  Kind kind;
  double parameter = 0.0;  // OpenVDB adaptivity; octomesh: > 0 adaptive, at this --error-tol
  bool serial = false;     // runs at one thread only
  double collapse_tol = 0.0;  // octomesh adaptive: SurfaceOptions::collapse_tol (voxels)
  Source source = Source::kFunction;  // octomesh on implicit inputs
};

std::vector<Method> all_methods() {
  std::vector<Method> m;
#if BENCH_HAS_OCTOMESH
  m.push_back({"octomesh DC uniform", Kind::kOctomesh, 0.0});
  // Implicit inputs only:
  m.push_back({"octomesh DC uniform, sampled grid", Kind::kOctomesh, 0.0, false, 0.0,
               Source::kSamples});
  m.push_back({"octomesh DC uniform, function, mass points", Kind::kOctomesh, 0.0, false, 0.0,
               Source::kFunctionMassPoints});
  m.push_back({"octomesh DC adaptive (--error-tol 16 --collapse-tol 0)", Kind::kOctomesh, 16.0});
  m.push_back({"octomesh DC adaptive (--error-tol 16 --collapse-tol 0.4)", Kind::kOctomesh, 16.0,
               false, kCliCollapseTol});
#endif
  m.push_back({"VTK FlyingEdges3D", Kind::kFlyingEdges});
  m.push_back({"VTK MarchingCubes", Kind::kMarchingCubes, 0.0, true});
  m.push_back({"OpenVDB adaptivity 0", Kind::kOpenVdb, 0.0});
  m.push_back({"OpenVDB adaptivity 0.6", Kind::kOpenVdb, 0.6});
  return m;
}

// What one timed run leaves: the mesh, in index coordinates (peers) or physical (octomesh).
struct Output {
  Mesh mesh;
  bool index_space = true;
  vtkSmartPointer<vtkPolyData> poly;  // VTK's output, converted to `mesh` after the timing
};

// The loaded samples as vtkImageData in index space, without copying them.
vtkSmartPointer<vtkImageData> wrap_for_vtk(const Volume& v) {
  auto scalars = vtkSmartPointer<vtkFloatArray>::New();
  scalars->SetArray(const_cast<float*>(v.values.data()), static_cast<vtkIdType>(v.values.size()),
                    /*save=*/1);
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(static_cast<int>(v.dims()[0]), static_cast<int>(v.dims()[1]),
                       static_cast<int>(v.dims()[2]));
  image->GetPointData()->SetScalars(scalars);
  return image;
}

vtkSmartPointer<vtkPolyData> run_vtk(const Volume& v, double iso, Kind kind) {
  vtkSmartPointer<vtkImageData> image = wrap_for_vtk(v);
  if (kind == Kind::kFlyingEdges) {
    auto fe = vtkSmartPointer<vtkFlyingEdges3D>::New();
    fe->SetInputData(image);
    fe->SetValue(0, iso);
    fe->ComputeNormalsOff();
    fe->ComputeGradientsOff();
    fe->ComputeScalarsOff();
    fe->Update();
    return fe->GetOutput();
  }
  auto mc = vtkSmartPointer<vtkMarchingCubes>::New();
  mc->SetInputData(image);
  mc->SetValue(0, iso);
  mc->ComputeNormalsOff();
  mc->ComputeGradientsOff();
  mc->ComputeScalarsOff();
  mc->Update();
  return mc->GetOutput();
}

Mesh mesh_from_vtk(vtkPolyData* poly) {
  Mesh m;
  vtkPoints* pts = poly->GetPoints();
  const vtkIdType np = pts ? pts->GetNumberOfPoints() : 0;
  m.points.resize(static_cast<size_t>(np));
  for (vtkIdType i = 0; i < np; ++i) {
    double p[3];
    pts->GetPoint(i, p);
    m.points[static_cast<size_t>(i)] = Vec3(p[0], p[1], p[2]);
  }
  vtkCellArray* polys = poly->GetPolys();
  m.tris.cells.reserve(static_cast<size_t>(polys->GetNumberOfCells()));
  polys->InitTraversal();
  vtkIdType n = 0;
  const vtkIdType* ids = nullptr;
  while (polys->GetNextCell(n, ids)) {
    if (n == 3) {
      m.tris.cells.push_back({static_cast<std::int32_t>(ids[0]), static_cast<std::int32_t>(ids[1]),
                              static_cast<std::int32_t>(ids[2])});
    }
  }
  return m;
}

// Dense samples -> FloatGrid; the background is the smallest sample, so that beyond the grid the
// field is below every isovalue (outside), as it is for the other methods.
openvdb::FloatGrid::Ptr dense_to_vdb(const Volume& v) {
  const float background = *std::min_element(v.values.begin(), v.values.end());
  const openvdb::CoordBBox box(
      openvdb::Coord(0, 0, 0),
      openvdb::Coord(static_cast<int>(v.dims()[0]) - 1, static_cast<int>(v.dims()[1]) - 1,
                     static_cast<int>(v.dims()[2]) - 1));
  openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(
      box, const_cast<float*>(v.values.data()));
  openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(background);
  openvdb::tools::copyFromDense(dense, *grid, 0.0f);
  return grid;
}

Mesh run_vdb(const openvdb::FloatGrid& grid, double iso, double adaptivity) {
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> triangles;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(grid, points, triangles, quads, iso, adaptivity);
  Mesh m;
  m.points.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i)
    m.points[i] = Vec3(points[i][0], points[i][1], points[i][2]);
  m.tris.cells.resize(triangles.size());
  for (size_t i = 0; i < triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) m.tris.cells[i][k] = static_cast<std::int32_t>(triangles[i][k]);
  m.quads.cells.resize(quads.size());
  for (size_t i = 0; i < quads.size(); ++i)
    for (int k = 0; k < 4; ++k) m.quads.cells[i][k] = static_cast<std::int32_t>(quads[i][k]);
  return m;
}

// ---- the child: one method at one thread count ----------------------------------------------

// Plain data sent from the child through a pipe.
struct Result {
  int ok = 0;
  char message[240] = {0};
  double load_seconds = 0;
  double prep_seconds = 0;  // best
  double seconds = 0;       // best
  double peak_mb = 0;       // VmHWM above the resident size once the input is loaded
  double input_mb = 0;      // resident size once the input is loaded
  std::int64_t voxels = 0;
  std::int64_t triangles = 0;  // triangles + 2 quads
  std::int64_t points = 0;
  int measured = 0;  // the quality columns below are set
  std::int64_t zero_area = -1;
  std::int64_t nonmanifold_edges = -1;
  std::int64_t self_pairs = -1;
  std::int64_t self_pairs_alt = -1;  // pairs without zero-area faces + zero-area faces
  double error_median = -1;
  double error_max = -1;
  double measure_seconds = 0;
};

void reset_peak() { std::ofstream("/proc/self/clear_refs") << "5"; }

// The exact implicit function of an implicit input on its grid (null for images).
std::unique_ptr<GridField> implicit_field(const Input& in) {
  if (!in.path.empty()) return nullptr;
  const ImplicitPtr f = parse_implicit("gyroid");
  return std::make_unique<ImplicitField>(f, grid_for(*f, in.gyroid_resolution));
}

// octomesh meshes an implicit input from its function (`exact`, sampled where the octree asks);
// the peers mesh the sampled grid `v`.
Output run_once(const Method& method, const Volume& v, const GridField* exact, double iso,
                double* prep) {
  Output out;
  *prep = 0.0;
  switch (method.kind) {
    case Kind::kFlyingEdges:
    case Kind::kMarchingCubes:
      out.poly = run_vtk(v, iso, method.kind);
      break;
    case Kind::kOpenVdb: {
      const Clock::time_point t0 = Clock::now();
      openvdb::FloatGrid::Ptr grid = dense_to_vdb(v);
      *prep = seconds_since(t0);
      out.mesh = run_vdb(*grid, iso, method.parameter);
      break;
    }
    case Kind::kOctomesh: {
#if BENCH_HAS_OCTOMESH
      const VolumeField stored(v);
      const GridField& field = exact != nullptr && method.source != Source::kSamples
                                   ? *exact
                                   : static_cast<const GridField&>(stored);
      SurfaceOptions options;
      options.iso = iso;
      options.qef_vertices = method.source != Source::kFunctionMassPoints;
      options.adaptive = method.parameter > 0.0;
      if (options.adaptive) options.octree.error_tol = method.parameter;
      options.collapse_tol = method.collapse_tol;
      out.mesh = extract_surface(field, options);
      out.index_space = false;
#endif
      break;
    }
  }
  return out;
}

#if BENCH_HAS_SELF_INTERSECTION
// The intersecting pairs by the number of vertex indices the two faces share and by how many of
// the two have zero area (printed by the child, on stderr).
void print_breakdown(const Mesh& m, const SelfIntersection& si) {
  const std::size_t nt = m.tris.size();
  auto face = [&](int f) -> std::array<std::int32_t, 3> {
    if (static_cast<std::size_t>(f) < nt) return m.tris.cells[static_cast<std::size_t>(f)];
    const auto& q = m.quads.cells[(static_cast<std::size_t>(f) - nt) / 2];
    return (f - nt) % 2 == 0 ? std::array<std::int32_t, 3>{q[0], q[1], q[2]}
                             : std::array<std::int32_t, 3>{q[0], q[2], q[3]};
  };
  auto flat = [&](const std::array<std::int32_t, 3>& t) {
    return collinear(m.points[t[0]], m.points[t[1]], m.points[t[2]]);
  };
  std::int64_t table[4][3] = {};
  for (const auto& [a, b] : si.examples) {
    const auto fa = face(a), fb = face(b);
    int shared = 0;
    for (int i = 0; i < 3; ++i) {
      bool dup = false;
      for (int j = 0; j < i; ++j) dup = dup || fa[j] == fa[i];
      if (!dup && (fa[i] == fb[0] || fa[i] == fb[1] || fa[i] == fb[2])) ++shared;
    }
    ++table[shared][int(flat(fa)) + int(flat(fb))];
  }
  for (std::size_t e = 0; e < std::min<std::size_t>(3, si.examples.size()); ++e) {
    std::cerr << "  pair " << si.examples[e].first << " " << si.examples[e].second << ":";
    for (const int f : {si.examples[e].first, si.examples[e].second}) {
      std::cerr << " [";
      for (const std::int32_t v : face(f)) std::cerr << " (" << m.points[v].transpose() << ")";
      std::cerr << " ]";
    }
    std::cerr << "\n";
  }
  std::cerr << "  self-intersecting pairs by shared indices (rows) and zero-area faces in the "
               "pair (0 / 1 / 2):\n";
  for (int s = 0; s < 4; ++s)
    std::cerr << "    " << s << " shared: " << table[s][0] << " / " << table[s][1] << " / "
              << table[s][2] << "\n";
}
#endif

void measure(const Volume& v, const GridField* exact, double iso, Output& out, Result& r,
             bool breakdown) {
  const Clock::time_point t0 = Clock::now();
  Mesh& m = out.mesh;
#if BENCH_HAS_VALIDATE
  const SurfaceCheck check = check_surface(m);
  r.zero_area = check.degenerate_faces;  // quads: all four corners on one line
  r.nonmanifold_edges = check.nonmanifold_edges;
#endif
#if BENCH_HAS_SELF_INTERSECTION
  const Clock::time_point t_si = Clock::now();
  const SelfIntersection si = find_self_intersections(m, breakdown ? 100000000 : 0);
  std::cerr << "  self-intersection test: " << m.tris.size() + 2 * m.quads.size() << " faces in "
            << fmt("%.2f", seconds_since(t_si)) << " s\n";
  r.self_pairs = static_cast<std::int64_t>(si.pairs);
  r.self_pairs_alt = static_cast<std::int64_t>(si.pairs_without_degenerate + si.degenerate_faces);
  if (breakdown) print_breakdown(m, si);
#endif
#if BENCH_HAS_ERROR
  if (out.index_space) {
    for (Vec3& p : m.points) p = v.geometry.to_physical(p);
  }
  const VolumeField stored(v);
  const SurfaceErrorStats e =
      surface_error(m, exact != nullptr ? *exact : static_cast<const GridField&>(stored), iso);
  r.error_median = e.median;
  r.error_max = e.max;
#endif
  r.measured = 1;
  r.measure_seconds = seconds_since(t0);
}

Result run_child(const Input& in, const Method& method, int threads, int runs, bool measure_it,
                 bool breakdown) {
  Result r;
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(threads));
  vtkSMPTools::Initialize(threads);
  openvdb::initialize();
  const Clock::time_point t_load = Clock::now();
  const Volume v = load(in);
  const std::unique_ptr<GridField> exact = implicit_field(in);
  r.load_seconds = seconds_since(t_load);
  r.voxels = v.geometry.sample_count();
  r.input_mb = status_mb("VmRSS:");
  reset_peak();
  Output out;
  r.seconds = r.prep_seconds = 1e300;
  for (int run = 0; run < runs; ++run) {
    out = Output();  // the previous output is freed before the next run, as a user would
    double prep = 0.0;
    const Clock::time_point t0 = Clock::now();
    out = run_once(method, v, exact.get(), in.iso, &prep);
    const double total = seconds_since(t0);
    r.prep_seconds = std::min(r.prep_seconds, prep);
    r.seconds = std::min(r.seconds, total - prep);
  }
  r.peak_mb = status_mb("VmHWM:") - r.input_mb;
  if (out.poly) out.mesh = mesh_from_vtk(out.poly);
  out.poly = nullptr;
  r.points = static_cast<std::int64_t>(out.mesh.points.size());
  r.triangles = static_cast<std::int64_t>(out.mesh.tris.size() + 2 * out.mesh.quads.size());
  if (measure_it) measure(v, exact.get(), in.iso, out, r, breakdown);
  r.ok = 1;
  return r;
}

// ---- the table ------------------------------------------------------------------------------

struct Row {
  std::string input;
  Method method;
  int threads = 1;
  Result r;
  const Result* quality = nullptr;  // where the quality columns come from
};

std::string count_or_dash(std::int64_t x) { return x < 0 ? "-" : std::to_string(x); }

std::vector<std::string> cells(const Row& row) {
  const Result& r = row.r;
  if (!r.ok) {
    std::string why = r.message;
    if (why.size() > 90) why = why.substr(0, 87) + "...";
    return {row.input, row.method.name, std::to_string(row.threads), "failed: " + why};
  }
  const Result* q = row.quality && row.quality->triangles == r.triangles ? row.quality : nullptr;
  const bool have = q && q->measured;
  return {row.input,
          row.method.name,
          std::to_string(row.threads),
          r.prep_seconds > 0 ? fmt("%.3f", r.prep_seconds) : "-",
          fmt("%.3f", r.seconds),
          fmt("%.1f", static_cast<double>(r.voxels) / 1e6 / r.seconds),
          std::to_string(r.triangles),
          have ? count_or_dash(q->zero_area) : "-",
          have ? count_or_dash(q->nonmanifold_edges) : "-",
          have ? count_or_dash(q->self_pairs) : "-",
          have ? count_or_dash(q->self_pairs_alt) : "-",
          have && q->error_median >= 0
              ? fmt("%.4f", q->error_median) + " / " + fmt("%.3f", q->error_max)
              : "-",
          fmt("%.0f", r.peak_mb)};
}

const std::vector<std::string> kHeader = {
    "input",           "method",        "thr",
    "prep s",          "mesh s",        "Mvox/s",
    "triangles",       "zero-area",     "non-manif. edges",
    "self-int. pairs", "self-int. alt", "error med / max (vox)",
    "peak MB"};

void print_table(const std::vector<std::vector<std::string>>& rows, bool markdown) {
  if (markdown) {
    auto line = [](const std::vector<std::string>& c) {
      std::string s = "|";
      for (const std::string& x : c) s += " " + x + " |";
      return s;
    };
    std::cout << line(kHeader) << "\n|";
    for (size_t i = 0; i < kHeader.size(); ++i) std::cout << (i < 3 ? "---|" : "---:|");
    std::cout << "\n";
    for (const auto& r : rows) std::cout << line(r) << "\n";
    return;
  }
  std::vector<size_t> width(kHeader.size(), 0);
  for (size_t i = 0; i < kHeader.size(); ++i) width[i] = kHeader[i].size();
  for (const auto& r : rows)
    for (size_t i = 0; i + 1 < r.size(); ++i) width[i] = std::max(width[i], r[i].size());
  auto line = [&](const std::vector<std::string>& c) {
    std::string s;
    for (size_t i = 0; i < c.size(); ++i) {
      std::string x = c[i];
      if (i + 1 < c.size()) x.resize(std::max(x.size(), width[i]), ' ');
      s += x + (i + 1 < c.size() ? "  " : "");
    }
    return s;
  };
  std::cout << line(kHeader) << "\n";
  for (const auto& r : rows) std::cout << line(r) << "\n";
}

void print_ratios(const std::vector<Row>& rows, bool markdown) {
  std::vector<std::vector<std::string>> out;
  for (const Row& ours : rows) {
    if (ours.method.kind != Kind::kOctomesh || !ours.r.ok) continue;
    for (const Row& fe : rows) {
      if (fe.method.kind != Kind::kFlyingEdges || fe.input != ours.input ||
          fe.threads != ours.threads || !fe.r.ok)
        continue;
      out.push_back({ours.input, ours.method.name, std::to_string(ours.threads),
                     fmt("%.2f", fe.r.seconds / ours.r.seconds),
                     fmt("%.2f", static_cast<double>(ours.r.triangles) / fe.r.triangles),
                     fmt("%.2f", ours.r.peak_mb / std::max(fe.r.peak_mb, 1.0))});
    }
  }
  if (out.empty()) return;
  const std::vector<std::string> head = {
      "input", "method", "thr", "speed vs FlyingEdges (x)", "triangles vs FE", "peak memory vs FE"};
  std::cout << "\nRatios of octomesh against vtkFlyingEdges3D at the same thread count "
               "(speed > 1: octomesh faster)\n";
  if (markdown) {
    auto line = [](const std::vector<std::string>& c) {
      std::string s = "|";
      for (const std::string& x : c) s += " " + x + " |";
      return s;
    };
    std::cout << line(head) << "\n|---|---|---|---:|---:|---:|\n";
    for (const auto& r : out) std::cout << line(r) << "\n";
  } else {
    for (const auto& r : out) {
      std::cout << "  " << r[0] << ", " << r[1] << ", " << r[2] << " thr: speed x" << r[3]
                << ", triangles x" << r[4] << ", peak memory x" << r[5] << "\n";
    }
  }
}

int bench_main(int argc, char** argv) {
  CLI::App app{"surface_bench: octomesh against VTK and OpenVDB isosurfaces"};
  bool quick = false, markdown = false, breakdown = false;
  std::string input_file;
  double iso = 60.0;
  int runs = 3, gyroid_resolution = 512;
  std::vector<int> thread_counts = {1, 2};
  std::string only;
  app.add_flag("--quick", quick, "ch2bet only, one run per method");
  app.add_flag("--markdown", markdown, "print README-ready markdown tables");
  app.add_flag("--breakdown", breakdown,
               "print the intersecting pairs by shared indices and zero-area faces (stderr)");
  app.add_option("--input", input_file,
                 "one volume file (or \"gyroid\") instead of the default inputs");
  app.add_option("--iso", iso, "isovalue for --input (default 60)");
  app.add_option("--runs", runs, "timed runs per method (best is kept; default 3)")
      ->check(CLI::PositiveNumber);
  app.add_option("--gyroid-resolution", gyroid_resolution, "gyroid samples per axis (512)")
      ->check(CLI::Range(16, 2048));
  app.add_option("--threads", thread_counts, "thread counts (default 1 2)");
  app.add_option("--methods", only,
                 "only methods whose name contains one of these comma-separated texts");
  CLI11_PARSE(app, argc, argv);

  const std::string dir = "/usr/share/mricron/templates/";
  std::vector<Input> inputs;
  if (input_file == "gyroid") {
    inputs.push_back(
        {"gyroid " + std::to_string(gyroid_resolution) + "^3", "", 0.0, gyroid_resolution});
  } else if (!input_file.empty()) {
    inputs.push_back({input_file.substr(input_file.find_last_of('/') + 1), input_file, iso, 0});
  } else if (quick) {
    inputs.push_back({"ch2bet", dir + "ch2bet.nii.gz", 60.0, 0});
  } else {
    inputs.push_back({"ch2better", dir + "ch2better.nii.gz", 60.0, 0});
    inputs.push_back({"ch2bet", dir + "ch2bet.nii.gz", 60.0, 0});
    inputs.push_back(
        {"gyroid " + std::to_string(gyroid_resolution) + "^3", "", 0.0, gyroid_resolution});
  }
  if (quick) runs = 1;
  std::vector<Method> methods;
  std::vector<std::string> wanted;
  for (std::stringstream list(only); list.good();) {
    std::string item;
    std::getline(list, item, ',');
    if (!item.empty()) wanted.push_back(item);
  }
  for (const Method& m : all_methods()) {
    bool keep = wanted.empty();
    for (const std::string& w : wanted) keep = keep || m.name.find(w) != std::string::npos;
    if (keep) methods.push_back(m);
  }
  if (methods.empty()) throw InputError("--methods " + only + " matches no method");
  std::sort(thread_counts.begin(), thread_counts.end());
  const int most = thread_counts.back();

  std::cout << "surface_bench: best of " << runs << " run(s); VTK SMP backend "
            << vtkSMPTools::GetBackend() << "; "
            << (BENCH_HAS_OCTOMESH ? ""
                                   : "no octomesh rows "
                                     "(contour/surface.h not built); ")
            << "quality columns measured once per method, at " << most << " threads\n"
            << "prep s: OpenVDB dense -> FloatGrid (not in mesh s); Mvox/s from mesh s; peak MB: "
               "VmHWM above the loaded input, per child process\n"
            << "error: distance to the isosurface (contour/surface_error.h; the gyroid's exact "
               "function) at vertices and face centroids (voxels); the peers mesh the gyroid's "
               "pre-sampled grid (sampling not timed), octomesh DC uniform and adaptive its "
               "function (sampling included in mesh s), \"sampled grid\" the peers' grid, "
               "\"function, mass points\" the function with the sampled grid's mesh; zero-area "
               "and non-manifold from quality/validate.h\n"
            << "self-int. pairs: exact, zero-area faces tested like the others (quads split "
               "0-2); self-int. alt: pairs of non-zero-area faces + one per zero-area face (the "
               "convention of ANCHORS.md)\n\n";
  std::vector<Row> rows;
  for (const Input& in : inputs) {
    for (const Method& m : methods) {
      if (!in.path.empty() && m.source != Source::kFunction) continue;  // implicit inputs only
      bool measured = false;
      for (auto it = thread_counts.rbegin(); it != thread_counts.rend(); ++it) {
        if (m.serial && *it != 1) continue;
        Row row{in.name, m, *it, run_in_child<Result>("surface_bench", [&] {
                  return run_child(in, m, *it, runs, !measured, breakdown);
                }), nullptr};
        measured = measured || (row.r.ok && row.r.measured);
        // The row as soon as it is known, so that a run stopped early still leaves its rows.
        Row shown = row;
        shown.quality = &shown.r;
        std::cerr << "  done:";
        for (const std::string& c : cells(shown)) std::cerr << " | " << c;
        std::cerr << "\n";
        rows.push_back(row);
      }
    }
  }
  std::stable_sort(rows.begin(), rows.end(), [&](const Row& a, const Row& b) {
    auto input_rank = [&](const std::string& name) {
      for (size_t i = 0; i < inputs.size(); ++i)
        if (inputs[i].name == name) return i;
      return inputs.size();
    };
    auto method_rank = [&](const std::string& name) {
      for (size_t i = 0; i < methods.size(); ++i)
        if (methods[i].name == name) return i;
      return methods.size();
    };
    return std::make_tuple(input_rank(a.input), method_rank(a.method.name), a.threads) <
           std::make_tuple(input_rank(b.input), method_rank(b.method.name), b.threads);
  });
  // Attach (after sorting: the pointers are into `rows`) the measured quality to every row of the
  // same input and method.
  for (Row& row : rows) {
    for (const Row& other : rows) {
      if (other.input == row.input && other.method.name == row.method.name && other.r.measured)
        row.quality = &other.r;
    }
  }
  for (const Input& in : inputs) {
    for (const Row& r : rows) {
      if (r.input == in.name && r.r.ok) {
        std::cout << in.name << ": " << fmt("%.2f", r.r.voxels / 1e6) << " M voxels, iso " << in.iso
                  << ", load " << fmt("%.2f", r.r.load_seconds) << " s (not timed), "
                  << "input resident " << fmt("%.0f", r.r.input_mb) << " MB\n";
        break;
      }
    }
    if (!in.path.empty()) continue;
    // The peers' grid costs one sample_implicit (the gyroid's sines and cosines tabled per grid
    // line, TBB over z slices): its best time over the children at each thread count.
    for (const int threads : thread_counts) {
      double best = -1.0;
      for (const Row& r : rows)
        if (r.input == in.name && r.threads == threads && r.r.ok)
          best = best < 0.0 ? r.r.load_seconds : std::min(best, r.r.load_seconds);
      if (best >= 0.0)
        std::cout << in.name << ": sampling the grid (sample_implicit) " << fmt("%.3f", best)
                  << " s at " << threads << " thread(s): add it to the peers' and the sampled "
                  << "grid's mesh s for a time from the function\n";
    }
  }
  std::cout << "\n";
  std::vector<std::vector<std::string>> table;
  for (const Row& r : rows) table.push_back(cells(r));
  print_table(table, markdown);
  print_ratios(rows, markdown);
  return 0;
}

}  // namespace
}  // namespace octomesh::bench

int main(int argc, char** argv) {
  return octomesh::bench::guarded_main("surface_bench", octomesh::bench::bench_main, argc, argv);
}
