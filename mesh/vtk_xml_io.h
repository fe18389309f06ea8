// VTK XML files through VTK: unstructured grids (.vtu, any of the cell types of Mesh) and poly
// data (.vtp, triangles and quads). Written as VTK writes them by default: binary appended data,
// zlib compressed. Cell data "material" (int32) on every cell and "other_material" (int32) when a
// block has it (-1 in the other blocks); point data "tags" (uint32) when the mesh has point tags.
// Cells are written tris, quads, tets, hexes (VTK_TRIANGLE, VTK_QUAD, VTK_TETRA,
// VTK_HEXAHEDRON; the same node orders as mesh/mesh.h).
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes `mesh` to `path` as a .vtu file: the file VTK's writer makes (the format above, UInt64
/// headers, Int64 connectivity and offsets), streamed array by array from the mesh by octomesh's
/// own writer, so the memory beyond the mesh is a few compressed blocks (VTK's writer needed a
/// vtkUnstructuredGrid copy: about 70 bytes per tet). Throws InputError when `path` cannot be
/// written or the mesh's arrays are inconsistent.
void write_vtu(const Mesh& mesh, const std::string& path);

/// Writes the surface cells of `mesh` to `path` as a .vtp file (Polys); of a mesh with tets or
/// hexes, surface_cells(mesh) is written. Throws InputError
/// (require_surface_cells) for a mesh with volume cells and no surface cells, or when `path`
/// cannot be written.
void write_vtp(const Mesh& mesh, const std::string& path);
/// write_vtp without its checks, for write_mesh (which makes them once): `mesh` passed
/// check_mesh and holds no tets or hexes.
void write_vtp_surface(const Mesh& mesh, const std::string& path);

/// Reads a .vtu file. Triangles, quads, tets and hexes are kept in file order per type; vertex,
/// line and poly-line cells are skipped; any other cell type is an InputError naming it. Cell data
/// "material" and "other_material" (any numeric type; other_material only for tris and quads) and
/// point data "tags" are read when present (material 0 otherwise).
/// Throws InputError for a missing file or one VTK cannot read (corrupt, truncated).
Mesh read_vtu(const std::string& path);

/// Reads a .vtp file: its Polys of 3 or 4 corners (others: InputError); Verts and Lines are
/// skipped; Strips are an InputError. Arrays as for read_vtu.
Mesh read_vtp(const std::string& path);

}  // namespace octomesh
