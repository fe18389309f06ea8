// Pillowing of hexahedral meshes (seeds/003 "Quality Improvement: Pillowing"): one layer of hexes
// inserted along the boundary of every material region, so that no hex has more than one face on
// the domain boundary (or on a material interface).
//
// For each region R (the hexes of one material, or all hexes) the faces on its boundary (used by
// one hex, or by two hexes of different materials) form the surface layer L1. Each vertex of L1
// gets a copy for R (layer L2); R's hexes use the copies, and each L1 face (a, b, c, d) becomes the
// hex (a', b', c', d', a, b, c, d) between L2 and L1. The L1 vertices keep their ids (shared by
// the regions meeting there, and by the mesh's surface cells). Works on any hex mesh; depends on
// mesh/ only.
#pragma once

#include <cstdint>
#include <vector>

#include "mesh/mesh.h"
#include "quality/hex_improve.h"

namespace octomesh {

struct PillowOptions {
  /// Each L2 copy starts this fraction of the way from its L1 vertex to the mean of the far ends
  /// of the vertex's edges that leave L1 inside R (or the centroid of its hexes in R when every
  /// neighbour is on L1); in (0, 1).
  double depth = 0.4;
  /// Pillow along the interfaces between materials too (when the hexes carry materials).
  bool materials = true;
};

struct PillowStats {
  std::int64_t boundary_faces = 0;   // L1 faces on the domain boundary (summed over regions)
  std::int64_t interface_faces = 0;  // L1 faces on material interfaces (each side counted)
  std::int64_t new_hexes = 0;        // = boundary_faces + interface_faces
  std::int64_t new_points = 0;       // L2 copies
  std::int64_t reduced_depth = 0;    // L2 copies moved less than `depth` to keep hexes valid
  std::int64_t unprojected = 0;      // boundary L1 vertices not (fully) moved onto the surface
  int rounds = 0;                    // validity rounds used
  /// When pillow() throws MeshingError: the input vertices of the hexes left invalid (of the
  /// copies: their L1 vertex), sorted.
  std::vector<std::int32_t> failed_vertices;
};

/// Returns `mesh` with one pillow layer around every region. Domain-boundary L1 vertices are
/// moved onto the surface by `project` when it is set (as far as validity allows: the move is
/// halved while a hex around it is invalid); interface vertices stay. The L2 copies are moved in
/// by `depth`, halved per copy while a hex around it is invalid. Afterwards every hex has a
/// 9-point scaled Jacobian > tol::kHexValidScaledJacobian, and every hex has at most one face on
/// the domain boundary (exactly one for the new hexes). Point tags: L1 vertices on the domain
/// boundary get kTagBoundary, L1 vertices on interfaces kTagInterface; copies carry their
/// vertex's other tags. Materials of the new hexes: their region's.
/// \pre every hex of `mesh` is valid in that sense.
/// Throws InputError when an id is out of range, an option is out of range, or a hex of the input
/// is not valid (the message names it). Throws MeshingError when no depth keeps every hex valid.
Mesh pillow(const Mesh& mesh, const PillowOptions& options, const SurfaceProjector& project,
            PillowStats* stats = nullptr);

}  // namespace octomesh
