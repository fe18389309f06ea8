// Object File Format (.off, Geomview): vertices and polygon faces; no materials.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes the surface cells of `mesh` to `path`: "OFF", "<points> <faces> 0", the points
/// (shortest exact digits), then "3 a b c" for triangles and "4 a b c d" for quads (0-based).
/// Materials are not stored. Of a mesh with tets or hexes, surface_cells(mesh) is written (the
/// volume cells and the points only they use are dropped). Throws InputError
/// (require_surface_cells) when the mesh has volume cells and no surface cells, or when `path`
/// cannot be written.
void write_off(const Mesh& mesh, const std::string& path);
/// write_off without its checks, for write_mesh (which makes them once): `mesh` passed
/// check_mesh and holds no tets or hexes.
void write_off_surface(const Mesh& mesh, const std::string& path);

/// Reads an OFF file ("OFF" header, counts on the same or the next line, '#' comments; values
/// after a vertex's 3 coordinates or a face's corners, such as colours, are ignored). Faces of 3
/// or 4 corners; others are an InputError. Every face has material 0.
/// Throws InputError for a missing file or a corrupt or truncated one (with the line number).
Mesh read_off(const std::string& path);

}  // namespace octomesh
