// Gmsh MSH files. Node order: Gmsh's linear triangle, quadrangle, tetrahedron and hexahedron
// orders are the VTK orders of mesh/mesh.h (checked against the Gmsh reference element
// definitions: tet (0,0,0) (1,0,0) (0,1,0) (0,0,1); hex bottom face counter-clockwise seen from the
// top, node 4 above node 0), so no reordering happens.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes `mesh` to `path` as MSH 4.1 ASCII. One elementary entity per (dimension, material): the
/// surfaces hold the tris and quads, the volumes the tets and hexes; each entity belongs to one
/// physical group named "material_<id>" in $PhysicalNames. The physical tag is the material id
/// when it is >= 1; materials <= 0 (Gmsh wants positive tags) get tags above the largest
/// material, and the reader maps them back through their names. Element tags run over tris,
/// quads, tets, hexes in the mesh's order, so reading restores the cell order. Coordinates are
/// written with the shortest digits that read back to the same doubles.
/// Throws InputError when `path` cannot be written or the mesh's arrays are inconsistent.
void write_gmsh(const Mesh& mesh, const std::string& path);

/// Reads an ASCII MSH 4.1 or 2.2 file (binary files and other versions: InputError saying so).
/// Triangles (type 2), quadrangles (3), tetrahedra (4) and hexahedra (5) are read; points (15)
/// and lines (1) are skipped; any other element type is an InputError naming it. The material of
/// an element is its physical group: the id in a "material_<id>" name, else the physical tag;
/// 0 for elements without a physical group. Points are ordered by node tag, the cells of each
/// type by element tag.
/// Throws InputError for a missing file or a corrupt or truncated one (with the line number).
Mesh read_gmsh(const std::string& path);

}  // namespace octomesh
