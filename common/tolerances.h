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

/// Octree / adaptive dual contouring: a leaf's vertex is kept inside its cell shrunk by this
/// fraction of the cell's size on every side, so vertices of neighbouring leaves never coincide
/// (no zero-length edge, no zero-area triangle from two clamped vertices).
inline constexpr double kOctreeVertexMargin = 0.02;
/// Feature-sensitive error: |grad f^i| below this (value units per voxel) is raised to it, so a
/// flat trilinear interpolant makes the error large rather than infinite.
inline constexpr double kOctreeGradientFloor = 1e-6;
/// Octree Hermite data: a crossing is kept at least this far (fraction of the voxel edge) from
/// the edge's ends, so a sample equal to iso does not put the surface through a grid vertex.
inline constexpr double kOctreeCrossingMargin = 0.05;

/// Quality metrics: a length, area, volume or Jacobian below this counts as zero and the ratio
/// metric that would divide by it returns kMetricMax (Verdict's VERDICT_DBL_MIN, kept for
/// compatibility with VTK/ParaView numbers; absolute, in mm^k).
inline constexpr double kMetricDegenerate = 1e-30;

/// write_volume to .vdb: voxels within this of the background value 0 are left inactive. Zero, so
/// that the file keeps every sample exactly (only exact zeros are dropped, and they read back as 0).
inline constexpr double kVdbBackgroundTolerance = 0.0;

/// Dual contouring: a cell's vertex is kept inside the cell shrunk by this margin (voxels), so
/// vertices of different cells never coincide and the surface closes this far outside the image.
inline constexpr double kDcCellMargin = 1e-3;

/// quality/adapt: two metric edge-end lengths within this relative difference are treated as equal
/// by the geometric-variation length formula (its limit, the mean, is used instead; dimensionless).
inline constexpr double kMetricLengthEqual = 1e-6;
/// quality/adapt gradation: sweeps stop when no metric changed by more than this (relative,
/// Frobenius norm).
inline constexpr double kMetricGradationChange = 1e-3;
/// quality/adapt: a new boundary triangle may turn its normal by at most this much from the boundary
/// triangle it replaces (cosine of the angle, about 8 degrees): flat faces stay flat, a curved
/// surface may be followed at a coarser sampling, a fold is refused.
inline constexpr double kAdaptSurfaceNormalCos = 0.99;
/// quality/adapt: input boundary edges whose two faces' normals make more than this angle are
/// ridges (degrees), kept as features.
inline constexpr double kAdaptRidgeAngleDeg = 30.0;

/// Dual contouring: rounds of moving the vertices of folded quads back to their mass points.
inline constexpr int kDcFoldRounds = 8;

/// Dual contouring: a QEF minimiser is used only where |f(x) - iso| / |grad f(x)| (a first-order
/// distance to the isosurface, voxels) is below this; farther, the planes disagree (noise) and the
/// mass point is used. Exact sharp features give 0; 0.05 lets noisy volumes self-intersect.
inline constexpr double kDcQefOffSurface = 0.02;

/// quality/adapt: a surface vertex may be moved only to a point within this distance of the input
/// boundary triangles of its patch (relative to 1 + the largest coordinate magnitude; absorbs the
/// rounding of the projection).
inline constexpr double kAdaptOnSurface = 1e-9;

}  // namespace octomesh::tol
