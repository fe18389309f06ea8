// Adaptive all-quad isosurfaces by 3-refinement templates (seeds/003 "Isocontour-based Quad/Hex
// Meshing", step 2: the uniform quad mesh of a coarse level made adaptive by local refinement;
// Zhang and Bajaj, CMAME 2006). The coarse mesh is the boundary of the uniform hex mesh of a
// coarse grid (hexahedralize(): the dual-contouring quads of that level, a closed 2-manifold, with
// the topology of the finest level when the level is chosen by the sign test), its vertices
// projected onto the isosurface. Each coarse quad carries a 9-tree of 3 x 3 splits in its
// bilinear parameters: a cell is split while its bilinear patch strays further than the tolerance
// from the isosurface, or while one of its final quads folds against the surface normal. The
// leaves are then split by quad_template() (hexmesh/hex_templates.h: the face splits of the 3-D
// templates) from the marks of their corners (a corner is marked when a cell of the same level
// around it is split); a leaf whose marks have no template (two opposite corners, three), or whose
// boundary touches a split cell of the next level (balance), is split too, until none is. So no
// hanging node is left, across coarse edges and irregular vertices too. Every point of the lattice
// is placed on the isosurface: the bilinear point of the cell one level up, moved by
// hex_isosurface_projector. Quads of the finest level that still fold (the projector's fallback
// can land two points on one sample-edge crossing) get their points pulled back toward where they
// were before the projection (halving the distance, up to 6 times): those points are then off the
// isosurface (AdaptiveQuadStats::pulled_points).
#pragma once

#include <array>
#include <cstdint>

#include "mesh/mesh.h"
#include "volumes/grid_field.h"

namespace octomesh {

struct AdaptiveQuadOptions {
  double iso = 0.0;
  /// Octree level of the coarse grid (as HexOptions::level); -1: the automatic choice of
  /// hexahedralize() (the coarsest level whose cells all pass the sign test) with cells at most
  /// max_cell_voxels wide.
  int level = -1;
  int max_cell_voxels = 8;
  /// Levels of 3 x 3 splits below the coarse quads (0..4); -1: the fewest that make the finest
  /// quads at most one voxel wide (3^levels >= the coarse cell's voxels).
  int refinement_levels = -1;
  /// A cell is split while the distance to the isosurface of its bilinear patch at its centre and
  /// edge midpoints exceeds this (voxels of the smallest spacing; hex_isosurface_distance).
  double tolerance = 0.25;
};

struct AdaptiveQuadStats {
  int level = 0;                  // the coarse grid's octree level
  std::int64_t cell_voxels = 1;   // its cells' width in voxels
  int refinement_levels = 0;
  std::int64_t coarse_quads = 0;  // quads of the coarse mesh
  std::array<std::int64_t, 5> leaves_per_level{};  // 9-tree leaves by level
  std::int64_t split_for_distance = 0;  // cells split because their patch strays
  std::int64_t split_for_closure = 0;   // cells split for balance or a missing template
  std::int64_t split_for_folds = 0;     // cells split because one of their quads folds
  std::int64_t pulled_points = 0;       // points pulled back toward where they were before
                                        // their projection, because a finest quad folded
  std::int64_t folded_quads = 0;        // quads still folding after that
  std::int64_t quads = 0;
  std::int64_t points = 0;
  double seconds = 0.0;
};

/// The adaptive quad surface described above, in physical coordinates, outward oriented (from
/// value >= iso to value < iso), all quads, closed, conforming. Throws what hexahedralize()
/// throws (InputError for bad iso, level or max_cell_voxels; MeshingError when no grid vertex of
/// the level is inside) and InputError for refinement_levels outside [-1, 4] or a tolerance that
/// is not positive.
Mesh adaptive_quad_surface(const GridField& field, const AdaptiveQuadOptions& options,
                           AdaptiveQuadStats* stats = nullptr);

}  // namespace octomesh
