// Uniform (voxel-level) dual contouring: the fast path behind extract_surface.
#pragma once

#include "contour/surface.h"

namespace octomesh {

/// Uniform dual contouring of {value = iso}; the contract is extract_surface's (contour/surface.h)
/// with options.adaptive ignored. `stats` may be null.
/// Every field takes the bit-mask fast path: inside bits of every sample in one streaming pass,
/// surface cells and sign-change edges found by word operations on x-rows of those bits, corner
/// values read only in surface cells, output written in place. Stored fields
/// (field.dense() != nullptr) are read in place; computed fields are sampled in parallel a band
/// of rows at a time into the bits, then again slab by slab (the kB + 1 = 9 z layers of one
/// z-slab of blocks, one buffer) for the vertices: about twice the grid's samples in all, never
/// the whole grid in memory. Computed fields' QEF vertices (SurfaceOptions::qef_vertices) come
/// from the block path's per-block code, their fold rounds run on the collected quads. The mesh
/// is uniform_dual_contour_blocks' (same vertices, faces and order, bit for bit); with
/// qef_vertices off a computed field gives the mesh of its sampled volume, bit for bit.
Mesh uniform_dual_contour(const GridField& field, const SurfaceOptions& options,
                          SurfaceStats* stats);

/// The general path: the grid sampled block by block (8^3 cells), per-block outputs merged
/// (a computed field's samples of every active block are kept: about 5 KB a block). The
/// reference the fast path is tested against. Same contract as uniform_dual_contour, except
/// that qef_vertices off is ignored (computed fields always get QEF vertices here).
Mesh uniform_dual_contour_blocks(const GridField& field, const SurfaceOptions& options,
                                 SurfaceStats* stats);

/// The diagonal to split the quad (a, b, c, d) along: 0 for a-c (triangles abc, acd), 1 for b-d
/// (triangles abd, bcd). A diagonal whose two triangles fold (normals at more than 90 degrees) is
/// avoided when the other does not fold; otherwise the larger minimum angle wins (ties: 0).
int better_diagonal(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

}  // namespace octomesh
