// The unit-mesh loop (seeds/000 "Step 1: generate a unit mesh, Step 2: optimisation"): collapse
// the edges shorter than 1/sqrt(2) in the metric, split those longer than sqrt(2), then edge/face
// swaps and vertex moves that raise the worst quality in the metric; repeated until few edges
// change. Every change is one call of the cavity operator (quality/adapt/cavity.h), so no tet is
// ever inverted (exact orient3d) and boundary vertices stay on the boundary: new boundary points
// are projected onto the input boundary triangles of their patch; ridges (dihedral angle between
// boundary faces above ridge_angle_deg), corners and material interfaces are kept.
//
// The metric of a new or moved vertex is log-Euclidean interpolated from the vertices around it
// (the metric is known only at the input vertices), unless `exact_metric` is given.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "common/tolerances.h"
#include "mesh/mesh.h"
#include "quality/adapt/adapt_mesh.h"
#include "quality/adapt/cavity.h"
#include "quality/adapt/metric.h"

namespace octomesh {

struct AdaptOptions {
  int max_passes = 12;  // collapse + split + optimise rounds
  double collapse_below = 1.0 / std::sqrt(2.0);
  double split_above = std::sqrt(2.0);
  double collapse_max_edge = std::sqrt(2.0);  // a collapse may not create a longer edge ...
  double collapse_max_edge_relaxed = 1.6;     // ... or this long in the relaxed passes
  int relaxed_passes = 4;  // the first passes (until they change little) are relaxed
  double quality_floor = 0.2;         // new tets of a split/collapse: >= min(floor, old worst
  double split_relative = 1.0;        // ... times this factor for splits)
  double split_any_above = 3.0;       // edges longer than this are split whenever it is valid
  double optimize_below = 0.6;        // swaps and moves work on tets below this quality
  double final_optimize_below = 0.6;  // ... and below this in the final sweeps
  int optimize_sweeps = 2;            // swap + move sweeps per pass
  int final_sweeps = 4;               // swap + smooth + move + sliver sweeps after the last pass
  bool smooth = true;                 // length smoothing of every free vertex in each sweep
  double smooth_quality = 0.55;       // smoothing keeps tets >= min(this, the ball's worst)
  double sliver_below = 0.5;          // sliver removal works on tets below this quality
  double sliver_max_edge = 2.0;       // a sliver's collapse may create edges up to this long
  double ridge_angle_deg = tol::kAdaptRidgeAngleDeg;
  double stop_fraction = 0.002;  // stop when fewer than this share of edges changed
  MetricFunction exact_metric;   // optional: M(x) at new and moved vertices
  bool verbose = false;          // one line per pass on stderr
};

struct AdaptStats {
  int passes = 0;
  std::int64_t splits = 0, collapses = 0, edge_swaps = 0, face_swaps = 0, moves = 0;
  std::int64_t smooths = 0, sliver_fixes = 0;
  // Refused splits and collapses by CavityStatus (index = the enum value).
  std::array<std::int64_t, 10> refused_splits{}, refused_collapses{};
  double seconds = 0;
};

/// Adapts `am` in place to its metric.
void adapt(AdaptMesh& am, const AdaptOptions& options, AdaptStats* stats = nullptr);

/// Adapts the tets of `mesh` to `field` (one metric per point) and returns the new mesh (tets with
/// their materials and the boundary triangles, reference = patch + 1); `out_field` receives the
/// metric at the new points when not null.
/// Throws InputError for a mesh without tets, an inverted tet, a field of the wrong size or a
/// metric that is not SPD (make_adapt_mesh).
Mesh adapt_mesh(const Mesh& mesh, const MetricField& field, const AdaptOptions& options = {},
                AdaptStats* stats = nullptr, MetricField* out_field = nullptr);

/// A mesh of the unit cube [0,1]^3 (or [0, size]^3) split into n^3 cubes of 6 tets each (the
/// Kuhn split around the main diagonal, conforming across cubes), all positive.
Mesh cube_mesh(int n, double size = 1.0);

}  // namespace octomesh
