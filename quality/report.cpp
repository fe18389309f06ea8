#include "quality/report.h"

#include "quality/self_intersection.h"

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <nlohmann/json.hpp>

namespace octomesh {
namespace {

using nlohmann::json;

std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string format(const char* fmt, ...) {
  char buffer[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buffer, sizeof(buffer), fmt, args);
  va_end(args);
  return buffer;
}

const MetricStats* find_metric(const std::vector<MetricStats>& stats, const std::string& name) {
  for (const auto& s : stats) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

void add_problem(std::vector<std::string>& problems, std::int64_t count, const char* what) {
  if (count > 0) problems.push_back(std::to_string(count) + " " + what);
}

json surface_json(const SurfaceCheck& s) {
  return json{{"vertices", s.vertices},
              {"unreferenced_vertices", s.unreferenced_vertices},
              {"faces", s.faces},
              {"triangles", s.triangles},
              {"quads", s.quads},
              {"edges", s.edges},
              {"boundary_edges", s.boundary_edges},
              {"nonmanifold_edges", s.nonmanifold_edges},
              {"nonmanifold_vertices", s.nonmanifold_vertices},
              {"misoriented_edges", s.misoriented_edges},
              {"degenerate_faces", s.degenerate_faces},
              {"components", s.components},
              {"euler_characteristic", s.euler_characteristic},
              {"genus", s.genus},
              {"area", s.area},
              {"enclosed_volume", s.enclosed_volume},
              {"closed_manifold", s.closed_manifold()},
              {"oriented", s.oriented()}};
}

json volume_json(const VolumeCheck& v) {
  return json{{"cells", v.cells},
              {"tetrahedra", v.tets},
              {"hexahedra", v.hexes},
              {"vertices", v.vertices},
              {"inverted", v.inverted},
              {"degenerate_cells", v.degenerate_cells},
              {"overshared_faces", v.overshared_faces},
              {"misoriented_faces", v.misoriented_faces},
              {"hanging_nodes", v.hanging_nodes},
              {"boundary_faces", v.boundary_faces},
              {"interior_faces", v.interior_faces},
              {"tets_by_boundary_faces", v.tets_by_boundary_faces},
              {"hexes_by_boundary_faces", v.hexes_by_boundary_faces},
              {"total_volume", v.total_volume},
              {"conforming", v.conforming()},
              {"valid", v.valid()},
              {"boundary", surface_json(v.boundary)}};
}

json histogram_json(const Histogram& h) {
  return json{
      {"lo", h.lo}, {"hi", h.hi}, {"counts", h.counts}, {"below", h.below}, {"above", h.above}};
}

json metrics_json(const std::vector<MetricStats>& stats) {
  json out = json::object();
  for (const auto& s : stats) {
    out[s.name] = json{{"count", s.count},
                       {"min", s.min},
                       {"mean", s.mean},
                       {"max", s.max},
                       {"histogram", histogram_json(s.histogram)}};
  }
  return out;
}

void metrics_table(std::string& out, const char* title, const std::vector<MetricStats>& stats) {
  if (stats.empty()) return;
  out += format("%-22s %12s %12s %12s %12s\n", title, "count", "min", "mean", "max");
  for (const auto& s : stats) {
    out += format("  %-20s %12lld %12.6g %12.6g %12.6g\n", s.name.c_str(),
                  static_cast<long long>(s.count), s.min, s.mean, s.max);
  }
}

void histogram_text(std::string& out, const char* title, const Histogram& h) {
  std::int64_t peak = std::max(h.below, h.above);
  for (const auto c : h.counts) peak = std::max(peak, c);
  if (peak == 0) return;
  out += std::string(title) + "\n";
  const double width = (h.hi - h.lo) / static_cast<double>(h.counts.size());
  auto bar = [peak](std::int64_t c) {
    return std::string(static_cast<size_t>((c * 40 + peak - 1) / peak), '#');
  };
  if (h.below > 0) {
    out += format("  %17s %10lld %s\n", ("< " + format("%g", h.lo)).c_str(),
                  static_cast<long long>(h.below), bar(h.below).c_str());
  }
  // Bins from the first to the last non-empty one.
  size_t first = h.counts.size(), last = 0;
  for (size_t i = 0; i < h.counts.size(); ++i) {
    if (h.counts[i] > 0) {
      first = std::min(first, i);
      last = i;
    }
  }
  for (size_t i = first; i <= last && i < h.counts.size(); ++i) {
    const double lo = h.lo + width * static_cast<double>(i);
    out += format("  [%7.4g, %7.4g%c %10lld %s\n", lo, lo + width,
                  i + 1 == h.counts.size() ? ']' : ')', static_cast<long long>(h.counts[i]),
                  bar(h.counts[i]).c_str());
  }
  if (h.above > 0) {
    out += format("  %17s %10lld %s\n", ("> " + format("%g", h.hi)).c_str(),
                  static_cast<long long>(h.above), bar(h.above).c_str());
  }
}

void surface_text(std::string& out, const char* title, const SurfaceCheck& s) {
  out += format("%s: %lld vertices, %lld edges, %lld faces (%lld tri, %lld quad), %lld component%s",
                title, static_cast<long long>(s.vertices), static_cast<long long>(s.edges),
                static_cast<long long>(s.faces), static_cast<long long>(s.triangles),
                static_cast<long long>(s.quads), static_cast<long long>(s.components),
                s.components == 1 ? "" : "s");
  out += format(", Euler characteristic %lld", static_cast<long long>(s.euler_characteristic));
  if (s.genus >= 0) out += format(", genus %lld", static_cast<long long>(s.genus));
  out += "\n";
  out += format(
      "  %s, %s; boundary edges %lld, non-manifold edges %lld, non-manifold vertices "
      "%lld, misoriented edges %lld, degenerate faces %lld\n",
      s.closed_manifold() ? "closed manifold" : "NOT a closed manifold",
      s.oriented() ? "oriented" : "NOT oriented", static_cast<long long>(s.boundary_edges),
      static_cast<long long>(s.nonmanifold_edges), static_cast<long long>(s.nonmanifold_vertices),
      static_cast<long long>(s.misoriented_edges), static_cast<long long>(s.degenerate_faces));
  out += format("  area %.6g mm^2, enclosed volume %.6g mm^3\n", s.area, s.enclosed_volume);
}

}  // namespace

QualityReport compute_quality_report(const Mesh& mesh) {
  QualityReport r;
  check_vertex_ids(mesh);
  r.points = static_cast<std::int64_t>(mesh.points.size());
  r.triangles = static_cast<std::int64_t>(mesh.tris.size());
  r.quads = static_cast<std::int64_t>(mesh.quads.size());
  r.tets = static_cast<std::int64_t>(mesh.tets.size());
  r.hexes = static_cast<std::int64_t>(mesh.hexes.size());
  r.has_surface = mesh.has_surface_cells();
  r.has_volume = mesh.has_volume_cells();
  if (r.has_surface) {
    r.surface = check_surface(mesh);
    r.self_intersecting_pairs =
        static_cast<std::int64_t>(find_self_intersections(mesh, 0).pairs);
  }
  if (r.has_volume) r.volume = check_volume(mesh);
  r.metrics = compute_mesh_metrics(mesh);
  if (const MetricStats* d = find_metric(r.metrics.tets, "min_dihedral")) {
    r.tet_min_dihedral = d->histogram;
  }
  for (size_t k = 2; k < r.volume.hexes_by_boundary_faces.size(); ++k) {
    r.hexes_with_2plus_boundary_faces += r.volume.hexes_by_boundary_faces[k];
  }

  auto& p = r.problems;
  if (r.has_volume) {
    const VolumeCheck& v = r.volume;
    add_problem(p, v.inverted, "inverted cells (non-positive Jacobian at a corner, exact)");
    add_problem(p, v.overshared_faces, "faces shared by more than two cells");
    add_problem(p, v.misoriented_faces, "faces with inconsistent orientation");
    add_problem(p, v.hanging_nodes, "hanging nodes (non-conforming T-junctions)");
    add_problem(p, v.boundary.boundary_edges, "open edges on the boundary surface");
    add_problem(p, v.boundary.nonmanifold_edges, "non-manifold edges on the boundary surface");
    add_problem(p, v.boundary.misoriented_edges, "misoriented edges on the boundary surface");
    r.valid = v.valid();
  } else if (r.has_surface) {
    const SurfaceCheck& s = r.surface;
    add_problem(p, s.boundary_edges, "boundary (open) edges");
    add_problem(p, s.nonmanifold_edges, "non-manifold edges");
    add_problem(p, s.nonmanifold_vertices, "non-manifold vertices");
    add_problem(p, s.misoriented_edges, "misoriented edges");
    add_problem(p, s.degenerate_faces, "degenerate (zero-area) faces");
    add_problem(p, r.self_intersecting_pairs, "self-intersecting face pairs (exact)");
    const bool inside_out = s.closed_manifold() && s.oriented() && s.enclosed_volume <= 0;
    if (inside_out) p.push_back("inside out: the closed surface encloses a non-positive volume");
    r.valid = s.closed_manifold() && s.oriented() && s.degenerate_faces == 0 &&
              r.self_intersecting_pairs == 0 && !inside_out;
  } else {
    p.push_back("the mesh has no cells");
  }
  return r;
}

nlohmann::json to_json(const QualityReport& r) {
  json out{{"points", r.points},
           {"cells",
            {{"triangles", r.triangles},
             {"quads", r.quads},
             {"tetrahedra", r.tets},
             {"hexahedra", r.hexes}}},
           {"valid", r.valid},
           {"problems", r.problems}};
  if (r.has_surface) {
    out["surface"] = surface_json(r.surface);
    out["surface"]["self_intersecting_pairs"] = r.self_intersecting_pairs;
  }
  if (r.has_volume) out["volume"] = volume_json(r.volume);
  json metrics = json::object();
  if (!r.metrics.triangles.empty()) metrics["triangle"] = metrics_json(r.metrics.triangles);
  if (!r.metrics.quads.empty()) metrics["quad"] = metrics_json(r.metrics.quads);
  if (!r.metrics.tets.empty()) metrics["tetrahedron"] = metrics_json(r.metrics.tets);
  if (!r.metrics.hexes.empty()) metrics["hexahedron"] = metrics_json(r.metrics.hexes);
  out["metrics"] = metrics;
  if (r.tets > 0) out["tet_min_dihedral_histogram"] = histogram_json(r.tet_min_dihedral);
  if (r.hexes > 0) out["hexes_with_2plus_boundary_faces"] = r.hexes_with_2plus_boundary_faces;
  return out;
}

std::string to_text(const QualityReport& r) {
  std::string out;
  out += format("mesh: %lld points, %lld triangles, %lld quads, %lld tetrahedra, %lld hexahedra\n",
                static_cast<long long>(r.points), static_cast<long long>(r.triangles),
                static_cast<long long>(r.quads), static_cast<long long>(r.tets),
                static_cast<long long>(r.hexes));
  out += std::string("valid: ") + (r.valid ? "yes" : "NO") + "\n";
  for (const auto& problem : r.problems) out += "  problem: " + problem + "\n";
  if (r.has_volume) {
    const VolumeCheck& v = r.volume;
    out += format(
        "volume: %lld cells, total volume %.6g mm^3, %lld boundary faces, %lld interior "
        "faces\n",
        static_cast<long long>(v.cells), v.total_volume, static_cast<long long>(v.boundary_faces),
        static_cast<long long>(v.interior_faces));
    out += format(
        "  inverted %lld (of which flat %lld), overshared faces %lld, misoriented faces "
        "%lld, hanging nodes %lld: %s\n",
        static_cast<long long>(v.inverted), static_cast<long long>(v.degenerate_cells),
        static_cast<long long>(v.overshared_faces), static_cast<long long>(v.misoriented_faces),
        static_cast<long long>(v.hanging_nodes), v.conforming() ? "conforming" : "NOT conforming");
    if (r.hexes > 0) {
      out += format("  hexahedra with 2 or more boundary faces: %lld\n",
                    static_cast<long long>(r.hexes_with_2plus_boundary_faces));
    }
    surface_text(out, "boundary", v.boundary);
  }
  if (r.has_surface) surface_text(out, "surface", r.surface);
  metrics_table(out, "triangles", r.metrics.triangles);
  metrics_table(out, "quads", r.metrics.quads);
  metrics_table(out, "tetrahedra", r.metrics.tets);
  metrics_table(out, "hexahedra", r.metrics.hexes);
  if (r.tets > 0)
    histogram_text(out, "tetrahedra: minimum dihedral angle (degrees)", r.tet_min_dihedral);
  if (const MetricStats* sj = find_metric(r.metrics.hexes, "scaled_jacobian")) {
    histogram_text(out, "hexahedra: scaled Jacobian", sj->histogram);
  }
  return out;
}

}  // namespace octomesh
