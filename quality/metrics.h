// Element quality metrics with the definitions of Verdict (Stimpson, Ernst, Knupp, Pebay, Tautges:
// "The Verdict Geometric Quality Library", SAND2007-1751), the library behind VTK's
// vtkMeshQuality, so numbers can be compared with ParaView/VTK/Cubit reports.
//
// Conventions: lengths in mm, areas mm^2, volumes mm^3, angles in degrees. Element vertex order and
// orientation follow mesh/mesh.h (VTK). Where Verdict returns its sentinel for a degenerate element
// (a division by a quantity below Verdict's 1e-30) these functions return kMetricMax (1e30) with
// the same sign rules as Verdict. All functions are pure, never throw, and accept any finite input.
//
// Checked against VTK 9.1's vtkMeshQuality on 2000 random elements of each type: every metric
// here agrees to 1e-14 (relative) except three, where VTK 9.1's bundled Verdict departs from the
// documented definitions: hex volume (VTK 9.1 returns the centre Jacobian det X / 64; current
// Verdict and this code return the exact trilinear volume), hex edge ratio (VTK 9.1 takes the
// longest of only the first 6 edges; here all 12), and tet minimum dihedral angle (VTK 9.1's
// TetMinAngle disagrees on general tets; here the geometric dihedral angle, equal to the angle
// between the two opposite vertices projected along the edge).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mesh/mesh.h"

namespace octomesh {

/// Verdict's VERDICT_DBL_MAX: the value of a ratio metric on a degenerate element.
inline constexpr double kMetricMax = 1e30;

/// Triangle (a, b, c). Verdict: area = |(b-a) x (c-a)| / 2; aspect_ratio = Lmax (L0+L1+L2) /
/// (4 sqrt(3) area) (Lmax / (2 sqrt(3) inradius)); radius_ratio = circumradius / (2 inradius);
/// edge_ratio = Lmax / Lmin; scaled_jacobian = min over corners of sin(corner angle) * 2/sqrt(3)
/// (unsigned: a surface triangle has no reference normal); condition = (L0^2+L1^2+L2^2) /
/// (4 sqrt(3) area). All ratios are 1 on the equilateral triangle.
struct TriangleMetrics {
  double area = 0, aspect_ratio = 0, radius_ratio = 0, min_angle = 0, max_angle = 0, edge_ratio = 0,
         scaled_jacobian = 0, condition = 0;
};
TriangleMetrics triangle_metrics(const Vec3& a, const Vec3& b, const Vec3& c);

/// Quadrilateral p[0..3] (counter-clockwise seen from outside). Verdict: at corner k let
/// u_k = p[k+1] - p[k], v_k = p[k-1] - p[k], n = unit((p2 - p0) x (p3 - p1)) the centre normal and
/// a_k = n . (u_k x v_k) the signed corner area. area = (a_0 + a_1 + a_2 + a_3) / 4;
/// aspect_ratio = Lmax (L0+L1+L2+L3) / (2 (|u_0 x u_1| + |u_2 x u_3|)); edge_ratio = Lmax / Lmin;
/// scaled_jacobian = min_k a_k / (|u_k| |v_k|) (0 if an edge is shorter than 1e-30);
/// condition = max_k (|u_k|^2 + |v_k|^2) / (2 a_k) (kMetricMax if some a_k <= 1e-30);
/// min_angle / max_angle: corner angles, 360 - angle at a corner with a_k < 0 (concave).
/// All ratios 1 and angles 90 on the square.
struct QuadMetrics {
  double area = 0, aspect_ratio = 0, edge_ratio = 0, scaled_jacobian = 0, condition = 0,
         min_angle = 0, max_angle = 0;
};
QuadMetrics quad_metrics(const std::array<Vec3, 4>& p);

/// Tetrahedron p[0..3], positive when dot((p1-p0) x (p2-p0), p3-p0) > 0. Verdict: volume (signed);
/// aspect_ratio = Lmax / (2 sqrt(6) inradius); radius_ratio = circumradius / (3 inradius);
/// edge_ratio = Lmax / Lmin; scaled_jacobian = sqrt(2) 6 volume / max over corners of the product
/// of the three edge lengths at the corner (signed); condition = |A W^-1|_F |W A^-1|_F / 3 with
/// A = [p1-p0, p2-p0, p3-p0] and W the regular tet (kMetricMax if 6 volume <= 1e-30);
/// min/max_dihedral: angles between the faces at the 6 edges (70.5288 on the regular tet);
/// mean_ratio (Joe-Liu) = sign(volume) 12 (3 |volume|)^(2/3) / sum of squared edge lengths.
struct TetMetrics {
  double volume = 0, aspect_ratio = 0, radius_ratio = 0, edge_ratio = 0, scaled_jacobian = 0,
         condition = 0, min_dihedral = 0, max_dihedral = 0, mean_ratio = 0;
};
TetMetrics tet_metrics(const std::array<Vec3, 4>& p);

/// Hexahedron p[0..7] (VTK order). With the corner Jacobian matrices A_i = [n1 - p_i, n2 - p_i,
/// n3 - p_i] of kHexCornerTets (quality/predicates.h) and the centre (principal axes) matrix
/// X = [X1, X2, X3], X1 = (p1-p0)+(p2-p3)+(p5-p4)+(p6-p7) etc. (Verdict):
/// volume = exact volume of the trilinear hex (Verdict's 24-tet split gives the same value);
/// jacobian = min(det A_i, det X / 64); scaled_jacobian = min over the 8 corners AND the centre of
/// det / product of the column lengths; condition = max over the 8 corners of
/// |A|_F |A^-1|_F / 3 (kMetricMax if some det <= 1e-30); oddy = max over corners and centre of
/// (|A^T A|_F^2 - |A|_F^4 / 3) / det^(4/3) (0 on the cube; kMetricMax if some det <= 1e-30);
/// edge_ratio = Lmax / Lmin over the 12 edges; shape = min over corners of 3 det^(2/3) / |A|_F^2
/// (0 if some det <= 1e-30); skew = max |cos| of the angles between the unit principal axes
/// (0 on the cube). On the unit cube: all ratios 1, oddy 0, skew 0.
struct HexMetrics {
  double volume = 0, jacobian = 0, scaled_jacobian = 0, condition = 0, oddy = 0, edge_ratio = 0,
         shape = 0, skew = 0;
};
HexMetrics hex_metrics(const std::array<Vec3, 8>& p);

/// Signed volume of a tetrahedron (mm^3).
double tet_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// Exact volume of the trilinear hexahedron (VTK order), signed (positive for a valid hex).
double hex_volume(const std::array<Vec3, 8>& p);

/// Fixed-bin histogram over [lo, hi]: bin i holds values in [lo + i w, lo + (i+1) w), w =
/// (hi - lo) / counts.size(), the last bin also holds hi; values below lo and above hi (including
/// kMetricMax and NaN) are counted in `below` / `above`.
struct Histogram {
  double lo = 0, hi = 1;
  std::vector<std::int64_t> counts;
  std::int64_t below = 0, above = 0;
};

/// One metric over all cells of one type: count, min, mean, max and its histogram.
/// `name` is the Verdict name in snake case ("scaled_jacobian", "min_dihedral", ...).
struct MetricStats {
  std::string name;
  std::int64_t count = 0;
  double min = 0, mean = 0, max = 0;
  Histogram histogram;
};

/// The statistics of every metric above for the cells of `mesh`, one list per cell type (empty
/// when the mesh has no cell of that type). Bins: angles [0, 180] by 10 degrees, dihedral angles
/// [0, 180] by 5, scaled Jacobian and mean ratio [-1, 1] by 0.1, shape and skew [0, 1] by 0.05,
/// ratios and condition [1, 10] by 0.5, oddy [0, 20] by 1, sizes (area, volume, jacobian) by 20
/// bins over [min, max] of the mesh.
/// Throws InputError when a cell references a vertex id outside the points.
struct MeshMetrics {
  std::vector<MetricStats> triangles, quads, tets, hexes;
};
MeshMetrics compute_mesh_metrics(const Mesh& mesh);

/// The statistics of `values` with the given fixed bins (lo < hi, bins >= 1).
MetricStats summarize_metric(const std::string& name, const std::vector<double>& values, double lo,
                             double hi, int bins);

}  // namespace octomesh
