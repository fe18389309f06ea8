// Abaqus input files (.inp). Node orders: S3, S4, C3D4 and C3D8 number their nodes as VTK does
// (C3D4: face 1-2-3 seen counter-clockwise from node 4's side is positive; C3D8: face 1-2-3-4
// then face 5-6-7-8 with node 5 above node 1), so no reordering happens.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes `mesh` to `path`: *HEADING, *NODE (ids 1..N), one *ELEMENT block per cell type
/// (TYPE=S3 for triangles, S4 quads, C3D4 tetrahedra, C3D8 hexahedra; element ids run over the
/// types in that order), and one *ELSET per material named MATERIAL_<id> (MATERIAL_M<id> for a
/// negative id), at most 16 ids per line. Coordinates use the shortest exact digits.
/// Throws InputError when `path` cannot be written or the mesh's arrays are inconsistent.
void write_abaqus(const Mesh& mesh, const std::string& path);

/// Reads what write_abaqus writes, and flat (part-less) .inp files of the same shape: *NODE,
/// *ELEMENT with TYPE= S3/S3R/STRI3/M3D3/CPS3/R3D3 (triangles), S4/S4R/M3D4/CPS4/R3D4 (quads),
/// C3D4 (tets), C3D8/C3D8R/C3D8I (hexes), optionally with ELSET=; *ELSET (also GENERATE).
/// Element sets named MATERIAL_<id> / MATERIAL_M<id> give the materials (0 otherwise); other
/// keywords are skipped. Other element types are an InputError naming the type.
/// Throws InputError for a missing file or a corrupt or truncated one (with the line number).
Mesh read_abaqus(const std::string& path);

}  // namespace octomesh
