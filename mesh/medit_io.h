// Medit / Gamma Mesh Format ASCII files (.mesh), as read and written by mmg3d, refine and
// libMeshb. Indices in the file are 1-based. Node orders: libMeshb's tetrahedron and hexahedron
// orders are the VTK orders of mesh/mesh.h (mmg's positive tetrahedron has
// dot((b - a) x (c - a), d - a) > 0; the hexahedron lists the bottom face, then the top face
// with node 5 above node 1), so no reordering happens.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes `mesh` to `path` as "MeshVersionFormatted 2", "Dimension 3", then Vertices (reference
/// 0), Triangles, Quadrilaterals, Tetrahedra and Hexahedra (reference = material), "End".
/// Coordinates are written with the shortest digits that read back to the same doubles.
/// Throws InputError when `path` cannot be written or the mesh's arrays are inconsistent.
void write_medit(const Mesh& mesh, const std::string& path);

/// Reads an ASCII .mesh file (MeshVersionFormatted 1 to 4, Dimension 2 or 3; z = 0 in 2D).
/// Element references become materials; vertex references are ignored. Edges, Corners, Ridges,
/// Required*, Normals, Tangents and the *At* keywords are skipped; Prisms, Pyramids and
/// higher-order elements are an InputError, as is any unknown keyword (named, with its line).
/// Throws InputError for a missing file or a corrupt or truncated one (with the line number).
Mesh read_medit(const std::string& path);

}  // namespace octomesh
