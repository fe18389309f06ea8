// Medit solution files (.sol ASCII, .solb binary), as read and written by mmg3d and refine, holding
// a metric per vertex ("SolAtVertices"). Conventions (mmg's):
//  - an isotropic metric is one scalar per vertex, the size h (mm): M = I / h^2;
//  - an anisotropic metric is a symmetric tensor (type 3) of 6 values per vertex in the order
//    m11 m12 m22 m13 m23 m33 (SymTensor6 of metric.h).
// The files are read and written by mesh/medit_sol.h; this header maps them to metric fields.
#pragma once

#include <string>

#include "quality/adapt/metric.h"

namespace octomesh {

/// Reads the first field of SolAtVertices (a scalar size or a symmetric tensor) as a metric per
/// vertex. `.sol` or `.solb` by extension (case insensitive).
/// Throws InputError naming the file for a missing/unreadable file, another extension, a missing
/// SolAtVertices, a field type other than 1 or 3, a vertex count other than `vertices` (when
/// vertices > 0), a size <= 0 or a tensor that is not SPD, or a truncated file.
MetricField read_metric_sol(const std::string& path, size_t vertices = 0);

/// Writes `field` as SolAtVertices, version 2 (doubles): tensors (type 3), or sizes (type 1) when
/// `isotropic` (then each metric must be a multiple of I; the size is 1 / sqrt(m11)).
/// `.sol` or `.solb` by extension; written to a temporary file and renamed.
/// Throws InputError for another extension, an unwritable path, or (isotropic) a metric that is
/// not a multiple of the identity.
void write_metric_sol(const std::string& path, const MetricField& field, bool isotropic = false);

}  // namespace octomesh
