// Quality improvement of any hexahedral mesh (seeds/003 "Geometric Flow", "Hexahedral Mesh",
// "Step 4: Optimization Method"): geometric-flow smoothing of the boundary (surface diffusion with
// the bilinear-quad Laplace-Beltrami discretisation plus tangential motion to the area-weighted
// mass centre), interior vertices to the volume-weighted mass centre of their trilinear hexes, then
// conjugate-gradient optimisation of the condition number around the worst vertices (analytic
// gradient), a compass search on their smallest scaled Jacobian, and last the worst hexes first:
// gradient ascent and compass search of the smallest scaled Jacobian at their vertices; and the
// boundary vertices still too far from the surface step toward it (along the normal either way
// and in the tangent plane, where the projector's Newton walk fails) without lowering a hex
// below min(its value, approach_floor), in rounds each followed by another worst-first ascent.
// In the fitting sweeps, a boundary vertex still too far whose own move would fold its
// hexes moves to its projection jointly with the interior vertices within two edge rings (the
// pillow copy below it, then the ring below that), each ring by a fraction of its displacement,
// when that keeps every hex around them at or above min(its value before, 0.45).
//
// Every move is checked before it is committed: the 9-point scaled Jacobian (8 corners and the
// centre, Verdict's definition) of every hex around the vertex must stay above
// tol::kHexValidScaledJacobian and, for a boundary vertex hex by hex, at or above min(its own
// value before, the phase's floor) (HexImproveOptions::accept_floor; approach_floor for the last
// approach), so a boundary move cannot take a good hex down to the level of a bad neighbour;
// around an interior vertex the smallest value must not drop unless it ends at or above the
// floor; the compass search and the
// ascent take only steps that raise the smallest value around the vertex. A rejected move is
// retried at half the step (a few times), then dropped. So a valid mesh stays valid, and its
// minimum scaled Jacobian never decreases below min(its initial value, accept_floor,
// approach_floor).
//
// Depends on mesh/ only: the isosurface is reached through a projection callback supplied by the
// caller (hexmesh/ or the CLI). Coordinates are physical (mm).
#pragma once

#include <array>
#include <cstdint>
#include <functional>

#include "mesh/mesh.h"

namespace octomesh {

namespace tol {
// These belong in common/tolerances.h; they live here until that file has no one else's
// uncommitted lines.

/// A hex counts as valid for the improvement and pillowing code when its 9-point scaled Jacobian
/// is above this (dimensionless). Slightly above 0 so that rounding never lets a flat corner in.
inline constexpr double kHexValidScaledJacobian = 1e-3;
/// Smoothing: the normal (surface-diffusion) displacement of a boundary vertex per iteration is
/// capped at this fraction of its mean boundary edge length (an explicit fourth-order flow is
/// unstable beyond a few percent).
inline constexpr double kHexFlowMaxNormalStep = 0.1;
/// Smoothing: a vertex whose target is closer than this fraction of its mean edge length is
/// settled and not moved (and does not wake its neighbours for the next sweep).
inline constexpr double kHexSettledMove = 1e-3;
}  // namespace tol

/// A point-to-surface projection (mm -> mm): returns the point of the target surface nearest to
/// (or reached by a Newton walk from) its argument.
using SurfaceProjector = std::function<Vec3(const Vec3&)>;

/// Distance from a point to the target surface (mm -> mm); +infinity when it is not known to be
/// near.
using SurfaceDistance = std::function<double(const Vec3&)>;

/// Scaled Jacobian of a hexahedron (VTK order) at its 8 corners and at its centre, the minimum of
/// the 9 (Verdict: det / product of the three column lengths; 0 when a column is shorter than
/// tol::kMetricDegenerate). In [-1, 1]; 1 for a parallelepiped with right angles.
double hex_scaled_jacobian9(const std::array<Vec3, 8>& p);

/// Largest corner condition number |A|_F |A^-1|_F / 3 of a hexahedron over its 8 corners
/// (Verdict's hex condition; kMetricMax (1e30) when a corner determinant is <= 1e-30).
double hex_condition(const std::array<Vec3, 8>& p);

/// The optimisation objective's share of one hex at its vertex i (0..7): the sum of the squared
/// condition numbers (|A|_F^2 |A^-1|_F^2 / 9) of the 4 corners whose corner tet contains vertex i,
/// and (when `gradient` is not null) its gradient with respect to p[i], analytic. +infinity (and
/// the gradient unspecified) when one of those corner determinants is <= tol::kMetricDegenerate.
double hex_vertex_condition_energy(const std::array<Vec3, 8>& p, int i, Vec3* gradient = nullptr);

struct HexImproveOptions {
  /// Gauss-Seidel sweeps of smoothing (boundary flow + interior mass centres).
  int smoothing_iterations = 8;
  /// Fraction of the way to the (tangential) mass centre a vertex moves per sweep, in (0, 1].
  double relaxation = 0.5;
  /// Time step of the surface diffusion flow, in units of (mean edge length)^4 (dimensionless);
  /// the normal displacement is further capped by tol::kHexFlowMaxNormalStep.
  double flow_time_step = 0.01;
  /// Rounds of condition-number optimisation of the worst vertices.
  int optimisation_rounds = 4;
  /// A vertex is optimised when a hex around it has a 9-point scaled Jacobian below this.
  double optimise_below = 0.6;
  /// Conjugate-gradient iterations per optimised vertex.
  int cg_iterations = 6;
  /// A move may lower the smallest scaled Jacobian around the vertex only while it stays at or
  /// above this (dimensionless, in (0, 1]).
  double accept_floor = 0.5;
  /// Boundary vertices (with a projector) may end at most this far from the surface (mm): a move
  /// that leaves a vertex further away than both this and its distance before is refused. A
  /// boundary vertex moves to the projection of its smoothing target, or (when that is refused)
  /// part of the way to it, so vertices that start off the surface approach it step by step.
  double surface_tolerance = 1e-3;
  /// After the smoothing sweeps, up to this many more sweeps while a boundary vertex is further
  /// from the surface than surface_tolerance and the sweep before lowered the number of such
  /// vertices.
  int fit_iterations = 0;
  /// Only vertices within this many hex rings of a boundary vertex or of a hex with a 9-point
  /// scaled Jacobian below 0.99 move (the rest of a grid-like interior is left as it is).
  int band_rings = 4;
  /// Last, the vertices of hexes below optimise_below are moved by a compass search that raises
  /// the smallest scaled Jacobian around them (this many rounds; 0: none).
  int maximin_rounds = 4;
  /// Then, worst hex first, the hexes below this 9-point scaled Jacobian are raised by gradient
  /// ascent and compass search of their vertices' smallest scaled Jacobian (0: not done).
  double raise_below = 0.5;
  /// Rounds of the last approach of the boundary vertices still further than surface_tolerance
  /// (each followed by a worst-first ascent of the hexes below raise_below; stops when no vertex
  /// moved; 0: none).
  int approach_rounds = 1;
  /// The approach's moves keep each hex at or above min(its value, this floor), the floor taken
  /// within [accept_floor, raise_below] (accept_floor when raise_below is lower: no ascent to
  /// undo).
  double approach_floor = 0.5;
  /// A boundary vertex where some boundary quad's normal turns more than this from the vertex's
  /// mean normal is a feature (a crease or corner, as on a box) and stays fixed (degrees); 180:
  /// no feature (for a staircase input whose creases are not the surface's).
  double feature_angle_deg = 40.0;
};

struct HexImproveStats {
  double min_scaled_jacobian_before = 0, min_scaled_jacobian_after = 0;
  double mean_scaled_jacobian_before = 0, mean_scaled_jacobian_after = 0;
  std::int64_t boundary_vertices = 0;  // on faces used by one hex
  std::int64_t fixed_vertices = 0;     // interface (kTagInterface), feature, non-manifold ones
  std::int64_t moves_accepted = 0, moves_rejected = 0;
  std::int64_t optimised_vertices = 0;
  double max_surface_distance = 0;  // mm, over boundary vertices, after (0 without a projector)
  std::int64_t far_vertices = 0;    // boundary vertices further than surface_tolerance, after
  std::int64_t fit_sweeps = 0;      // fitting sweeps used
  std::int64_t active_vertices = 0; // vertices allowed to move (band_rings)
  // Wall seconds of the phases: setup (topology, band), smoothing sweeps, fitting sweeps,
  // condition-number optimisation, compass search.
  double seconds_setup = 0, seconds_smooth = 0, seconds_fit = 0, seconds_optimise = 0,
         seconds_maximin = 0;
  // The same phases in CPU seconds of the process (all threads).
  double cpu_seconds_setup = 0, cpu_seconds_smooth = 0, cpu_seconds_fit = 0,
         cpu_seconds_optimise = 0, cpu_seconds_maximin = 0;
};

/// Improves the hexes of `mesh` in place (other cell blocks are ignored; points used by no hex are
/// not moved). Boundary vertices (on a face that belongs to one hex) move on the surface: every
/// candidate position is passed through `project` when it is set (otherwise the vertex moves in
/// its tangent plane only, and the surface-diffusion term is the only normal motion). Vertices
/// tagged kTagInterface (material interfaces), feature vertices (options.feature_angle_deg, judged
/// once on the input) and vertices on a non-manifold boundary edge stay fixed. Interior vertices
/// move toward the mass centre of their hexes (hex centroid weighted by the trilinear volume). \pre
/// every hex of `mesh` is valid in the sense above (hex_scaled_jacobian9 >
/// tol::kHexValidScaledJacobian); otherwise the hexes around an invalid one are left as they are.
/// Throws InputError when a hex references a point outside mesh.points, or an option is out of
/// range (named).
/// `distance` (may be empty) measures how far a boundary vertex is from the surface; empty:
/// the distance to its projection.
void improve_hexes(Mesh& mesh, const HexImproveOptions& options, const SurfaceProjector& project,
                   HexImproveStats* stats = nullptr, const SurfaceDistance& distance = nullptr);

}  // namespace octomesh
