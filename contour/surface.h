// The public entry of surface extraction: dual contouring of an isosurface into a closed,
// outward-oriented triangle or quad mesh.
#pragma once

#include <cstdint>

#include "contour/surface_options.h"
#include "mesh/mesh.h"
#include "volumes/grid_field.h"

namespace octomesh {

/// Counts and timings of one extraction (uniform: every field is filled; adaptive: the counts
/// the adaptive contourer reports, the rest 0).
struct SurfaceStats {
  bool adaptive = false;
  std::int64_t blocks = 0;               // blocks of 8^3 cells over the grid and its outer layer
  std::int64_t active_blocks = 0;        // blocks whose samples straddle iso
  std::int64_t surface_cells = 0;        // cells with corners on both sides of iso
  std::int64_t multi_sheet_cells = 0;    // surface cells holding more than one sheet component
  std::int64_t ambiguous_faces = 0;      // faces decided by the asymptotic decider (counted once)
  std::int64_t flipped_faces = 0;        // of those, faces whose decision was reversed to keep the
                                         // surface manifold (counted once)
  std::int64_t mass_point_vertices = 0;  // single-sheet vertices whose QEF minimiser was off
                                         // the surface (the mass point is used instead)
  std::int64_t reverted_vertices = 0;    // QEF vertices moved back to their mass point (folds)
  std::int64_t crossings = 0;            // sign-change edges = quads
  std::int64_t vertices = 0;
  std::int64_t triangles = 0;
  std::int64_t quads = 0;
  double seconds_vertices = 0.0;  // classification, Hermite data, QEF vertices
  double seconds_faces = 0.0;     // polygons (stored fields' fast path: summed over threads,
                                  // since it overlaps the vertex pass)
  double seconds_assembly = 0.0;  // merging the per-block outputs into the mesh (0 for stored
                                  // fields: their fast path writes the mesh in place)
  double seconds_total = 0.0;
};

/// Dual contouring of field's isosurface {value = iso}. Uniform (voxel level) unless
/// options.adaptive, then contour/adaptive_dc.h's adaptive_dual_contour (part B). Output in
/// physical coordinates, outward oriented (normals point from inside, value >= iso, to
/// outside), tris (split along the better diagonal: the one giving the larger minimum
/// angle, and never a diagonal that folds) or quads (options.quads).
/// The grid's outer border: samples outside the image count as outside, so the surface closes
/// just outside the image boundary (tol::kDcCellMargin voxels beyond the outermost samples);
/// nothing is padded or copied.
/// Uniform: one vertex per sheet component of each cell crossed by the surface (components from
/// the cell's sign configuration, ambiguous faces by the asymptotic decider, reversed where that
/// is needed for a manifold result; see stats.flipped_faces); one quad per sign-change edge.
/// Vertex positions, kept inside their cell: for computed fields (exact values and normals) the
/// cell's QEF minimiser, which reproduces sharp edges and corners, except in cells holding
/// several sheets, where the minimiser is off the surface by more than tol::kDcQefOffSurface
/// voxels, and at quads that would fold: there the mass point of the sheet's crossings. For
/// stored fields (images) the mass point: QEF minimisers of trilinear normals made the brain
/// surface self-intersect in our tests, and images carry no sharper features than a voxel.
/// The result is a closed, consistently oriented 2-manifold; the mesh does not depend on the
/// number of threads.
/// Stored fields (field.dense()) are read in place, through one bit per sample (inside or not)
/// and about 140 bytes per block of 8^3 cells; computed fields are sampled a band of rows at a
/// time into the same bits and then one slab of 9 z layers at a time for the vertices (about
/// twice the grid's samples in all), so their sample memory is one slab, not the grid; the bits
/// and the block records still grow with the grid (a 2048^3 grid: about 1 GB of bits plus 2.3 GB
/// of records; use the adaptive contourer there). options.qef_vertices off: a computed field's
/// vertices at the mass points, as for images (the mesh of the sampled volume, bit for bit).
/// A field with every sample inside gives the surface of the image box.
/// Throws MeshingError when no sample is inside (the message gives iso), or when
/// options.adaptive is set and the adaptive contourer is not available. Throws InputError for a
/// non-finite iso or a grid with fewer than 2 samples along an axis.
Mesh extract_surface(const GridField& field, const SurfaceOptions& options,
                     SurfaceStats* stats = nullptr);

}  // namespace octomesh
