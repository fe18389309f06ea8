// Repair of the non-positive tets of a conforming tet mesh by kernels: an interior vertex is moved
// into the kernel of its star (the points that see every face of its link from the inside), and
// where no such point exists the region made of the stars of a few interior vertices is refilled:
// tets cut off at convex edges of the region's boundary (sharpest first: thin wedges of a folded
// surface that no single point sees), the rest fanned from one point of its kernel; where that
// fails and the region's boundary does not intersect itself, by an advancing front with added
// points (fill_cavity: Schoenhardt-like regions, regions with no kernel). Faces of the
// region's boundary are kept, so the mesh stays conforming and its boundary (the surface) does
// not change; vertices below `first_interior` never move and are never removed. With every tet
// positive and the boundary unchanged the tets cover the inside exactly once (the winding number
// of the surface), so no overlap test is needed.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "mesh/mesh.h"

namespace octomesh {

struct KernelRepairStats {
  std::int64_t moved = 0;     // interior vertices moved into the kernel of their star
  std::int64_t refanned = 0;  // regions fanned from one point of their kernel
  std::int64_t peeled = 0;    // tets of four boundary-face corners cut off those regions first
  std::int64_t filled = 0;    // regions no fan fills, filled by the advancing front (fill_cavity)
  std::int64_t steiner = 0;   // points that front added
  std::int64_t removed = 0;   // interior vertices removed by those fills (ids compacted)
  std::int64_t left = 0;      // non-positive tets left (no fan or front filled their region)
};

/// `tets` in the Mesh orientation (a tet is positive when orient3d of its points is > 0), every
/// interior face in two tets. Makes non-positive tets positive where a kernel exists (exact
/// orientation predicate for every tet committed): first by moving each interior vertex of such a
/// tet (id >= first_interior) to the centre of the kernel of its star, then by refilling the
/// stars of the interior vertices of a tet that is still not positive, grown by their interior
/// neighbours up to `max_growth` times (peeled, then fanned from a point of the rest's kernel;
/// else, up to 2,000 boundary faces, filled by fill_cavity when that boundary is embedded).
/// Regions whose boundary intersects itself at every growth (a folded surface) are left.
/// Interior points that no tet uses afterwards are removed and the ids above them shifted down (ids below
/// first_interior keep their value). Positive tets far from the repaired ones are untouched.
KernelRepairStats repair_by_kernels(std::vector<Vec3>& points,
                                    std::vector<std::array<std::int32_t, 4>>& tets,
                                    std::int32_t first_interior, int max_growth = 3);

/// True when no two of `faces` intersect other than in what they share by vertex index (the
/// exact test of quality/self_intersection.h, pairs with overlapping boxes).
bool cavity_is_embedded(const std::vector<Vec3>& points,
                        const std::vector<std::array<std::int32_t, 3>>& faces);

/// Fills the cavity bounded by `faces` (a closed surface, every edge in two faces of opposite
/// directions, oriented with the cavity on the positive side of each face: orient3d(a, b, c, x) >
/// 0 for x inside, no two faces intersecting: cavity_is_embedded) with positive tets whose
/// boundary is exactly `faces`, by an advancing front: the smallest face of the front gets the
/// front vertex that makes the best tet with it (mean ratio) if that is at least 0.2, else a new
/// point above its centroid (at a regular tet's height, lowered until the tet fits), else any
/// front vertex whose tet fits. A tet fits when it is positive, holds no front vertex and none of
/// its faces meets a front face other than in shared vertices or as that face (exact predicates),
/// so the front stays embedded and the tets never overlap. New points are appended to `points`
/// and counted in `steiner`. False (points and out as they were) when the faces are not embedded
/// or the front gets stuck (every face without a fitting tet) or runs past 40 steps per face.
bool fill_cavity(std::vector<Vec3>& points, const std::vector<std::array<std::int32_t, 3>>& faces,
                 std::vector<std::array<std::int32_t, 4>>* out, std::int64_t* steiner = nullptr);

/// The centre of the kernel of the faces `faces` (each (a, b, c): the kernel is on the side its
/// counter-clockwise normal points to, orient3d(a, b, c, x) > 0): the point of the kernel
/// furthest from the nearest face plane (its Chebyshev centre), found by a linear program in
/// four variables (two-phase simplex on the dual, Bland's rule), linear in the faces per pivot.
/// False when the kernel is empty or flat (then `at` is unchanged). Floating point; callers
/// check the tets they build with the exact predicate.
bool kernel_centre(const std::vector<Vec3>& points,
                   const std::vector<std::array<std::int32_t, 3>>& faces, Vec3* at);

}  // namespace octomesh
