// Multi-material interfaces of a label image by dual contouring on its voxel grid.
//
// The label image is padded with one layer of background (label 0) on every side, so every
// label region is enclosed. Grid vertices are the voxel centres; a "cell" is the cube between
// 8 of them. Cell (i, j, k), i in [0, nx] (likewise j, k), spans the image samples i - 1 .. i
// (samples outside the image are background). Flat cell index: i + (nx + 1) (j + (ny + 1) k).
//
// Topology. On every cell face the interface is the marching-triangles graph of the face split by
// one diagonal (the diagonal joining two equal labels when exactly one diagonal does; when both
// do, the one joining the lower label; else corners 0-2): crossing points at the midpoints of the
// grid edges (and of the diagonal) whose ends differ, and a junction point at the centroid of a
// triangle holding three labels. A face's graph is the same seen from both cells (integer keys).
// Each cell is then filled independently:
//  - "cone" cells: one vertex per connected component of the graph on the cell's 6 faces, at the
//    mass point of the component's crossing and junction points, joined to every segment of the
//    component by a triangle (the dual-contouring vertex of that component);
//  - "tet" cells: where a component borders two separate regions of one label (two voxels of a
//    label touching at an edge or a point only, with other labels around them, as in a 2x2x2
//    checkerboard of labels), a single vertex would pinch that label's surface. Such a cell is
//    split into 12 tetrahedra around its centre (given the most frequent corner label, ties to the
//    lower) and each tetrahedron is filled like a cone cell with its centroid as the vertex. A
//    tetrahedron's four corners are pairwise adjacent, so no label can pinch there. The faces of
//    a tet cell keep their diagonal vertex, which the neighbour cells then use too.
// Every label region's boundary (the triangles with that label on one side) is a closed,
// oriented 2-manifold; interfaces are shared (each triangle lies between exactly two labels and
// appears once). Geometry: a cell's (or tetrahedron's) vertices lie strictly inside it and its
// triangles join them to segments on its boundary, so no triangle has zero area, the triangles
// of one component form a star around their vertex, and those of different cells lie on either
// side of the face planes. That the cones of two components of one cell never cross is not
// proven; the exact test finds no crossing pair on the AAL atlas or the tests' random volumes.
// Crossing points sit at edge midpoints (a label image has no sub-voxel position).
//
// Tags: a triangle between labels a < b has material a, other_material b and its normal points
// from a to b; between a label a and the background it has material a, other_material -1 and its
// normal points into the background (mesh/mesh.h's convention).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mesh/mesh.h"
#include "volumes/volume.h"

namespace octomesh {

struct LabelContourOptions {
  /// The labels to mesh (none: every non-zero label of the image). The others become background.
  std::vector<std::int32_t> labels;
};

/// What contour_labels gives: the surface, and the per-cell vertex structure a conforming
/// multi-label tetrahedralization can build on.
struct LabelContour {
  /// Points in physical coordinates (mm); triangles with material / other_material (see above).
  Mesh mesh;
  /// The non-zero labels meshed, ascending.
  std::vector<std::int32_t> labels;
  /// The label of every grid vertex of the padded grid (the image's samples, with the labels not
  /// meshed set to 0, inside a layer of 0): dims (nx + 2, ny + 2, nz + 2); sample (i, j, k) of
  /// the image is padded sample (i + 1, j + 1, k + 1), flat index i + dx (j + dy k).
  Index3 padded_dims{0, 0, 0};
  std::vector<std::int32_t> padded_labels;

  enum VertexKind : std::uint8_t {
    kCellVertex = 0,  // the vertex of one graph component of a cone cell
    kEdgeVertex = 1,  // the midpoint of a grid edge whose two labels differ
    kFaceVertex = 2,  // on a cell face: its diagonal's midpoint or a three-label junction
    kInnerVertex = 3  // inside a tet cell: on the edges and faces of its 12 tetrahedra
  };
  /// Per mesh point: its kind, and the index coordinates of the padded grid where it sits.
  std::vector<std::uint8_t> vertex_kind;
  std::vector<Vec3> padded_index;

  /// The cells the interface crosses, by increasing flat cell index. The points of a cell's
  /// cell vertices (cone cell) or inner vertices (tet cell) are
  /// [first_vertex, first_vertex + vertex_count).
  struct Cell {
    std::int64_t cell = 0;
    std::int32_t first_vertex = 0;
    std::int32_t vertex_count = 0;
    bool tets = false;
    std::int32_t centre_label = 0;  // tet cells: the label given to the cell's centre
  };
  std::vector<Cell> cells;
  std::int64_t cone_cells = 0;
  std::int64_t tet_cells = 0;
};

/// The sorted distinct labels of a label volume (0 included when present).
/// \pre volume.is_labels()
std::vector<std::int32_t> labels_present(const Volume& volume);

/// "1-3 5 7-9": a sorted label list with runs shortened, for messages.
std::string label_ranges(const std::vector<std::int32_t>& labels);

/// The surfaces of label regions, one per entry of `labels`: the triangles of `interfaces` with
/// that label as material, and those with it as other_material reversed, so that all face out of
/// the region; each with only the points it uses (renumbered in order of first use, tags kept).
std::vector<Mesh> label_region_surfaces(const Mesh& interfaces,
                                        const std::vector<std::int32_t>& labels);

/// The cell rules the contourer follows, for code that must agree with it cell by cell
/// (tetmesh/label_tets). Corner b of a cell has bit a set when it lies on the +a side.
/// The diagonal of a cell face whose corners, counter-clockwise, carry lab[0..3]: 0 joins
/// corners 0-2, 1 joins corners 1-3 (equal labels across a diagonal join; when both diagonals
/// join, the one of the smaller label).
int label_face_diagonal(const std::int32_t lab[4]);
/// The cube corner (0-7) of slot x (0-3, counter-clockwise seen from +a) of the face on side s
/// (0: -a, 1: +a) along axis a.
int label_face_slot_corner(int a, int s, int x);
/// The corner regions of a cell with corner labels lab8: corners joined by a grid edge or a
/// face's diagonal with equal labels; region[b] is the smallest corner of b's region.
void label_corner_regions(const std::int32_t lab8[8], int region[8]);

/// Interfaces between the labels of `volume` (see above).
/// Throws InputError when the volume holds no labels (a float image) or a negative label, when
/// options.labels names
/// a label the image does not hold or the background 0 (the message lists the labels it holds),
/// or when there is no non-zero label to mesh.
LabelContour contour_labels(const Volume& volume, const LabelContourOptions& options = {});

}  // namespace octomesh
