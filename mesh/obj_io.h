// Wavefront OBJ: "v" and "f" lines; materials as "usemtl material_<id>" groups.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes the surface cells of `mesh` to `path`: one "v x y z" line per point (shortest exact
/// digits), then "f" lines (1-based) for the triangles and then the quads, preceded by
/// "usemtl material_<id>" wherever the material changes (no usemtl when every face has material
/// 0). Of a mesh with tets or hexes, surface_cells(mesh) is written (the volume cells and the
/// points only they use are dropped). Throws InputError (require_surface_cells) when the mesh has
/// volume cells and no surface cells, or when `path` cannot be written.
void write_obj(const Mesh& mesh, const std::string& path);
/// write_obj without its checks, for write_mesh (which makes them once): `mesh` passed
/// check_mesh and holds no tets or hexes.
void write_obj_surface(const Mesh& mesh, const std::string& path);

/// Reads "v" (x y z; further values ignored) and "f" lines with 3 or 4 corners ("i", "i/t",
/// "i/t/n", "i//n"; negative indices count back from the last vertex); faces of other sizes are an
/// InputError. "usemtl material_<id>" sets the material of the faces that follow (another name:
/// material 0). The other OBJ statements (vt, vn, g, o, s, mtllib, l, ...) are ignored; a line
/// that is no OBJ statement is an InputError.
/// Throws InputError for a missing file or a corrupt one (with the line number).
Mesh read_obj(const std::string& path);

}  // namespace octomesh
