// Exodus II files (.exo) through VTK's vtkExodusIIWriter and vtkExodusIIReader.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes `mesh` to `path` with one element block per (cell type, material): TRIANGLE, QUAD,
/// TETRA, HEX blocks in that order, each by increasing material. A block's id is its material
/// when that is >= 1 and not yet taken, otherwise the next id above every material. Element
/// variables "material" and "octomesh_index" (the cell's index within its type, so that reading
/// restores the order) and, with point tags, the nodal variable "tags" are written; coordinates
/// and variables are stored as doubles. Throws InputError when `path` cannot be written or the
/// mesh's arrays are inconsistent.
void write_exodus(const Mesh& mesh, const std::string& path);

/// Reads the element blocks of an Exodus II file. The material of a cell is its element variable
/// "material" when present, else its block id; the cells of each type are ordered by
/// "octomesh_index" when present, else kept in file order. Triangles, quads, tets and hexes are
/// read (other element types: InputError naming them); nodes that no element uses are dropped.
/// Throws InputError for a missing file or one VTK cannot read.
Mesh read_exodus(const std::string& path);

}  // namespace octomesh
