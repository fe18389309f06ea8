#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <vector>

#include <Eigen/Geometry>

#include "apps/report.h"
#include "apps/tet_labels.h"
#include "common/errors.h"
#include "common/progress.h"
#include "contour/labels_dc.h"
#include "quality/report.h"
#include "quality/tet_improve.h"
#include "tetmesh/label_tets.h"

namespace octomesh {

namespace {

// Per label: tet volume, voxel volume, deviation; returns the largest deviation.
double label_volumes(const Mesh& mesh, const Volume& volume, nlohmann::json& out,
                     std::int32_t* worst_label) {
  std::map<std::int32_t, double> tets, voxels;
  for (size_t t = 0; t < mesh.tets.size(); ++t) {
    const auto& c = mesh.tets.cells[t];
    const Vec3& a = mesh.points[static_cast<size_t>(c[0])];
    tets[mesh.tets.material[t]] += (mesh.points[static_cast<size_t>(c[1])] - a)
                                       .cross(mesh.points[static_cast<size_t>(c[2])] - a)
                                       .dot(mesh.points[static_cast<size_t>(c[3])] - a) /
                                   6.0;
  }
  const double voxel = std::fabs(volume.geometry.spacing.prod());
  for (std::int32_t l : volume.labels)
    if (tets.count(l)) voxels[l] += voxel;
  double worst = 0.0;
  out = nlohmann::json::array();
  for (const auto& [label, v] : tets) {
    const double vox = voxels[label];
    const double dev = vox > 0.0 ? v / vox - 1.0 : 0.0;
    if (std::fabs(dev) > std::fabs(worst)) {
      worst = dev;
      *worst_label = label;
    }
    out.push_back({{"label", label}, {"volume_mm3", v}, {"voxel_volume_mm3", vox},
                   {"deviation", dev}});
  }
  return worst;
}

}  // namespace

void run_tet_labels(const TetLabelsRun& run, Report& report) {
  LoadedInput input = [&] {
    PhaseTimer t(report, "read");
    return load_input(run.input);
  }();
  check_labels(input);
  LabelTetOptions options;
  options.labels = selected_labels(input, run.input);
  report.json()["input"] = input.description;
  Mesh mesh, surface;
  LabelTetStats stats;
  {
    PhaseTimer t(report, "tetrahedralize");
    mesh = tetrahedralize_labels(input.volume, options, &stats,
                                 run.improve && run.move_interfaces ? &surface : nullptr);
  }
  std::vector<std::int32_t> labels = mesh.tets.material;
  std::sort(labels.begin(), labels.end());
  labels.erase(std::unique(labels.begin(), labels.end()), labels.end());
  report.json()["parameters"] = {
      {"labels", labels}, {"improve", run.improve}, {"move_interfaces", run.move_interfaces}};
  report.json()["tetrahedralize"] = {{"tets", stats.tets},
                                     {"points", stats.points},
                                     {"surface_points", stats.surface_points},
                                     {"surface_triangles", stats.surface_triangles},
                                     {"interface_triangles", stats.interface_triangles},
                                     {"boundary_triangles", stats.boundary_triangles},
                                     {"cone_cells", stats.cone_cells},
                                     {"tet_cells", stats.tet_cells},
                                     {"plain_cells", stats.plain_cells},
                                     {"apex_fans", stats.apex_fans},
                                     {"added_points", stats.added_points},
                                     {"non_positive_tets", stats.non_positive_tets},
                                     {"seconds_contour", stats.seconds_contour},
                                     {"seconds_tets", stats.seconds_tets}};
  if (run.improve) {
    PhaseTimer t(report, "improve");
    // The label options (tetmesh/label_tets.h): the tets under 15 degrees are worked on; the
    // interface and boundary vertices slide within their sheet of the label surface (junctions
    // stay; all of them stay with --fixed-interfaces) and no operation joins two materials, so
    // the surface keeps its triangles.
    const std::clock_t cpu0 = std::clock();
    const TetImproveOptions improve =
        run.move_interfaces ? label_improve_options(surface) : label_improve_options();
    surface = Mesh();  // the projector holds its own copy
    const TetImproveStats s = improve_tets(mesh, improve);
    const double cpu_seconds = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
    report.json()["improve"] = {{"moves", s.moves},
                                {"boundary_moves", s.boundary_moves},
                                {"edge_removals", s.edge_removals},
                                {"face_swaps", s.face_swaps},
                                {"contractions", s.contractions},
                                {"rounds", s.rounds},
                                {"tets_before", s.tets_before},
                                {"tets_after", s.tets_after},
                                {"bad_before", s.bad_before},
                                {"bad_after", s.bad_after},
                                {"min_mean_ratio_before", s.min_mean_ratio_before},
                                {"min_mean_ratio_after", s.min_mean_ratio_after},
                                {"min_dihedral_before", s.min_dihedral_before},
                                {"min_dihedral_after", s.min_dihedral_after},
                                // Process CPU time of the improvement (all threads).
                                {"cpu_seconds", cpu_seconds}};
  }
  {
    PhaseTimer t(report, "quality");
    const QualityReport q = compute_quality_report(mesh);
    report.json()["quality"] = to_json(q);
    std::int32_t worst_label = 0;
    const double worst = label_volumes(mesh, input.volume, report.json()["labels"], &worst_label);
    report.json()["worst_volume_deviation"] = {{"label", worst_label}, {"deviation", worst}};
  }
  write_in_frame(mesh, input.geometry(), run.frame, run.output, report);
  report.json()["counts"] = {{"points", mesh.points.size()},
                             {"tets", mesh.tets.size()},
                             {"labels", labels.size()}};
  report.write(run.report_path);
  if (!progress_quiet()) {
    std::fprintf(stderr, "octomesh tet: %zu labels, %zu points, %zu tets -> %s\n", labels.size(),
                 mesh.points.size(), mesh.tets.size(), run.output.c_str());
  }
}

}  // namespace octomesh
