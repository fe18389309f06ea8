// Multi-material tetrahedral meshes of a label image, conforming at the interfaces of the label
// surface of contour/labels_dc.h (the same points, its triangles as the faces between materials).
//
// The label surface is made of triangles that join a vertex inside a cell (a "cone" cell's
// component vertex, or the centroid of one of the 12 tetrahedra of a pinched "tet" cell) to a
// segment of the interface graph on that cell's (or tetrahedron's) boundary. The graph splits
// every cell face into polygons, one per label piece, each holding one or more corners of that
// label. So the tets are built cell by cell, by cones over these face polygons:
//  - every cell face is cut into polygons exactly as labels_dc cuts it (the documented diagonal,
//    edge midpoints, three-label junctions; the diagonal's midpoint kept next to tet cells and
//    spliced out elsewhere), and each polygon is triangulated by a rule that depends on the face
//    only (fans from a corner for the convex pieces, ear clipping of the two pieces glued across
//    a spliced diagonal), so the two cells of a face use the same triangles;
//  - a cone cell's label region (its corners joined by equal-label edges and diagonals) that
//    touches one component is the cone from that component's vertex over the region's face
//    triangles (the vertex lies strictly inside the cell, so every such tet is positive, and its
//    sides over the graph segments are exactly the surface triangles); a region that touches two
//    or more components is fanned, over its face triangles and the surface triangles of those
//    components on its side, from one of those components' vertices or from one added point at
//    one of a fixed list of candidate positions: of the fans whose tets are all positive, the
//    one with the largest minimum dihedral angle (on the AAL atlas and the tests' random
//    volumes some such fan always exists); a cell no interface crosses gets its centre as the
//    vertex (12 tets);
//  - a tet cell's 12 tetrahedra are treated alike: each is the cone from its centroid over the
//    polygons of its four faces (marching triangles with the cell centre's label), or itself
//    when its four corners share a label.
// Regions of label 0 (the background, and the labels not selected) get no tets. Every surface
// segment is checked against the surface's triangles of that cell (MeshingError on a mismatch).
// Cells are independent, so the mesh is conforming (every interior face in two tets), the faces
// between two materials are exactly the surface's interface triangles and the boundary is
// exactly its background triangles. Layers of cells (one k each) are built in parallel and
// merged in order, numbering the points they add as a serial scan of the cells would: the mesh
// is the same for any number of threads.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "mesh/mesh.h"
#include "quality/tet_improve.h"
#include "volumes/volume.h"

namespace octomesh {

struct LabelTetOptions {
  /// The labels to mesh (none: every non-zero label of the image). The others become background.
  std::vector<std::int32_t> labels;
};

struct LabelTetStats {
  std::int64_t points = 0;
  std::int64_t surface_points = 0;     // = the label surface's points (ids 0 .. surface_points-1)
  std::int64_t surface_triangles = 0;  // all of the label surface
  std::int64_t interface_triangles = 0;   // of those, between two meshed labels
  std::int64_t boundary_triangles = 0;    // between a meshed label and the background
  std::int64_t tets = 0;
  std::int64_t cone_cells = 0, tet_cells = 0, plain_cells = 0;  // plain: no interface inside
  std::int64_t apex_fans = 0;     // regions of a cone cell touching several components, fanned
                                  // from one of their component vertices
  std::int64_t added_points = 0;  // ... fanned from an added point (the better fan)
  std::int64_t non_positive_tets = 0;  // left at the end (exact orient3d); 0 on every input tested
  double seconds_contour = 0.0;
  double seconds_tets = 0.0;
};

/// The tets of every label region of `volume` (options.labels, or all non-zero labels), in
/// physical coordinates (mm); material = the label of each tet. Points: first the points of
/// contour_labels(volume, {options.labels}).mesh, in the same order and at the same positions
/// (tagged kTagInterface when on a triangle between two meshed labels, kTagBoundary when on one
/// between a meshed label and the background), then the voxel centres, cell centres and added
/// points. The mesh has tets only. When `surface` is given it receives that label surface.
/// Throws what contour_labels throws (InputError: not a label image, negative labels, unknown
/// or background labels asked for, nothing but background), and InputError when the image holds
/// one non-zero label only (a mask, not a label image: use `tet --iso` for one region; one
/// label chosen by options.labels from an image of several is meshed); MeshingError when the
/// surface does not match the cells.
/// `stats` may be null.
Mesh tetrahedralize_labels(const Volume& volume, const LabelTetOptions& options = {},
                           LabelTetStats* stats = nullptr, Mesh* surface = nullptr);

/// The improvement options of `octomesh tet --labels` and of tet_bench's label rows: only the
/// tets under 15 degrees (or a mean ratio under 0.2) are worked on, the worst-angle ascent under
/// 15 degrees. The label tets start at 10.05 degrees on the AAL atlas with most tets between 20
/// and 45; improve_tets' default targets (30 degrees, 0.4) put a large share of them in its
/// sub-mesh each round: on AAL labels 1 and 3 (783,318 tets; user CPU over the run without
/// improvement, under load) the default took 20 s for a minimum of 14.96 degrees, these 1.3 s
/// for 13.81 (a 20 degree target: 2.5 s, 14.44).
TetImproveOptions label_improve_options();

/// label_improve_options() for a mesh made by tetrahedralize_labels with its label surface
/// `surface`: the interface and boundary vertices move too (move_interfaces, project_vertex =
/// label_sheet_projector(surface)), each within its own sheet's triangles of the label surface;
/// junctions (points of three sides, or where an interface meets the boundary) stay. The
/// interface and boundary triangles stay the same (same vertex ids, same labels); the labels'
/// volumes change only where a moved vertex leaves a bend of its star. What `octomesh tet
/// --labels` and tet_bench's label rows run.
TetImproveOptions label_improve_options(const Mesh& surface);

/// Per-vertex projector for improve_tets' `project_vertex` (quality/tet_improve.h) over a mesh
/// made by tetrahedralize_labels, from the label surface it returned (`surface`, whose points are
/// the mesh's first points, same ids). A surface point whose triangles all separate the same two
/// sides (two labels, or a label and the background) is mapped to the nearest point of its own
/// triangles at their positions before improvement (its star on that sheet): it slides within the
/// piecewise-linear interface (or boundary) of the label contour, so the labels' volumes change
/// only where the new triangles cut across a bend of that star. False for the other points
/// (junctions of three sides, interior points) and for ids past the surface. The data is copied:
/// `surface` need not outlive the projector, which may be called from several threads.
std::function<bool(std::int32_t, const Vec3&, Vec3*)> label_sheet_projector(const Mesh& surface);

}  // namespace octomesh
