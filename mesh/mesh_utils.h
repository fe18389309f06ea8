// Helpers over the Mesh struct used by the readers and writers (and by anyone who builds a mesh).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mesh/mesh.h"

namespace octomesh {

/// Checks the array shapes of `mesh`: every cell index in [0, points.size()), each non-empty
/// `material` / `other_material` array holds one entry per cell of its block, and `point_tags` is
/// empty or holds one entry per point, and every point coordinate is finite (the first NaN or
/// infinite point is named by its index).
/// Throws InputError "<context>: <what is wrong>" (context names the file or the caller).
void check_mesh(const Mesh& mesh, const std::string& context);

/// Sorted distinct material ids over all cell blocks (material 0 for blocks without materials).
/// Empty for a mesh without cells.
std::vector<std::int32_t> mesh_materials(const Mesh& mesh);

/// The same mesh without the points no cell references; cells are renumbered, the order of the
/// kept points and of all cells is unchanged.
Mesh remove_unused_points(const Mesh& mesh);

/// The surface part of `mesh`: its tris and quads (with materials and other_material) and only
/// the points they use, renumbered in their original order; point tags follow their points.
Mesh surface_cells(const Mesh& mesh);

/// For writers of surface formats: throws InputError "'<path>': <format> holds surfaces only ..."
/// when the mesh has volume cells (tets, hexes) and no surface cells. A mesh that has both is
/// accepted: the writer then writes surface_cells(mesh).
void require_surface_cells(const Mesh& mesh, const std::string& format, const std::string& path);

/// What every surface writer does with a checked mesh: require_surface_cells(mesh, format, path),
/// then write(surface_cells(mesh), path) when the mesh has tets or hexes, else write(mesh, path).
void write_surface(const Mesh& mesh, const std::string& format, const std::string& path,
                   void (*write)(const Mesh&, const std::string&));

/// Number of cells of every type, as "N tris, N quads, N tets, N hexes" (for messages and logs).
std::string mesh_summary(const Mesh& mesh);

}  // namespace octomesh
