// uniform_profile: uniform dual contouring of one stored volume against vtkFlyingEdges3D in one
// process, measured by CPU time (and driven under callgrind for instruction counts).
// `--input gyroid` takes surface_bench's gyroid instead (sampled into a grid once, untimed, at
// --gyroid-resolution, iso 0); `--source function` (or `mass`) has dc mesh the gyroid's
// function itself (QEF vertices, or mass points), its sampling inside dc's time, while fe meshes
// the sampled grid, as in surface_bench.
//
// The volume is loaded once; then the runs alternate between the methods (dc, fe, dc, fe, ...),
// so both see the same machine load. For every run it prints wall seconds and the process's CPU
// seconds (user + system over all threads, getrusage), and at the end the best of each and the
// ratios FE / DC (above 1: octomesh is faster). With one thread the CPU time is the single core's
// work, much less sensitive than wall time to the other processes on a shared machine.
// Each octomesh mesh is summarised by a hash of its points and faces (FNV-1a over their bytes),
// so a change that must keep the mesh bit for bit can be checked on the real data.
//
// Instruction counts: run one method once under callgrind, collecting inside the method only:
//   valgrind --tool=callgrind --toggle-collect='octomesh::uniform_dual_contour*'
//       build/bench/uniform_profile --methods dc --runs 1 --threads 1
//   valgrind --tool=callgrind --toggle-collect='vtkFlyingEdges3D::RequestData*'
//       build/bench/uniform_profile --methods fe --runs 1 --threads 1
// (each one command line)
// and read the per-function inclusive counts with callgrind_annotate --inclusive=yes.
#include <sys/resource.h>
#include <tbb/global_control.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkSMPTools.h>
#include <vtkSmartPointer.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "contour/surface.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"
#include "volumes/read_volume.h"

namespace octomesh::bench {
namespace {

using Clock = std::chrono::steady_clock;

double cpu_seconds(double* system = nullptr) {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  if (system != nullptr)
    *system = static_cast<double>(u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_stime.tv_usec);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::uint64_t fnv1a(const void* data, size_t bytes, std::uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

std::uint64_t mesh_hash(const Mesh& m) {
  std::uint64_t h = 14695981039346656037ull;
  h = fnv1a(m.points.data(), m.points.size() * sizeof(Vec3), h);
  h = fnv1a(m.tris.cells.data(), m.tris.cells.size() * sizeof(m.tris.cells[0]), h);
  return fnv1a(m.quads.cells.data(), m.quads.cells.size() * sizeof(m.quads.cells[0]), h);
}

struct Timing {
  double wall = 1e300, cpu = 1e300;
};

int run(int argc, char** argv) {
  CLI::App app{"uniform_profile: uniform dual contouring against vtkFlyingEdges3D, by CPU time"};
  std::string input = "/usr/share/mricron/templates/ch2better.nii.gz";
  double iso = 60.0;
  int threads = 1, runs = 5;
  std::string methods = "dc,fe";
  int gyroid_resolution = 256;
  app.add_option("--input", input,
                 "a stored volume (default ch2better.nii.gz), or \"gyroid\": the implicit gyroid "
                 "sampled into a grid (surface_bench's pre-sampled gyroid; iso 0)");
  app.add_option("--gyroid-resolution", gyroid_resolution, "gyroid samples per axis (256)")
      ->check(CLI::Range(8, 4096));
  std::string source = "samples";
  app.add_option("--source", source,
                 "gyroid only: what dc meshes: samples (the sampled grid, as fe; default), "
                 "function (the implicit function, QEF vertices, sampling timed) or mass (the "
                 "function, mass-point vertices)")
      ->check(CLI::IsMember({"samples", "function", "mass"}));
  app.add_option("--iso", iso, "isovalue (default 60)");
  app.add_option("--threads", threads, "thread count for both methods (default 1)")
      ->check(CLI::PositiveNumber);
  app.add_option("--runs", runs, "runs per method, alternating (default 5)")
      ->check(CLI::PositiveNumber);
  app.add_option("--methods", methods, "dc, fe or dc,fe (default)");
  CLI11_PARSE(app, argc, argv);
  const bool do_dc = methods.find("dc") != std::string::npos;
  const bool do_fe = methods.find("fe") != std::string::npos;

  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(threads));
  vtkSMPTools::Initialize(threads);
  const bool gyroid = input == "gyroid";
  if (gyroid && app.count("--iso") == 0) iso = 0.0;
  const ImplicitPtr shape = gyroid ? parse_implicit("gyroid") : nullptr;
  const Volume v = gyroid ? sample_implicit(*shape, grid_for(*shape, gyroid_resolution))
                          : read_volume(input);
  const VolumeField stored(v);
  std::unique_ptr<ImplicitField> exact;
  if (gyroid && source != "samples")
    exact = std::make_unique<ImplicitField>(shape, v.geometry);
  const GridField& field = exact ? static_cast<const GridField&>(*exact) : stored;
  std::printf("%s iso %g: %lld voxels, %d thread(s)\n", input.c_str(), iso,
              static_cast<long long>(v.geometry.sample_count()), threads);
  const Mat3& d = v.geometry.direction;
  std::printf("spacing %g %g %g, direction rows (%g %g %g) (%g %g %g) (%g %g %g)\n",
              v.geometry.spacing[0], v.geometry.spacing[1], v.geometry.spacing[2], d(0, 0),
              d(0, 1), d(0, 2), d(1, 0), d(1, 1), d(1, 2), d(2, 0), d(2, 1), d(2, 2));

  Timing dc, fe;
  for (int r = 0; r < runs; ++r) {
    if (do_dc) {
      SurfaceOptions options;
      options.iso = iso;
      options.qef_vertices = source != "mass";
      SurfaceStats st;
      double sys0 = 0.0, sys1 = 0.0;
      const double c0 = cpu_seconds(&sys0);
      const Clock::time_point t0 = Clock::now();
      Mesh mesh = extract_surface(field, options, &st);
      const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
      const double cpu = cpu_seconds(&sys1) - c0;
      dc.wall = std::min(dc.wall, wall);
      dc.cpu = std::min(dc.cpu, cpu);
      std::printf("dc run %d: wall %.4f s, cpu %.4f s (system %.4f; vertices+faces phases %.4f + "
                  "%.4f s), %zu points, %zu triangles, hash %016llx\n",
                  r, wall, cpu, sys1 - sys0, st.seconds_vertices, st.seconds_faces,
                  mesh.points.size(),
                  mesh.tris.size(), static_cast<unsigned long long>(mesh_hash(mesh)));
    }
    if (do_fe) {
      double sys0 = 0.0, sys1 = 0.0;
      const double c0 = cpu_seconds(&sys0);
      const Clock::time_point t0 = Clock::now();
      std::int64_t triangles = 0;
      {
        // Wrapping without a copy and the filter, as surface_bench times them.
        auto scalars = vtkSmartPointer<vtkFloatArray>::New();
        scalars->SetArray(const_cast<float*>(v.values.data()),
                          static_cast<vtkIdType>(v.values.size()), /*save=*/1);
        auto image = vtkSmartPointer<vtkImageData>::New();
        image->SetDimensions(static_cast<int>(v.dims()[0]), static_cast<int>(v.dims()[1]),
                             static_cast<int>(v.dims()[2]));
        image->GetPointData()->SetScalars(scalars);
        auto filter = vtkSmartPointer<vtkFlyingEdges3D>::New();
        filter->SetInputData(image);
        filter->SetValue(0, iso);
        filter->ComputeNormalsOff();
        filter->ComputeGradientsOff();
        filter->ComputeScalarsOff();
        filter->Update();
        triangles = filter->GetOutput()->GetNumberOfPolys();
      }
      const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
      const double cpu = cpu_seconds(&sys1) - c0;
      fe.wall = std::min(fe.wall, wall);
      fe.cpu = std::min(fe.cpu, cpu);
      std::printf("fe run %d: wall %.4f s, cpu %.4f s (system %.4f), %lld triangles\n", r, wall,
                  cpu, sys1 - sys0, static_cast<long long>(triangles));
    }
    std::fflush(stdout);
  }
  if (do_dc) std::printf("best dc: wall %.4f s, cpu %.4f s\n", dc.wall, dc.cpu);
  if (do_fe) std::printf("best fe: wall %.4f s, cpu %.4f s\n", fe.wall, fe.cpu);
  if (do_dc && do_fe)
    std::printf("FE / DC (above 1: octomesh faster): wall %.3fx, cpu %.3fx\n", fe.wall / dc.wall,
                fe.cpu / dc.cpu);
  return 0;
}

}  // namespace
}  // namespace octomesh::bench

int main(int argc, char** argv) { return octomesh::bench::run(argc, argv); }
