#include "mesh/mesh_utils.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "common/errors.h"

namespace octomesh {
namespace {

template <int N>
void check_block(const CellBlock<N>& block, const char* name, size_t point_count,
                 const std::string& context) {
  if (!block.material.empty() && block.material.size() != block.cells.size()) {
    throw InputError(context + ": " + std::to_string(block.material.size()) + " materials for " +
                     std::to_string(block.cells.size()) + " " + name +
                     " (expected none or one per cell)");
  }
  if (!block.other_material.empty() && block.other_material.size() != block.cells.size()) {
    throw InputError(context + ": " + std::to_string(block.other_material.size()) +
                     " other_material entries for " + std::to_string(block.cells.size()) + " " +
                     name + " (expected none or one per cell)");
  }
  for (size_t i = 0; i < block.cells.size(); ++i) {
    for (std::int32_t v : block.cells[i]) {
      if (v < 0 || static_cast<size_t>(v) >= point_count) {
        throw InputError(context + ": " + name + " " + std::to_string(i) + " references point " +
                         std::to_string(v) + " (expected 0 to " +
                         std::to_string(static_cast<long long>(point_count) - 1) + ")");
      }
    }
  }
}

template <int N>
void collect_materials(const CellBlock<N>& block, std::set<std::int32_t>& out) {
  if (block.empty()) return;
  if (block.material.empty()) {
    out.insert(0);
    return;
  }
  out.insert(block.material.begin(), block.material.end());
}

template <int N>
void mark_used(const CellBlock<N>& block, std::vector<std::int32_t>& used) {
  for (const auto& c : block.cells) {
    for (std::int32_t v : c) used[static_cast<size_t>(v)] = 1;
  }
}

template <int N>
void renumber(CellBlock<N>& block, const std::vector<std::int32_t>& new_index) {
  for (auto& c : block.cells) {
    for (std::int32_t& v : c) v = new_index[static_cast<size_t>(v)];
  }
}

}  // namespace

void check_mesh(const Mesh& mesh, const std::string& context) {
  const size_t n = mesh.points.size();
  if (!mesh.point_tags.empty() && mesh.point_tags.size() != n) {
    throw InputError(context + ": " + std::to_string(mesh.point_tags.size()) + " point tags for " +
                     std::to_string(n) + " points (expected none or one per point)");
  }
  for (size_t i = 0; i < n; ++i) {
    const Vec3& p = mesh.points[i];
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) {
      std::ostringstream msg;
      msg.precision(17);
      msg << context << ": point " << i << " has the coordinates (" << p.x() << ", " << p.y()
          << ", " << p.z() << "); coordinates must be finite (no NaN or infinity)";
      throw InputError(msg.str());
    }
  }
  check_block(mesh.tris, "triangle", n, context);
  check_block(mesh.quads, "quad", n, context);
  check_block(mesh.tets, "tetrahedron", n, context);
  check_block(mesh.hexes, "hexahedron", n, context);
}

std::vector<std::int32_t> mesh_materials(const Mesh& mesh) {
  std::set<std::int32_t> all;
  collect_materials(mesh.tris, all);
  collect_materials(mesh.quads, all);
  collect_materials(mesh.tets, all);
  collect_materials(mesh.hexes, all);
  return {all.begin(), all.end()};
}

Mesh remove_unused_points(const Mesh& mesh) {
  std::vector<std::int32_t> used(mesh.points.size(), 0);
  mark_used(mesh.tris, used);
  mark_used(mesh.quads, used);
  mark_used(mesh.tets, used);
  mark_used(mesh.hexes, used);
  Mesh out = mesh;
  out.points.clear();
  out.point_tags.clear();
  std::vector<std::int32_t> new_index(mesh.points.size(), -1);
  for (size_t i = 0; i < mesh.points.size(); ++i) {
    if (!used[i]) continue;
    new_index[i] = static_cast<std::int32_t>(out.points.size());
    out.points.push_back(mesh.points[i]);
    if (!mesh.point_tags.empty()) out.point_tags.push_back(mesh.point_tags[i]);
  }
  renumber(out.tris, new_index);
  renumber(out.quads, new_index);
  renumber(out.tets, new_index);
  renumber(out.hexes, new_index);
  return out;
}

Mesh surface_cells(const Mesh& mesh) {
  Mesh surface;
  surface.points = mesh.points;
  surface.point_tags = mesh.point_tags;
  surface.tris = mesh.tris;
  surface.quads = mesh.quads;
  return remove_unused_points(surface);
}

void require_surface_cells(const Mesh& mesh, const std::string& format, const std::string& path) {
  if (mesh.has_volume_cells() && !mesh.has_surface_cells()) {
    throw InputError("'" + path + "': " + format +
                     " holds surfaces only (triangles and quads), but the mesh has " +
                     mesh_summary(mesh) + "; write it as .vtu, .msh, .mesh, .meshb, .inp or .exo");
  }
}

void write_surface(const Mesh& mesh, const std::string& format, const std::string& path,
                   void (*write)(const Mesh&, const std::string&)) {
  require_surface_cells(mesh, format, path);
  if (mesh.has_volume_cells()) {
    write(surface_cells(mesh), path);
  } else {
    write(mesh, path);
  }
}

std::string mesh_summary(const Mesh& mesh) {
  return std::to_string(mesh.tris.size()) + " tris, " + std::to_string(mesh.quads.size()) +
         " quads, " + std::to_string(mesh.tets.size()) + " tets, " +
         std::to_string(mesh.hexes.size()) + " hexes";
}

}  // namespace octomesh
