// Binary Gamma Mesh Format files (.meshb), the files libMeshb, mmg3d and refine read and write.
// Layout: int32 1 (the byte-order probe), int32 version, then keywords: int32 code (libMeshb's
// GmfKwdCod: Dimension 3, Vertices 4, Edges 5, Triangles 6, Quadrilaterals 7, Tetrahedra 8,
// Prisms 9, Hexahedra 10, End 54), the file offset of the next keyword (int32 up to version 2,
// int64 from 3), the number of entries (int32 up to version 3, int64 in 4), then the entries.
// Reals are float in version 1 and double from version 2; indices are 1-based int32 (int64 in
// version 4). Node orders are the VTK ones of mesh/mesh.h (see mesh/medit_io.h).
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

/// Writes `mesh` to `path` as a binary .meshb (host byte order) of version 2 (version 3, with
/// 64-bit offsets, when the file would exceed 2 GiB): Dimension 3, Vertices (reference 0),
/// Triangles, Quadrilaterals, Tetrahedra, Hexahedra (reference = material), End. Throws InputError
/// when `path` cannot be written or the mesh's arrays are inconsistent.
void write_meshb(const Mesh& mesh, const std::string& path);

/// Reads a binary .meshb of version 1 to 4, of either byte order. Element references become
/// materials; other keywords are skipped by their next-keyword offsets; Prisms and Pyramids are
/// an InputError. Throws InputError for a missing, corrupt or truncated file (with the offset).
Mesh read_meshb(const std::string& path);

}  // namespace octomesh
