// 3-refinement templates of a cube by its marked corners (seeds/003 "Step 3.2: 3D Decomposition",
// Method 2 and its look-up table, after Zhang and Bajaj, CMAME 2006; Schneiders 1996): a cube
// whose marked corners are none, one corner, the two ends of one edge, the four corners of one
// face or all eight is split into 1, 4, 11, 22 or 27 hexahedra. Every other set of marks has no
// template (the cube must be refined instead).
//
// The split of each face of the cube depends only on which of that face's corners are marked,
// so two cubes sharing a face split it the same way:
//   no mark:        the face itself;
//   one corner v:   a square of side 1/3 at v and two quads (v's "corner pattern");
//   one edge:       three squares of side 1/3 along the edge, then the edge-to-edge transition
//                   (two points at 1/3 and 2/3 along the edge, 2/3 of the way across, four
//                   quads);
//   four corners:   3 x 3 squares.
// Templates (unit cube, marks in canonical position, the others by the 48 symmetries):
//   corner (0,0,0):    the 1/3 cube at the corner and one hex from each of its three inner faces
//                      to the opposite face of the cube (4);
//   edge along x:      the 1/3 x 1/3 bar along the edge split in 3, and over each of its two inner
//                      sides the transition extruded across to the far face (2 x 4; 11);
//   face z = 0:        the 3 x 3 slab of height 1/3, and over it the 3 x 3 -> 1 block: the nine
//                      hexes above the slab's squares, their tops forming a 3 x 3 grid whose
//                      corners are the cube's top corners, and four hexes over that grid (two
//                      along the y = 0 and y = 1 rows, one in the middle row, one under the
//                      top face) (9 + 13 = 22);
//   all eight:         3 x 3 x 3 cubes (27).
// Coordinates are integers in sixths of the cube's side (0..6): every point on the cube's
// boundary is at a multiple of 1/3.
//
// The adaptive mesher (hexahedralize_adaptive) uses only transition_block(), in a pillow layer:
// marks alone cannot coarsen a region enclosed by finer cubes (the enclosed region's extreme cube
// has finer neighbours across three faces, seven marks, for which there is no template, and
// refining it exposes the next one). hex_template() serves the tests and quad_template(), whose
// face splits the adaptive quad surfaces use (hexmesh/adaptive_quads.h).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace octomesh {

enum class HexTemplateKind : std::uint8_t { kNone, kCorner, kEdge, kFace, kFull, kInvalid };

struct HexTemplate {
  HexTemplateKind kind = HexTemplateKind::kInvalid;
  std::vector<std::array<int, 3>> points;     // sixths of the cube's side, per axis
  std::vector<std::array<int, 8>> hexes;      // indices into points, VTK order, positive
};

/// The 3 x 3 -> 1 block of the face template alone, in its own unit cube: the face z = 0 split
/// 3 x 3, the face z = 1 whole, the four sides split by the edge-to-edge transition with its split
/// edge on z = 0 and its two inner points at z = 1/2 (13 hexes, corners in VTK order, positive).
/// Every point has x, y in {0, 1/3, 2/3, 1} and z in {0, 1/4, 1/2, 1}: z = 0 the 4 x 4 grid,
/// z = 1/2 the side points, z = 1/4 the four inner points, z = 1 the four corners.
const std::vector<std::array<std::array<double, 3>, 8>>& transition_block();

/// The split of one face (a quad of a quad mesh) by its marked corners: the faces of
/// hex_template() that lie on the cube's face z = 0 when the cube's marks are the face's (corner c
/// at x = c & 1, y = c >> 1 & 1, bits 0..3), so a face is split as the 3-D templates split it
/// (seeds/003 "Step 2.1", Method 3 without its two-opposite and three-corner cases): no mark, 1
/// quad; one corner, 3; the two ends of one edge, 7; all four, 9. Two opposite corners or three
/// have no template (kind kInvalid, no quads). Corners in thirds of the side (0..3), counter-
/// clockwise in (x, y). Thread-safe (a table built once).
struct QuadTemplate {
  HexTemplateKind kind = HexTemplateKind::kInvalid;
  std::vector<std::array<std::array<int, 2>, 4>> quads;
};
const QuadTemplate& quad_template(std::uint8_t marks);

/// The template of a cube whose corner c (bits x = c & 1, y = c >> 1 & 1, z = c >> 2 & 1) is
/// marked when bit c of `marks` is set. kind == kInvalid (no points, no hexes) when the marks are
/// not one of the five cases. Thread-safe (a table built once).
const HexTemplate& hex_template(std::uint8_t marks);

}  // namespace octomesh
