// Quadratic error functions (QEF) of Hermite data, in the stable QR form of Ju et al. 2002
// ("Dual Contouring of Hermite Data", section 2.3). Coordinates are whatever the caller uses
// consistently (octomesh passes index coordinates, i.e. voxels); errors are in those units squared.
#pragma once

#include "common/tolerances.h"
#include "volumes/volume.h"

namespace octomesh {

/// sum_i (n_i . (x - p_i))^2 kept as the 4x4 upper-triangular R of a QR factorisation of the
/// rows [n_i^T, n_i . p_i] (Givens updates, Ju et al.'s stable form), plus the mass point.
/// Normals are normalised on entry, so every plane has weight 1. The object is small (about
/// 170 bytes) and trivially copyable.
class Qef {
 public:
  /// Adds the plane through `point` with normal `normal`. The normal need not be unit; a zero (or
  /// non-finite) normal adds no plane, but the point still counts towards the mass point.
  void add(const Vec3& point, const Vec3& normal);
  /// Makes this the QEF of the union of both samples (R of the stacked R's; mass sums added).
  void merge(const Qef& other);
  /// Number of points added (including those with a zero normal), merged counts included.
  int count() const { return count_; }
  /// Average of the points added; (0, 0, 0) when count() == 0.
  Vec3 mass_point() const;

  struct Solution {
    Vec3 x;           // the minimiser, inside [lo, hi]
    double residual;  // error_at(x)
    int rank;         // singular values of R's 3x3 block kept (0 to 3)
  };
  /// Minimiser found by SVD of R's 3x3 block around the mass point, singular values below
  /// `relative_threshold` * largest dropped; the result is kept inside the box [lo, hi].
  /// Rank 3 gives the planes' common point (a corner), rank 2 the point of the crease line
  /// closest to the mass point, rank 1 the mass point projected on the plane, rank 0 (no
  /// planes) the mass point. When that point lies outside the box, the box-constrained problem
  /// is solved by an active-set iteration (coordinates outside are fixed on the box face and the
  /// rest re-solved, at most three rounds); of that point, the clamped unconstrained minimiser
  /// and the clamped mass point, the one with the least error is returned. With count() == 0 the
  /// box centre is returned with rank 0.
  /// The SVD of the 3x3 block A is taken as the eigen-decomposition of A^T A (cyclic Jacobi),
  /// whose square roots are A's singular values; relative accuracy ~1e-8 of the largest,
  /// ample for thresholds >= 1e-4.
  /// \pre lo <= hi componentwise, 0 <= relative_threshold < 1.
  Solution solve(const Vec3& lo, const Vec3& hi,
                 double relative_threshold = tol::kQefRelativeSingular) const;
  /// The QEF's value at x: sum_i (n_i . (x - p_i))^2 (up to rounding of the QR form).
  double error_at(const Vec3& x) const;

 private:
  void add_row(double w0, double w1, double w2, double w3);
  // Upper triangle of R, row-major: r_[i][j] for j >= i; the rest stays zero.
  double r_[4][4] = {{0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}};
  double mass_[3] = {0, 0, 0};
  int count_ = 0;
};

}  // namespace octomesh
