// STL: triangle soups in float precision. STL has no materials, no quads and no shared vertices.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes the surface cells of `mesh` to `path` as binary STL: each triangle, and each quad split
/// into (a, b, c) and (a, c, d), with its unit normal; coordinates rounded to float; attribute 0.
/// Of a mesh with tets or hexes, surface_cells(mesh) is written (the volume cells and the points
/// only they use are dropped). Throws InputError (require_surface_cells) when the mesh has volume
/// cells and no surface cells, or when `path` cannot be written.
void write_stl(const Mesh& mesh, const std::string& path);
/// write_stl without its checks, for write_mesh (which makes them once): `mesh` passed
/// check_mesh and holds no tets or hexes.
void write_stl_surface(const Mesh& mesh, const std::string& path);

/// Reads a binary or ASCII STL file (binary when the size is 84 + 50 * the triangle count of the
/// header, ASCII when it starts with "solid" otherwise). Corners with exactly equal float
/// coordinates become one point (+0 and -0 are equal), in order of first appearance; every
/// triangle has material 0. Throws InputError for a missing file or a corrupt or truncated one.
Mesh read_stl(const std::string& path);

}  // namespace octomesh
