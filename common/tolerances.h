// Every numerical tolerance of octomesh in one place, with its unit and why it has that value.
#pragma once

namespace octomesh::tol {

/// QEF: singular values below this fraction of the largest are dropped (Ju et al. use 0.1;
/// smaller keeps sharper features but lets noise in the normals move vertices further).
inline constexpr double kQefRelativeSingular = 0.1;

/// Relative area below which a triangle counts as degenerate in reports (area / longest edge^2).
inline constexpr double kDegenerateTriangleRelArea = 1e-12;

/// grid_for: an extent within this many cells of a whole number of cells is not rounded up to one
/// more cell (absorbs the rounding of extent / spacing; in cells).
inline constexpr double kGridCellRounding = 1e-9;

/// Hermite data of computed (implicit) fields: at most this many safeguarded secant steps refine
/// an edge crossing from the root of the linear interpolant of the two samples.
inline constexpr int kHermiteRefineSteps = 6;
/// ...and refinement stops when the bracket is narrower than this (voxels).
inline constexpr double kHermiteRefineWidth = 1e-7;

}  // namespace octomesh::tol
