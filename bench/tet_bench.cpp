// tet_bench: tetrahedral meshes of one image by CGAL Mesh_3 and by octomesh, side by side in one
// run (tracker issue #4). Two inputs, each run alone (`--input mask` or `--input aal`):
//
// mask: the region value >= iso of a scalar image (default Colin27's ch2bet, iso 60). CGAL: the
// gray-image domain of the same samples (trilinear interpolation, inside value > iso). octomesh:
// tetrahedralize (uniform voxel grid and adaptive octree) then improve_tets with the boundary flow
// onto the isosurface, with the options of `octomesh tet`. Boundary distance: of the boundary
// vertices to the isosurface of the trilinear interpolant, in voxels, by isosurface_distance (the
// measure of `octomesh tet --report`'s boundary_distance), with the count beyond 0.5 voxel.
//
// aal: every label region of a label image (default the AAL atlas, 116 labels). CGAL: the
// labeled-image domain (Labeled_mesh_domain_3::create_labeled_image_mesh_domain, labels
// interpolated as CGAL does, background 0 outside). octomesh: tetrahedralize_labels then
// improve_tets with label_improve_options(surface) (interface and boundary vertices sliding
// within their sheet of the label surface), as `octomesh tet --labels` runs them;
// --fixed-interfaces: with label_improve_options() (the label surface's vertices fixed).
// Interface distance: for every vertex of a face between two materials (or a material and the
// outside) and that face's label pair {a, b}, the distance (voxels) to the nearest place where a
// voxel of label a touches one of label b (a common face, edge or corner of the two voxel cubes;
// outside the image = 0), searched within 3 voxels (farther counts as 3).
//
// Both: CGAL criteria of ../shared/ANCHORS.md (facet angle 30, facet size, facet distance 0.5
// mm, radius-edge 3, cell size; --cgal-size, default 3 mm), make_mesh_3 then perturb_mesh_3 and
// exude_mesh_3 with time limits (--cgal-time, default 60 s each; timed apart), Parallel_tag when
// CGAL is built with TBB. Not timed: reading the image, building CGAL's Image_3, the
// measurements. Printed per method: wall seconds (of which improvement), process CPU seconds
// (all threads: more meaningful on a loaded machine), tets, tets per wall second and per CPU
// second, min and max dihedral angle, share of tets under 10 degrees, boundary (interface)
// distance mean and max, and tets per second against CGAL's (wall and CPU).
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
#include <ctime>
#include <string>
#include <vector>

#include "common/errors.h"
#include "hexmesh/hexahedralize.h"
#include "mesh/mesh.h"
#include "quality/metrics.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tetmesh/label_tets.h"
#include "tetmesh/tet_improve_options.h"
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
// Process CPU time, all threads.
double cpu_now() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

struct Row {
  std::string method;
  double seconds = 0, seconds_improve = 0, cpu = 0;
  std::int64_t tets = 0;
  double min_dihedral = 0, max_dihedral = 0, share_under_10 = 0;
  double mean_distance = 0, max_distance = 0;
  std::int64_t beyond_half = 0;  // boundary (interface) vertices farther than 0.5 voxel
};

// Min / max dihedral angle and the share under 10 degrees of tets given by corner positions (mm).
void measure_tets(const std::vector<std::array<Vec3, 4>>& tets, Row* row) {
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
}

// Boundary vertices (index coordinates) to the isosurface, in voxels: isosurface_distance of
// hexmesh/hexahedralize.h, the measure `octomesh tet --report` writes as boundary_distance (the
// distance to a point found on the trilinear isosurface: an upper bound of the true distance).
// The first-order estimate |f - iso| / |grad f| used before is no bound: on ch2bet's uniform tets
// before improvement it gave max 1.86 voxel (109 beyond 0.5) where this gives 0.80 (205 beyond):
// larger where the interpolant's gradient is small, smaller elsewhere.
void measure_iso(const std::vector<Vec3>& boundary, const GridField& field, double iso, Row* row) {
  const SurfaceDistance distance = isosurface_distance(field, iso);
  const GridGeometry& g = field.geometry();
  const double voxel = g.spacing.minCoeff();
  double sum = 0, worst = 0;
  std::int64_t beyond = 0;
  for (const Vec3& p : boundary) {
    const double d = distance(g.to_physical(p)) / voxel;
    sum += d;
    worst = std::max(worst, d);
    beyond += d > 0.5;
  }
  row->mean_distance = boundary.empty() ? 0.0 : sum / boundary.size();
  row->max_distance = worst;
  row->beyond_half = beyond;
}

// A vertex (index coordinates) of a face between labels a and b (0: background or outside).
struct PairVertex {
  Vec3 at;
  std::int32_t a = 0, b = 0;
};

// Distance (voxels) from p to the nearest place where a voxel of label a touches one of label b
// (the intersection of the two closed voxel cubes of two 26-neighbours: a face, an edge or a
// corner; labels that touch across a diagonal only have an interface there too), within kSearch
// voxels (kSearch when none).
constexpr int kSearch = 3;
double label_pair_distance(const Volume& labels, const PairVertex& v) {
  const Index3& n = labels.geometry.dims;
  const auto lab = [&](std::int64_t i, std::int64_t j, std::int64_t k) -> std::int32_t {
    if (i < 0 || j < 0 || k < 0 || i >= n[0] || j >= n[1] || k >= n[2]) return 0;
    return labels.labels[static_cast<size_t>(i + n[0] * (j + n[1] * k))];
  };
  std::int64_t c[3];
  for (int a = 0; a < 3; ++a) c[a] = static_cast<std::int64_t>(std::floor(v.at[a]));
  double best = kSearch;
  for (std::int64_t k = c[2] - kSearch; k <= c[2] + kSearch + 1; ++k)
    for (std::int64_t j = c[1] - kSearch; j <= c[1] + kSearch + 1; ++j)
      for (std::int64_t i = c[0] - kSearch; i <= c[0] + kSearch + 1; ++i) {
        if (lab(i, j, k) != v.a) continue;
        const std::int64_t at[3] = {i, j, k};
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              if ((dx == 0 && dy == 0 && dz == 0) || lab(i + dx, j + dy, k + dz) != v.b) continue;
              // The two cubes [at - 1/2, at + 1/2] and [at + d - 1/2, at + d + 1/2] meet in the
              // box [at + max(d, 0) - 1/2, at + min(d, 0) + 1/2].
              const int d[3] = {dx, dy, dz};
              double d2 = 0;
              for (int e = 0; e < 3; ++e) {
                const double lo = static_cast<double>(at[e] + std::max(d[e], 0)) - 0.5;
                const double hi = static_cast<double>(at[e] + std::min(d[e], 0)) + 0.5;
                const double out = std::max({lo - v.at[e], v.at[e] - hi, 0.0});
                d2 += out * out;
              }
              best = std::min(best, std::sqrt(d2));
            }
      }
  return best;
}

void measure_labels(const std::vector<PairVertex>& vertices, const Volume& labels, Row* row) {
  double sum = 0, worst = 0;
  std::int64_t beyond = 0;
  for (const PairVertex& v : vertices) {
    const double d = label_pair_distance(labels, v);
    sum += d;
    worst = std::max(worst, d);
    beyond += d > 0.5;
  }
  row->mean_distance = vertices.empty() ? 0.0 : sum / vertices.size();
  row->max_distance = worst;
  row->beyond_half = beyond;
}

// CGAL's image of the samples (float values, or int32 labels).
CGAL::Image_3 cgal_image(const Volume& volume) {
  const auto& g = volume.geometry;
  const bool labels = volume.is_labels();
  _image* im = _createImage(static_cast<std::size_t>(g.dims[0]), static_cast<std::size_t>(g.dims[1]),
                            static_cast<std::size_t>(g.dims[2]), 1, g.spacing[0], g.spacing[1],
                            g.spacing[2], 4, labels ? WK_FIXED : WK_FLOAT, SGN_SIGNED);
  if (labels)
    std::copy(volume.labels.begin(), volume.labels.end(), static_cast<std::int32_t*>(im->data));
  else
    std::copy(volume.values.begin(), volume.values.end(), static_cast<float*>(im->data));
  return CGAL::Image_3(im);
}

struct CgalSettings {
  double size = 3.0;
  double time_limit = 60.0;
};

// Mesh, perturb, exude, then the tets and the surface facets' vertices with their label pairs
// (index coordinates).
Row run_cgal(const Volume& volume, const Domain& domain, const CgalSettings& cs,
             std::vector<PairVertex>* surface) {
  Row row;
  row.method = "CGAL Mesh_3 " + std::to_string(cs.size).substr(0, 3) + " mm + perturb + exude";
  const auto& g = volume.geometry;
  namespace p = CGAL::parameters;
  const Criteria criteria(p::facet_angle = 30, p::facet_size = cs.size, p::facet_distance = 0.5,
                          p::cell_radius_edge_ratio = 3, p::cell_size = cs.size);
  const double t0 = now(), c0 = cpu_now();
  C3t3 c3t3 = CGAL::make_mesh_3<C3t3>(domain, criteria, p::no_perturb(), p::no_exude());
  const double t1 = now();
  CGAL::perturb_mesh_3(c3t3, domain, p::time_limit = cs.time_limit);
  CGAL::exude_mesh_3(c3t3, p::time_limit = cs.time_limit);
  const double t2 = now();
  row.cpu = cpu_now() - c0;
  row.seconds = t2 - t0;
  row.seconds_improve = t2 - t1;
  // CGAL's coordinates are index * spacing (the image has no origin or direction).
  const auto mm = [&](const auto& wp) {
    const auto& q = c3t3.triangulation().geom_traits().construct_point_3_object()(wp);
    return Vec3(q.x(), q.y(), q.z());
  };
  std::vector<std::array<Vec3, 4>> tets;
  for (auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c) {
    std::array<Vec3, 4> t;
    for (int k = 0; k < 4; ++k) t[static_cast<size_t>(k)] = mm(c->vertex(k)->point());
    tets.push_back(t);
  }
  measure_tets(tets, &row);
  // Each surface facet's vertices, once per (vertex, label pair).
  std::vector<std::pair<std::array<std::int64_t, 3>, const void*>> seen;
  for (auto f = c3t3.facets_in_complex_begin(); f != c3t3.facets_in_complex_end(); ++f) {
    std::int64_t a = f->first->subdomain_index();
    std::int64_t b = f->first->neighbor(f->second)->subdomain_index();
    if (a > b) std::swap(a, b);
    for (int k = 0; k < 4; ++k)
      if (k != f->second) seen.push_back({{a, b, 0}, &*f->first->vertex(k)});
  }
  std::sort(seen.begin(), seen.end());
  seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
  for (const auto& [pair, v] : seen) {
    const Vec3 q = mm(static_cast<const Tr::Vertex*>(v)->point());
    surface->push_back({q.cwiseQuotient(g.spacing), static_cast<std::int32_t>(pair[0]),
                        static_cast<std::int32_t>(pair[1])});
  }
  return row;
}

std::vector<std::array<Vec3, 4>> tet_corners(const Mesh& mesh) {
  std::vector<std::array<Vec3, 4>> tets;
  tets.reserve(mesh.tets.size());
  for (const auto& t : mesh.tets.cells)
    tets.push_back({mesh.points[static_cast<size_t>(t[0])], mesh.points[static_cast<size_t>(t[1])],
                    mesh.points[static_cast<size_t>(t[2])], mesh.points[static_cast<size_t>(t[3])]});
  return tets;
}

Row run_octomesh(const GridField& field, double iso, bool adaptive, bool improve,
                 TetImproveStats* st) {
  Row row;
  row.method = std::string("octomesh tet ") + (adaptive ? "adaptive" : "uniform") +
               (improve ? " + improve" : "");
  TetOptions o;
  o.iso = iso;
  o.adaptive = adaptive;
  const double t0 = now(), c0 = cpu_now();
  Mesh mesh = tetrahedralize(field, o);
  const double t1 = now();
  if (improve) {
    // The options of `octomesh tet` inside an isosurface (tetmesh/tet_improve_options.h).
    *st = improve_tets(mesh, tet_improve_options(field, o));
  }
  const double t2 = now();
  row.cpu = cpu_now() - c0;
  row.seconds = t2 - t0;
  row.seconds_improve = t2 - t1;
  measure_tets(tet_corners(mesh), &row);
  std::vector<char> on(mesh.points.size(), 0);
  for (const auto& f : boundary_surface(mesh).tris.cells)
    for (std::int32_t v : f) on[static_cast<size_t>(v)] = 1;
  std::vector<Vec3> boundary;
  for (size_t v = 0; v < on.size(); ++v)
    if (on[v]) boundary.push_back(field.geometry().to_index(mesh.points[v]));
  measure_iso(boundary, field, iso, &row);
  return row;
}

// octomesh tet --labels: the label tets, then (improve) improve_tets as run_tet_labels does
// (fixed: with the label surface's vertices fixed). The label surface's points keep their ids
// unless contracted (they are not: only interior edges are contracted), which point_map checks.
Row run_octomesh_labels(const Volume& volume, bool improve, bool fixed, TetImproveStats* st) {
  Row row;
  row.method = std::string("octomesh tet --labels") +
               (improve ? (fixed ? " + improve, interfaces fixed" : " + improve") : "");
  Mesh surface;
  const double t0 = now(), c0 = cpu_now();
  Mesh mesh = tetrahedralize_labels(volume, {}, nullptr, &surface);
  const double t1 = now();
  if (improve)
    *st = improve_tets(mesh, fixed ? label_improve_options() : label_improve_options(surface));
  const double t2 = now();
  row.cpu = cpu_now() - c0;
  row.seconds = t2 - t0;
  row.seconds_improve = t2 - t1;
  measure_tets(tet_corners(mesh), &row);
  const std::vector<std::int32_t>* map = improve && !st->point_map.empty() ? &st->point_map : nullptr;
  std::vector<std::pair<std::array<std::int32_t, 3>, std::int32_t>> seen;
  for (size_t t = 0; t < surface.tris.size(); ++t) {
    std::int32_t a = surface.tris.material[t], b = std::max(surface.tris.other_material[t], 0);
    if (a > b) std::swap(a, b);
    for (std::int32_t v : surface.tris.cells[t]) {
      const std::int32_t id = map ? (*map)[static_cast<size_t>(v)] : v;
      if (id < 0) throw MeshingError("tet_bench: a label-surface vertex was contracted");
      seen.push_back({{a, b, 0}, id});
    }
  }
  std::sort(seen.begin(), seen.end());
  seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
  std::vector<PairVertex> vertices;
  for (const auto& [pair, id] : seen)
    vertices.push_back({volume.geometry.to_index(mesh.points[static_cast<size_t>(id)]), pair[0],
                        pair[1]});
  measure_labels(vertices, volume, &row);
  return row;
}

void print_improve(const char* what, const TetImproveStats& st) {
  std::fprintf(stderr,
               "  improve (%s): %lld moves, %lld boundary moves, %lld edge removals, %lld swaps, "
               "%lld contractions, bad %lld -> %lld, min dihedral %.3f -> %.3f\n",
               what, static_cast<long long>(st.moves), static_cast<long long>(st.boundary_moves),
               static_cast<long long>(st.edge_removals), static_cast<long long>(st.face_swaps),
               static_cast<long long>(st.contractions), static_cast<long long>(st.bad_before),
               static_cast<long long>(st.bad_after), st.min_dihedral_before,
               st.min_dihedral_after);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("tet_bench: CGAL Mesh_3 and octomesh tet on the same image");
  std::string kind = "mask", input;
  double iso = 60.0;
  CgalSettings cs;
  bool skip_cgal = false, skip_adaptive = false, skip_improve = false, fixed_interfaces = false;
  app.add_option("--input", kind,
                 "mask: the region value >= iso of a scalar image; aal: every label region of a "
                 "label image (default mask)")
      ->check(CLI::IsMember({"mask", "aal"}));
  app.add_option("image", input,
                 "image (default: Colin27's ch2bet brain for mask, the AAL atlas for aal)");
  app.add_option("--iso", iso, "mask: isovalue, the solid is value >= iso (default 60)");
  app.add_option("--cgal-size", cs.size, "CGAL facet and cell size, mm (default 3)");
  app.add_option("--cgal-time", cs.time_limit,
                 "time limit of CGAL's perturb and of its exude, seconds each (default 60)");
  app.add_flag("--no-cgal", skip_cgal, "octomesh rows only");
  app.add_flag("--no-adaptive", skip_adaptive, "mask: no adaptive octomesh rows");
  app.add_flag("--no-improve", skip_improve, "no octomesh rows with improvement");
  app.add_flag("--fixed-interfaces", fixed_interfaces,
               "aal: improve with the label surface's vertices fixed (label_improve_options())");
  CLI11_PARSE(app, argc, argv);
  const bool labels = kind == "aal";
  if (input.empty())
    input = std::string("/usr/share/mricron/templates/") + (labels ? "aal.nii.gz" : "ch2bet.nii.gz");
  try {
    VolumeReadOptions ro;
    ro.labels = labels;
    const Volume volume = read_volume(input, ro);
    if (!labels && volume.values.empty())
      throw InputError(input + ": need a scalar image, not labels");
    if (labels && !volume.is_labels()) throw InputError(input + ": need a label image");
    std::printf("input %s (%s)", input.c_str(), kind.c_str());
    if (!labels) std::printf(", iso %g", iso);
    std::printf(", CGAL size %g mm, perturb/exude limits %g s%s\n", cs.size, cs.time_limit,
#ifdef CGAL_LINKED_WITH_TBB
                ", CGAL parallel (TBB)"
#else
                ", CGAL sequential"
#endif
    );
    std::printf("| method | seconds (of which improve) | CPU s | tets | tets/s | tets/CPU s | min "
                "dihedral | max dihedral | tets < 10 deg | %s, mean / max (voxel), beyond 0.5 | "
                "tets/s vs "
                "CGAL (wall / CPU) |\n",
                labels ? "boundary + interfaces to the voxel faces of their label pair"
                       : "boundary to iso");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::fflush(stdout);
    double cgal_rate = 0.0, cgal_cpu_rate = 0.0;
    // Rows are printed as they are measured.
    const auto print = [&](const Row& r) {
      const double rate = r.tets / r.seconds, cpu_rate = r.tets / std::max(r.cpu, 1e-9);
      const std::string vs =
          cgal_rate > 0 ? std::to_string(rate / cgal_rate).substr(0, 5) + "x / " +
                              std::to_string(cpu_rate / cgal_cpu_rate).substr(0, 5) + "x"
                        : "-";
      std::printf("| %s | %.2f (%.2f) | %.2f | %lld | %.0f k | %.0f k | %.2f | %.2f | %.3f %% | "
                  "%.3f / %.3f, %lld | %s |\n",
                  r.method.c_str(), r.seconds, r.seconds_improve, r.cpu,
                  static_cast<long long>(r.tets), rate / 1e3, cpu_rate / 1e3, r.min_dihedral,
                  r.max_dihedral, 100.0 * r.share_under_10, r.mean_distance, r.max_distance,
                  static_cast<long long>(r.beyond_half), vs.c_str());
      std::fflush(stdout);
    };
    if (!skip_cgal) {
      const CGAL::Image_3 image = cgal_image(volume);
      namespace p = CGAL::parameters;
      std::vector<PairVertex> surface;
      Row r;
      if (labels) {
        const Domain domain =
            Domain::create_labeled_image_mesh_domain(image, p::value_outside = 0);
        r = run_cgal(volume, domain, cs, &surface);
        measure_labels(surface, volume, &r);
      } else {
        const Domain domain = Domain::create_gray_image_mesh_domain(
            image, p::iso_value = static_cast<float>(iso), p::value_outside = 0.0f);
        r = run_cgal(volume, domain, cs, &surface);
        std::vector<Vec3> boundary;
        for (const PairVertex& v : surface) boundary.push_back(v.at);
        std::sort(boundary.begin(), boundary.end(), [](const Vec3& x, const Vec3& y) {
          return std::lexicographical_compare(x.data(), x.data() + 3, y.data(), y.data() + 3);
        });
        boundary.erase(std::unique(boundary.begin(), boundary.end()), boundary.end());
        measure_iso(boundary, VolumeField(volume), iso, &r);
      }
      cgal_rate = r.tets / r.seconds;
      cgal_cpu_rate = r.tets / std::max(r.cpu, 1e-9);
      print(r);
    }
    if (labels) {
      for (bool improve : {false, true}) {
        if (improve && skip_improve) continue;
        TetImproveStats st;
        print(run_octomesh_labels(volume, improve, fixed_interfaces, &st));
        if (improve) print_improve("labels", st);
      }
      return 0;
    }
    const VolumeField field(volume);
    for (bool adaptive : {false, true}) {
      if (adaptive && skip_adaptive) continue;
      try {
        TetImproveStats st;
        print(run_octomesh(field, iso, adaptive, false, &st));
        if (skip_improve) continue;
        print(run_octomesh(field, iso, adaptive, true, &st));
        print_improve(adaptive ? "adaptive" : "uniform", st);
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
