// tet_bench: tetrahedral meshes of the region value >= iso of one image by CGAL Mesh_3 and by
// octomesh, side by side in one run (tracker issue #4).
//
// CGAL: the gray-image domain of the same samples (trilinear interpolation, inside value > iso),
// criteria of ../shared/ANCHORS.md (facet angle 30, facet size, facet distance 0.5 mm, radius-edge
// 3, cell size; default 3 mm), make_mesh_3 then perturb_mesh_3 and exude_mesh_3 (timed apart),
// Parallel_tag when CGAL is built with TBB. octomesh: tetrahedralize (uniform voxel grid and
// adaptive octree) then improve_tets with the boundary flow onto the isosurface, as `octomesh
// tet` runs them. Not timed: reading the image, building CGAL's Image_3, the measurements.
//
// Printed per method: seconds (mesh + improvement), tets, tets per second, min and max dihedral
// angle, share of tets under 10 degrees, and the distance of the boundary vertices to the
// isosurface of the trilinear interpolant (voxels; first order |f - iso| / |grad f|): mean and max.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Image_3.h>
#include <CGAL/Labeled_mesh_domain_3.h>
#include <CGAL/Mesh_complex_3_in_triangulation_3.h>
#include <CGAL/Mesh_criteria_3.h>
#include <CGAL/Mesh_triangulation_3.h>
#include <CGAL/make_mesh_3.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "common/errors.h"
#include "hexmesh/hexahedralize.h"
#include "mesh/mesh.h"
#include "quality/metrics.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"

namespace {

using namespace octomesh;

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Domain = CGAL::Labeled_mesh_domain_3<K>;
#ifdef CGAL_LINKED_WITH_TBB
using Concurrency = CGAL::Parallel_tag;
#else
using Concurrency = CGAL::Sequential_tag;
#endif
using Tr = CGAL::Mesh_triangulation_3<Domain, CGAL::Default, Concurrency>::type;
using C3t3 = CGAL::Mesh_complex_3_in_triangulation_3<Tr>;
using Criteria = CGAL::Mesh_criteria_3<Tr>;

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Row {
  std::string method;
  double seconds = 0, seconds_improve = 0;
  std::int64_t tets = 0;
  double min_dihedral = 0, max_dihedral = 0, share_under_10 = 0;
  double mean_distance = 0, max_distance = 0;
};

// Tets as corner positions (index coordinates) and the boundary vertices (index coordinates).
void measure(const std::vector<std::array<Vec3, 4>>& tets, const std::vector<Vec3>& boundary,
             const GridField& field, double iso, Row* row) {
  row->tets = static_cast<std::int64_t>(tets.size());
  double lo = 180, hi = 0;
  std::int64_t under = 0;
  for (const auto& t : tets) {
    const TetMetrics q = tet_metrics(t);
    lo = std::min(lo, q.min_dihedral);
    hi = std::max(hi, q.max_dihedral);
    under += q.min_dihedral < 10.0;
  }
  row->min_dihedral = lo;
  row->max_dihedral = hi;
  row->share_under_10 = tets.empty() ? 0.0 : static_cast<double>(under) / tets.size();
  double sum = 0, worst = 0;
  for (const Vec3& p : boundary) {
    const double d =
        std::abs(field.value(p) - iso) / std::max(field.gradient(p).norm(), 1e-12);
    sum += d;
    worst = std::max(worst, d);
  }
  row->mean_distance = boundary.empty() ? 0.0 : sum / boundary.size();
  row->max_distance = worst;
}

Row run_cgal(const Volume& volume, const GridField& field, double iso, double size,
             bool optimise) {
  Row row;
  row.method = "CGAL Mesh_3 " + std::to_string(size).substr(0, 3) + " mm" +
               (optimise ? " + perturb + exude" : "");
  const auto& g = volume.geometry;
  _image* im = _createImage(static_cast<std::size_t>(g.dims[0]), static_cast<std::size_t>(g.dims[1]),
                            static_cast<std::size_t>(g.dims[2]), 1, g.spacing[0], g.spacing[1],
                            g.spacing[2], 4, WK_FLOAT, SGN_SIGNED);
  std::copy(volume.values.begin(), volume.values.end(), static_cast<float*>(im->data));
  CGAL::Image_3 image(im);
  namespace p = CGAL::parameters;
  const Domain domain = Domain::create_gray_image_mesh_domain(
      image, p::iso_value = static_cast<float>(iso), p::value_outside = 0.0f);
  const Criteria criteria(p::facet_angle = 30, p::facet_size = size, p::facet_distance = 0.5,
                          p::cell_radius_edge_ratio = 3, p::cell_size = size);
  const double t0 = now();
  C3t3 c3t3 = CGAL::make_mesh_3<C3t3>(domain, criteria, p::no_perturb(), p::no_exude());
  const double t1 = now();
  if (optimise) {
    CGAL::perturb_mesh_3(c3t3, domain, p::time_limit = 60);
    CGAL::exude_mesh_3(c3t3, p::time_limit = 60);
  }
  const double t2 = now();
  row.seconds = t2 - t0;
  row.seconds_improve = t2 - t1;
  // CGAL's coordinates are index * spacing (the image has no origin or direction).
  const auto to_index = [&](const auto& wp) {
    const auto& q = c3t3.triangulation().geom_traits().construct_point_3_object()(wp);
    return Vec3(q.x() / g.spacing[0], q.y() / g.spacing[1], q.z() / g.spacing[2]);
  };
  std::vector<std::array<Vec3, 4>> tets;
  for (auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c) {
    std::array<Vec3, 4> t;
    for (int k = 0; k < 4; ++k) {
      const Vec3 q = to_index(c->vertex(k)->point());
      t[static_cast<size_t>(k)] = q.cwiseProduct(g.spacing);  // mm for the angles
    }
    tets.push_back(t);
  }
  std::vector<Vec3> boundary;
  std::vector<const void*> seen;
  for (auto f = c3t3.facets_in_complex_begin(); f != c3t3.facets_in_complex_end(); ++f)
    for (int k = 0; k < 4; ++k)
      if (k != f->second) {
        const auto v = f->first->vertex(k);
        seen.push_back(&*v);
      }
  std::sort(seen.begin(), seen.end());
  seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
  for (const void* v : seen)
    boundary.push_back(to_index(static_cast<const Tr::Vertex*>(v)->point()));
  measure(tets, boundary, field, iso, &row);
  return row;
}

Row run_octomesh(const GridField& field, double iso, bool adaptive, bool improve,
                 TetImproveStats* st) {
  Row row;
  row.method = std::string("octomesh tet ") + (adaptive ? "adaptive" : "uniform") +
               (improve ? " + improve" : "");
  TetOptions o;
  o.iso = iso;
  o.adaptive = adaptive;
  const double t0 = now();
  Mesh mesh = tetrahedralize(field, o);
  const double t1 = now();
  if (improve) {
    TetImproveOptions io;
    io.project = isosurface_projector(field, iso);
    *st = improve_tets(mesh, io);
  }
  const double t2 = now();
  row.seconds = t2 - t0;
  row.seconds_improve = t2 - t1;
  std::vector<std::array<Vec3, 4>> tets;
  tets.reserve(mesh.tets.size());
  for (const auto& t : mesh.tets.cells)
    tets.push_back({mesh.points[static_cast<size_t>(t[0])], mesh.points[static_cast<size_t>(t[1])],
                    mesh.points[static_cast<size_t>(t[2])], mesh.points[static_cast<size_t>(t[3])]});
  std::vector<char> on(mesh.points.size(), 0);
  for (const auto& f : boundary_surface(mesh).tris.cells)
    for (std::int32_t v : f) on[static_cast<size_t>(v)] = 1;
  std::vector<Vec3> boundary;
  for (size_t v = 0; v < on.size(); ++v)
    if (on[v]) boundary.push_back(field.geometry().to_index(mesh.points[v]));
  measure(tets, boundary, field, iso, &row);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("tet_bench: CGAL Mesh_3 and octomesh tet on the same image");
  std::string input = "/usr/share/mricron/templates/ch2bet.nii.gz";
  double iso = 60.0, size = 3.0;
  bool skip_cgal = false, skip_adaptive = false;
  app.add_option("input", input, "image (default: Colin27's ch2bet brain)");
  app.add_option("--iso", iso, "isovalue: the solid is value >= iso (default 60)");
  app.add_option("--cgal-size", size, "CGAL facet and cell size, mm (default 3)");
  app.add_flag("--no-cgal", skip_cgal, "octomesh rows only");
  app.add_flag("--no-adaptive", skip_adaptive, "no adaptive octomesh rows");
  CLI11_PARSE(app, argc, argv);
  try {
    const Volume volume = read_volume(input);
    if (volume.values.empty()) throw InputError(input + ": need a scalar image, not labels");
    const VolumeField field(volume);
    std::printf("input %s, iso %g%s\n", input.c_str(), iso,
#ifdef CGAL_LINKED_WITH_TBB
                ", CGAL parallel (TBB)"
#else
                ", CGAL sequential"
#endif
    );
    std::printf("| method | seconds (of which improve) | tets | tets/s | min dihedral | max dihedral "
                "| tets < 10 deg | boundary to iso, mean / max (voxel) | tets/s vs CGAL |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    std::fflush(stdout);
    double cgal_rate = 0.0;
    // Rows are printed as they are measured.
    const auto print = [&](const Row& r) {
      const double rate = r.tets / r.seconds;
      std::printf("| %s | %.2f (%.2f) | %lld | %.0f k | %.2f | %.2f | %.3f %% | %.3f / %.3f | %s |\n",
                  r.method.c_str(), r.seconds, r.seconds_improve, static_cast<long long>(r.tets),
                  rate / 1e3, r.min_dihedral, r.max_dihedral, 100.0 * r.share_under_10,
                  r.mean_distance, r.max_distance,
                  cgal_rate > 0 ? (std::to_string(rate / cgal_rate).substr(0, 5) + "x").c_str()
                                : "-");
      std::fflush(stdout);
    };
    if (!skip_cgal) {
      const Row r = run_cgal(volume, field, iso, size, true);
      cgal_rate = r.tets / r.seconds;
      print(r);
    }
    for (bool adaptive : {false, true}) {
      if (adaptive && skip_adaptive) continue;
      try {
        TetImproveStats st;
        print(run_octomesh(field, iso, adaptive, false, &st));
        print(run_octomesh(field, iso, adaptive, true, &st));
        std::fprintf(stderr,
                     "  improve (%s): %lld moves, %lld boundary moves, %lld edge removals, %lld "
                     "swaps, %lld contractions, bad %lld -> %lld, min dihedral %.3f -> %.3f\n",
                     adaptive ? "adaptive" : "uniform", static_cast<long long>(st.moves),
                     static_cast<long long>(st.boundary_moves),
                     static_cast<long long>(st.edge_removals),
                     static_cast<long long>(st.face_swaps), static_cast<long long>(st.contractions),
                     static_cast<long long>(st.bad_before), static_cast<long long>(st.bad_after),
                     st.min_dihedral_before, st.min_dihedral_after);
      } catch (const std::exception& e) {
        std::printf("| octomesh tet %s | failed: %s |\n", adaptive ? "adaptive" : "uniform",
                    e.what());
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tet_bench: %s\n", e.what());
    return 2;
  }
  return 0;
}
