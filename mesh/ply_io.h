// PLY (Stanford polygon files): vertices and faces of 3 or 4 corners.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes the surface cells of `mesh` to `path` as binary little-endian PLY: element vertex
/// (double x, y, z), element face (list uchar int vertex_indices, int material). Triangles come
/// first, then quads. Of a mesh with tets or hexes, surface_cells(mesh) is written (the volume
/// cells and the points only they use are dropped). Throws InputError (require_surface_cells) when
/// the mesh has volume cells and no surface cells, or when `path` cannot be written.
void write_ply(const Mesh& mesh, const std::string& path);
/// write_ply without its checks, for write_mesh (which makes them once): `mesh` passed
/// check_mesh and holds no tets or hexes.
void write_ply_surface(const Mesh& mesh, const std::string& path);

/// Reads ASCII, binary little-endian and binary big-endian PLY of any property types: x, y, z of
/// element vertex; the list vertex_indices (or vertex_index) of element face, with faces of 3 or 4
/// corners (others: InputError); an optional face property "material" (else material 0). Other
/// elements and properties are skipped. Throws InputError for a missing, corrupt or truncated file.
Mesh read_ply(const std::string& path);

}  // namespace octomesh
