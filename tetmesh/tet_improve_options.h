// The improvement options of `octomesh tet` (not --labels: tetmesh/label_tets.h has
// label_improve_options) for a mesh of tetrahedralize(field, tet), shared by the CLI
// (apps/cmd_tet.cpp) and bench/tet_bench so that the bench measures what the command runs.
#pragma once

#include "quality/tet_improve.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/grid_field.h"

namespace octomesh {

/// improve_tets' options for the region `tet` of `field`:
///  - boundary vertices move along the isosurface (isosurface_projector of hexmesh/
///    hexahedralize.h: Newton steps on the interpolant); for an interval volume along the one of
///    its two isosurfaces whose value is nearer the point's (the same gradient, so the nearer
///    one to first order; boundary vertices on the image box are far from both and come back
///    unchanged when the Newton walk does not converge);
///  - inside an isosurface (TetRegion::kInside, whose boundary is all on it): dual-contouring
///    vertices farther than 0.1 voxel (the smallest spacing) are fitted onto the isosurface,
///    caps are removed and boundary edges contracted when the surface moves by at most half a
///    voxel, clusters of vertices closer than 0.1 voxel collapsed;
///  - the worst-angle ascent on the slivers under 15 degrees only (half its cost on ch2bet).
/// The projector refers to `field`, which must outlive the options.
TetImproveOptions tet_improve_options(const GridField& field, const TetOptions& tet);

}  // namespace octomesh
