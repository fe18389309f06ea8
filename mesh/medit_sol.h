// Per-vertex solution files of the Medit / Gamma Mesh Format: ASCII .sol and binary .solb, the
// files mmg3d and refine read and write for metrics and fields ("SolAtVertices").
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace octomesh {

/// The fields of one SolAtVertices keyword: one entry per vertex of the mesh it belongs to.
struct VertexSolution {
  /// The Medit field kinds (GmfSca, GmfVec, GmfSymMat, GmfMat).
  enum Kind { kScalar = 1, kVector = 2, kSymmetricMatrix = 3, kMatrix = 4 };

  int dimension = 3;         // 2 or 3
  std::vector<Kind> fields;  // at least one
  /// vertex_count() x stride() values, vertex after vertex. A symmetric matrix is stored as its
  /// lower triangle row by row, the Medit order: m11 m21 m22 m31 m32 m33 (3D), m11 m21 m22 (2D).
  std::vector<double> values;

  /// Values of one field of `kind` in this dimension: 1; d; d (d + 1) / 2; d * d.
  size_t size_of(Kind kind) const;
  /// Values per vertex: the sum over the fields.
  size_t stride() const;
  size_t vertex_count() const { return stride() == 0 ? 0 : values.size() / stride(); }
};

/// Writes `solution` to `path`: ASCII for .sol, binary (GmfVersion 2, doubles, host byte order)
/// for .solb. Written to a temporary file and renamed (no partial output).
/// Throws InputError for another extension, a missing or unwritable folder, no fields, a
/// dimension other than 2 or 3, or a value count that is not a multiple of stride().
void write_medit_sol(const VertexSolution& solution, const std::string& path);

/// Reads the SolAtVertices keyword of a .sol (ASCII) or .solb (binary, versions 1 to 4, either
/// byte order) file; other keywords are skipped. Throws InputError for a missing file, another
/// extension, no SolAtVertices, or a corrupt or truncated file (with the line number or offset).
VertexSolution read_medit_sol(const std::string& path);

}  // namespace octomesh
