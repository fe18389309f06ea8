#include "quality/tet_improve.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "quality/metrics.h"
#include "quality/predicates.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

using Tet = std::array<std::int32_t, 4>;

std::array<Vec3, 4> corners(const Mesh& m, const Tet& t) {
  return {m.points[static_cast<size_t>(t[0])], m.points[static_cast<size_t>(t[1])],
          m.points[static_cast<size_t>(t[2])], m.points[static_cast<size_t>(t[3])]};
}

// Mean ratio of a tet, or -infinity when it is not strictly positive (exact).
double checked_quality(const Mesh& m, const Tet& t) {
  const auto p = corners(m, t);
  if (orient3d(p[0], p[1], p[2], p[3]) <= 0) return -std::numeric_limits<double>::infinity();
  // Joe-Liu mean ratio, as in tet_metrics: 12 (3 |V|)^(2/3) / sum of squared edge lengths.
  const double v = std::abs(tet_volume(p[0], p[1], p[2], p[3]));
  double l2 = 0.0;
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) l2 += (p[a] - p[b]).squaredNorm();
  return l2 > 0.0 ? 12.0 * std::cbrt(9.0 * v * v) / l2 : 0.0;
}

void global_minima(const Mesh& m, double* mean_ratio, double* dihedral) {
  *mean_ratio = std::numeric_limits<double>::infinity();
  *dihedral = 180.0;
  for (const Tet& t : m.tets.cells) {
    const TetMetrics q = tet_metrics(corners(m, t));
    *mean_ratio = std::min(*mean_ratio, q.mean_ratio);
    *dihedral = std::min(*dihedral, q.min_dihedral);
  }
  if (m.tets.empty()) *mean_ratio = 0.0;
}

// Vertices on a boundary face of the tets (faces in one tet), plus tagged ones: never moved.
std::vector<char> fixed_vertices(const Mesh& mesh) {
  std::vector<char> fixed(mesh.points.size(), 0);
  Mesh tets_only;
  tets_only.points = mesh.points;
  tets_only.tets = mesh.tets;
  const Mesh boundary = boundary_surface(tets_only);
  for (const auto& f : boundary.tris.cells)
    for (std::int32_t v : f) fixed[static_cast<size_t>(v)] = 1;
  for (size_t v = 0; v < mesh.point_tags.size() && v < fixed.size(); ++v)
    if (mesh.point_tags[v] & (kTagBoundary | kTagInterface | kTagFeature)) fixed[v] = 1;
  return fixed;
}

}  // namespace

TetImproveStats improve_tets(Mesh& mesh, const TetImproveOptions& options) {
  check_vertex_ids(mesh);
  TetImproveStats stats;
  global_minima(mesh, &stats.min_mean_ratio_before, &stats.min_dihedral_before);
  const std::vector<char> fixed = fixed_vertices(mesh);
  // Vertex -> incident tets (CSR).
  const size_t n = mesh.points.size();
  std::vector<std::int64_t> start(n + 1, 0);
  for (const Tet& t : mesh.tets.cells)
    for (std::int32_t v : t) ++start[static_cast<size_t>(v) + 1];
  for (size_t v = 0; v < n; ++v) start[v + 1] += start[v];
  std::vector<std::int32_t> incident(static_cast<size_t>(start[n]));
  std::vector<std::int64_t> fill(start.begin(), start.end() - 1);
  for (size_t t = 0; t < mesh.tets.size(); ++t)
    for (std::int32_t v : mesh.tets.cells[t])
      incident[static_cast<size_t>(fill[static_cast<size_t>(v)]++)] = static_cast<std::int32_t>(t);

  // The quality of every tet, kept up to date as vertices move.
  std::vector<double> quality(mesh.tets.size());
  tbb::parallel_for(size_t{0}, mesh.tets.size(),
                    [&](size_t t) { quality[t] = checked_quality(mesh, mesh.tets.cells[t]); });
  std::vector<double> trial;
  for (int pass = 0; pass < options.smoothing_passes; ++pass) {
    std::int64_t moved_this_pass = 0;
    for (size_t v = 0; v < n; ++v) {
      if (fixed[v] || start[v] == start[v + 1]) continue;
      double worst = std::numeric_limits<double>::infinity();
      for (std::int64_t k = start[v]; k < start[v + 1]; ++k)
        worst = std::min(worst, quality[static_cast<size_t>(incident[static_cast<size_t>(k)])]);
      if (worst >= options.good_enough) continue;
      Vec3 centre = Vec3::Zero();
      double weight = 0.0;
      for (std::int64_t k = start[v]; k < start[v + 1]; ++k) {
        const Tet& t = mesh.tets.cells[static_cast<size_t>(incident[static_cast<size_t>(k)])];
        const auto p = corners(mesh, t);
        const double vol = std::max(tet_volume(p[0], p[1], p[2], p[3]), 0.0);
        // The mass centre of the tet star: the centroid of each tet weighted by its volume.
        centre += vol * 0.25 * (p[0] + p[1] + p[2] + p[3]);
        weight += vol;
      }
      if (weight <= 0.0) continue;
      centre /= weight;
      const Vec3 old = mesh.points[v];
      bool kept = false;
      double step = options.step;
      for (int attempt = 0; attempt < 3 && !kept; ++attempt, step *= 0.5) {
        mesh.points[v] = old + step * (centre - old);
        trial.clear();
        double now = std::numeric_limits<double>::infinity();
        for (std::int64_t k = start[v]; k < start[v + 1] && now > worst; ++k) {
          trial.push_back(checked_quality(
              mesh, mesh.tets.cells[static_cast<size_t>(incident[static_cast<size_t>(k)])]));
          now = std::min(now, trial.back());
        }
        kept = now > worst;
      }
      if (kept) {
        for (std::int64_t k = start[v]; k < start[v + 1]; ++k)
          quality[static_cast<size_t>(incident[static_cast<size_t>(k)])] =
              trial[static_cast<size_t>(k - start[v])];
        ++stats.moves;
        ++moved_this_pass;
      } else {
        mesh.points[v] = old;
        ++stats.refused;
      }
    }
    if (moved_this_pass == 0) break;
  }
  global_minima(mesh, &stats.min_mean_ratio_after, &stats.min_dihedral_after);
  return stats;
}

}  // namespace octomesh
