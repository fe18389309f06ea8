// Reading and writing meshes by file extension: the one entry point the CLI and the tests use.
#pragma once

#include <string>
#include <vector>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes by extension (.vtu .vtp .msh .mesh .meshb .inp .exo .stl .ply .obj .off; case
/// insensitive). Writes to a temporary file and renames it (common/atomic_file.h): no partial
/// output. Surface formats (.vtp .stl .ply .obj .off) write surface_cells(mesh) of a mesh that
/// has tris or quads besides tets or hexes (mesh/mesh_utils.h): the points only the volume cells
/// use are dropped and the others renumbered.
/// Throws InputError for an unknown extension (the message lists the known ones), a missing or
/// unwritable output folder, or a mesh the format cannot hold (volume cells only, to a surface
/// format), or inconsistent mesh arrays (an index out of range...).
void write_mesh(const Mesh& mesh, const std::string& path);

/// Reads by extension (all of the above). Throws InputError for a missing/unreadable file, an
/// unknown extension, or a corrupt/truncated file (naming the file and what was wrong, with the
/// line number for text formats). The result passes check_mesh (mesh/mesh_utils.h).
Mesh read_mesh(const std::string& path);

/// The known extensions, lower case with the dot, in the order listed above.
std::vector<std::string> mesh_extensions();

}  // namespace octomesh
