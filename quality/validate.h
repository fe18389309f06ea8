// Validators for any mesh (from octomesh or read from another tool's file): surface topology and
// orientation, volume-mesh conformity and inversion. Combinatorial questions are answered from
// integer vertex ids; geometric ones (zero area, inverted cell, vertex lying inside another face)
// with the exact predicates of quality/predicates.h, never with a tolerance.
//
// Edges and faces are matched by sorting integer keys (no per-element maps), so the checks run in
// O(n log n) and handle millions of cells.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "mesh/mesh.h"

namespace octomesh {

/// The faces of a positive tetrahedron (a, b, c, d) and of a positive hexahedron (VTK order),
/// as local corner ids, each counter-clockwise seen from outside (normal pointing out).
inline constexpr std::array<std::array<int, 3>, 4> kTetFaces = {
    {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}}};
inline constexpr std::array<std::array<int, 4>, 6> kHexFaces = {
    {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}}};

/// Throws InputError naming the cell block, the cell, the id and the accepted range when a tri,
/// quad, tet or hex references a vertex id outside [0, mesh.points.size()); or when a material
/// array is neither empty nor one entry per cell.
void check_vertex_ids(const Mesh& mesh);

/// Topology and orientation of the triangles and quads of a mesh (volume cells are ignored).
/// An edge is an unordered pair of distinct vertex ids used by a face side; a face's sides with
/// two equal ids are skipped (the face counts as degenerate).
struct SurfaceCheck {
  std::int64_t vertices = 0;               // vertices used by at least one face
  std::int64_t unreferenced_vertices = 0;  // points of the mesh used by no face
  std::int64_t faces = 0;                  // triangles + quads
  std::int64_t triangles = 0;
  std::int64_t quads = 0;
  std::int64_t edges = 0;                 // distinct undirected edges
  std::int64_t boundary_edges = 0;        // edges in exactly one face
  std::int64_t nonmanifold_edges = 0;     // edges in more than two faces
  std::int64_t nonmanifold_vertices = 0;  // vertices whose faces form more than one edge-fan
  std::int64_t misoriented_edges = 0;     // edges in two faces traversed in the same direction
  std::int64_t degenerate_faces = 0;      // repeated ids, or all corners on one line (exact)
  std::int64_t components = 0;            // connected through shared vertices
  std::int64_t euler_characteristic = 0;  // vertices - edges + faces
  std::int64_t genus = -1;                // (2 components - chi) / 2, summed over components,
                                          // when closed_manifold() and oriented(), else -1
  double area = 0.0;                      // mm^2; a quad counts as the mean of its two
                                          // triangulations
  double enclosed_volume = 0.0;           // mm^3, signed (divergence theorem; positive for an
                                          // outward-oriented closed surface); a quad counts as
                                          // its bilinear patch (exact)

  /// No boundary edge, no non-manifold edge or vertex.
  bool closed_manifold() const {
    return boundary_edges == 0 && nonmanifold_edges == 0 && nonmanifold_vertices == 0;
  }
  /// Every edge in two faces is traversed once in each direction, and no edge is non-manifold.
  bool oriented() const { return misoriented_edges == 0 && nonmanifold_edges == 0; }
};

/// Checks the triangles and quads of `mesh`.
/// Throws InputError when a face references a vertex id outside [0, mesh.points.size()).
SurfaceCheck check_surface(const Mesh& mesh);

/// Conformity and validity of the tetrahedra and hexahedra of a mesh (mixed allowed; triangles
/// and quads of the mesh are ignored). A face of a cell is matched with the faces of other cells
/// by its vertex ids (a quad face also by its cyclic order). Faces in exactly one cell are the
/// "boundary faces"; on a non-conforming mesh they include the interfaces where ids do not match.
struct VolumeCheck {
  std::int64_t cells = 0;
  std::int64_t tets = 0;
  std::int64_t hexes = 0;
  std::int64_t vertices = 0;           // vertices used by at least one cell
  std::int64_t inverted = 0;           // tets with orientation <= 0; hexes with any of the 8
                                       // Verdict corner tets <= 0 (exact)
  std::int64_t degenerate_cells = 0;   // of the inverted ones: no corner negative, some zero
  std::int64_t overshared_faces = 0;   // faces in more than two cells
  std::int64_t misoriented_faces = 0;  // faces in two cells traversed in the same direction
  std::int64_t hanging_nodes = 0;      // vertices of boundary faces lying strictly inside an
                                       // edge or a face of another boundary face (exact; a
                                       // non-planar quad face counts as the 4 triangles of its
                                       // two diagonal splits)
  std::int64_t boundary_faces = 0;     // faces in exactly one cell
  std::int64_t interior_faces = 0;     // faces in exactly two cells
  std::array<std::int64_t, 5> tets_by_boundary_faces{};   // [k]: tets with k boundary faces
  std::array<std::int64_t, 7> hexes_by_boundary_faces{};  // [k]: hexes with k boundary faces
  double total_volume = 0.0;  // mm^3, signed sum; hexes: exact trilinear volume
  SurfaceCheck boundary;      // of boundary_surface(mesh)

  /// Faces shared by at most two cells, consistently oriented, and no hanging node.
  bool conforming() const {
    return overshared_faces == 0 && misoriented_faces == 0 && hanging_nodes == 0;
  }
  /// conforming(), no inverted cell, and a closed, oriented boundary (boundary vertices where
  /// two parts touch at a point only are allowed: boundary.nonmanifold_vertices is not tested).
  bool valid() const {
    return conforming() && inverted == 0 && boundary.boundary_edges == 0 &&
           boundary.nonmanifold_edges == 0 && boundary.oriented();
  }
};

/// Checks the tetrahedra and hexahedra of `mesh`. Memory beyond the mesh: match_faces' (192 MB
/// and 4 bytes per point), 1 byte per point and the boundary surface with its own points only.
/// Throws InputError when a cell references a vertex id outside [0, mesh.points.size()).
VolumeCheck check_volume(const Mesh& mesh);

/// One entry of the face table of a cell mesh (shared by check_volume, boundary_surface and the
/// hex code of quality/: pillow, improve_hexes). Cells are numbered tets first, then hexes. A face
/// is identified by its ids: a triangle by its sorted ids (the last slot padded with 0xffffffff,
/// which no id reaches), a quad by its smallest id, the opposite id and the two others sorted
/// (so the same four ids in another cyclic order are another face); `hi` and `lo` hold these four
/// 32-bit slots. `tag` = ((cell * 8 + local face) * 2 + forward); forward is the cyclic direction
/// of the face relative to its key.
struct CellFace {
  std::uint64_t hi, lo;
  std::uint64_t tag;
  bool same_face(const CellFace& o) const { return hi == o.hi && lo == o.lo; }
  std::int64_t cell() const { return static_cast<std::int64_t>(tag >> 4); }
  int local() const { return static_cast<int>((tag >> 1) & 7u); }  // kTetFaces / kHexFaces
  int forward() const { return static_cast<int>(tag & 1u); }
};

/// Every (cell, local face) of the tets and hexes of `mesh`, sorted by face key and then by tag,
/// so the entries of one face are adjacent and in cell order. Linear time (bucketed by the
/// smallest id); 24 bytes per face (match_faces needs far less). Throws InputError like
/// check_volume.
std::vector<CellFace> cell_faces(const Mesh& mesh);

/// The matching of cell_faces(): the faces in exactly one cell (as (cell, local face), sorted),
/// and the counts of faces in two cells, in more than two, and in two cells traversed the same
/// way. Throws InputError like check_volume.
/// The faces are made and matched in passes over ranges of their smallest vertex id, each pass
/// holding at most `faces_per_pass` face records (24 bytes each; more only where one vertex has
/// more faces), so the memory beyond the mesh is that, 4 bytes per point and the result; each
/// pass reads the cells again (skipping blocks of cells with no face in its range). The result
/// does not depend on faces_per_pass. The default: 2^23 records (192 MB).
struct FaceMatching {
  std::vector<std::pair<std::int64_t, int>> boundary;  // (cell, local face), sorted
  std::int64_t interior = 0, overshared = 0, misoriented = 0;
};
FaceMatching match_faces(const Mesh& mesh);
FaceMatching match_faces(const Mesh& mesh, std::uint64_t faces_per_pass);

/// The faces of the tets and hexes of `volume_mesh` that belong to exactly one cell, oriented
/// outward from that cell (triangles from tets, quads from hexes), each with its cell's material.
/// The points and point tags are copied unchanged, so vertex ids are the same as in the input
/// (points not on the boundary stay, unreferenced). Faces are ordered by cell (tets first).
/// Throws InputError like check_volume.
Mesh boundary_surface(const Mesh& volume_mesh);

}  // namespace octomesh
