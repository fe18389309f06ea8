// Quality improvement of any tetrahedral mesh by vertex smoothing, every move checked before it is
// committed (seeds/003, "Quality Improvement": interior vertices to the mass centre of their
// neighbourhood).
//
// What is done: interior vertices (not on the boundary faces, not tagged kTagBoundary or
// kTagInterface) are moved towards the volume-weighted mass centre of their incident tets; a move
// is kept only when every incident tet stays positive (exact orient3d) and the worst mean ratio
// (Joe-Liu) of the incident tets gets strictly better. So the mesh's minimum quality never
// drops, no tet is inverted, the connectivity and the boundary (positions and faces) are kept.
// NOT YET DONE (tracker #4, item 2): edge contraction, 2-3 / 3-2 swaps, and the boundary flow
// (Laplace-Beltrami + projection through `project`, which is accepted but unused).
#pragma once

#include <cstdint>
#include <functional>

#include "mesh/mesh.h"

namespace octomesh {

struct TetImproveOptions {
  int smoothing_passes = 4;  // sweeps over the interior vertices
  /// Fraction of the way to the mass centre tried first; halved (twice) when refused.
  double step = 1.0;
  /// Vertices whose incident tets all have a mean ratio at or above this are left alone (the
  /// regular interior of octree meshes: most of the work saved).
  double good_enough = 0.5;
  /// Maps a point near the boundary back onto the modelled surface (physical, mm). Reserved for
  /// the boundary flow; may be empty.
  std::function<Vec3(const Vec3&)> project;
};

struct TetImproveStats {
  std::int64_t moves = 0;    // vertex moves committed
  std::int64_t refused = 0;  // moves tried and refused (all step sizes)
  double min_mean_ratio_before = 0.0, min_mean_ratio_after = 0.0;
  double min_dihedral_before = 0.0, min_dihedral_after = 0.0;  // degrees
};

/// Improves `mesh.tets` in place as described above; other cell blocks are left alone.
/// \pre every tet positive (inverted tets are never made worse, but not repaired either).
/// Throws InputError when a tet references a vertex outside the points.
TetImproveStats improve_tets(Mesh& mesh, const TetImproveOptions& options = {});

}  // namespace octomesh
