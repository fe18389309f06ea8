// AdaptMesh: the mutable tet mesh the metric adapter works on, with a metric per vertex and the
// boundary structure it must keep (surface patches separated by ridges, corners, material
// interfaces). Built from any Mesh with tets (octomesh's own, or read from .mesh/.meshb/.msh/.vtu)
// and turned back into a Mesh at the end.
//
// Storage (in the spirit of a flat struct of arrays): tets in one array with a free list (a dead
// tet has v[0] == -1), the ball of every vertex (ids of the live tets that use it), a hash map of
// the boundary faces to their patch id, and a hash set of the ridge edges.
#pragma once

#include <array>
#include <cstdint>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "mesh/mesh.h"
#include "quality/adapt/metric.h"

namespace octomesh {

/// What a vertex may do. Corners (and material-interface vertices) never move and are never
/// removed; ridge vertices are removed only by a collapse along a ridge edge and do not move;
/// surface vertices stay on their patch; interior vertices are free.
enum class VertexKind : std::uint8_t { kInterior = 0, kSurface = 1, kRidge = 2, kCorner = 3 };

/// Sorted vertex ids of a face / an edge, used as hash keys.
using FaceKey = std::array<std::int32_t, 3>;
using EdgeKey = std::uint64_t;
FaceKey face_key(std::int32_t a, std::int32_t b, std::int32_t c);
EdgeKey edge_key(std::int32_t a, std::int32_t b);

struct FaceKeyHash {
  size_t operator()(const FaceKey& k) const {
    std::uint64_t h = static_cast<std::uint32_t>(k[0]);
    h = h * 0x9E3779B97F4A7C15ull ^ static_cast<std::uint32_t>(k[1]);
    h = h * 0x9E3779B97F4A7C15ull ^ static_cast<std::uint32_t>(k[2]);
    return static_cast<size_t>(h ^ (h >> 29));
  }
};

/// A bounding-volume tree over some of the input boundary triangles (those of one patch), for
/// closest-point queries: boxes split at the median centroid along their longest axis, leaves of
/// at most kLeafSize triangles.
struct TriangleTree {
  static constexpr int kLeafSize = 4;
  struct Node {
    Vec3 lo, hi;                 // bounding box
    std::int32_t first = 0;      // leaf: first index into `order`; inner: left child node
    std::int32_t count = 0;      // leaf: number of triangles; inner: 0
    std::int32_t right = -1;     // inner: right child node
  };
  std::vector<Node> nodes;
  std::vector<std::int32_t> order;  // triangle ids (into AdaptMesh::input_tris)
};

struct AdaptMesh {
  std::vector<Vec3> points;
  std::vector<Mat3> metric;      // M per vertex
  std::vector<Mat3> log_metric;  // log M per vertex (for log-Euclidean means)
  std::vector<VertexKind> kind;
  std::vector<char> vertex_alive;
  std::vector<std::array<std::int32_t, 4>> tets;  // positive orientation; dead: [0] == -1
  std::vector<std::int32_t> material;             // one per tet slot
  std::vector<double> quality;                    // tet_quality per live tet slot (cached)
  std::vector<std::vector<std::int32_t>> ball;    // vertex -> live tets using it
  std::vector<std::int32_t> free_tets;
  // Change stamps: `clock` counts the applied cavities; vertex_stamp[v] is the clock of the last
  // cavity that removed or created a tet at v (so a local operation that failed on tets whose
  // vertices all have older stamps would fail again and can be skipped).
  std::uint64_t clock = 1;
  std::vector<std::uint64_t> vertex_stamp;
  std::unordered_map<FaceKey, std::int32_t, FaceKeyHash> boundary_patch;  // boundary face -> patch
  std::unordered_set<EdgeKey> ridges;  // boundary edges between two different patches
  // The input boundary triangles (positions copied), by patch, for projecting new boundary points.
  std::vector<std::array<Vec3, 3>> input_tris;
  std::vector<std::int32_t> input_tri_patch;
  std::vector<TriangleTree> patch_tree;  // by patch id, over input_tris
  // The input ridge edges (positions copied) with the two patches they separate (low, high).
  std::vector<std::array<Vec3, 2>> input_ridges;
  std::vector<std::pair<std::int32_t, std::int32_t>> input_ridge_patches;

  std::int64_t live_tets() const {
    return static_cast<std::int64_t>(tets.size() - free_tets.size());
  }
  bool tet_alive(std::int32_t t) const { return tets[t][0] >= 0; }
};

/// Builds the AdaptMesh of the tets of `mesh` with one metric per point.
/// Boundary faces are the tet faces in one tet; faces between tets of different materials are
/// interfaces: their vertices become corners (fixed). Boundary faces are grouped into patches by
/// flooding across edges where the angle between the face normals is at most `ridge_angle_deg`;
/// edges between patches are ridges; a vertex on 3 or more ridge edges, or on exactly 1, or on a
/// non-manifold boundary, is a corner; on 2 ridge edges a ridge vertex.
/// Throws InputError when the mesh has no tets, a tet is not positive (exact orient3d), the ids are
/// out of range, a face is in more than two tets, or field.size() != mesh.points.size().
AdaptMesh make_adapt_mesh(const Mesh& mesh, const MetricField& field, double ridge_angle_deg);

/// The live vertices and tets as a Mesh (compacted, materials kept), with the boundary faces as
/// triangles whose material is the patch id + 1 (Medit references), and the metric of the kept
/// vertices in `field` when not null.
Mesh to_mesh(const AdaptMesh& am, MetricField* field = nullptr, bool with_boundary = true);

/// The tet across face `f` (local index into kTetFaces of quality/validate.h) of live tet `t`,
/// or -1 on the boundary.
std::int32_t face_neighbor(const AdaptMesh& am, std::int32_t t, int f);

/// The live tets holding both a and b (the shell of edge ab), unordered.
std::vector<std::int32_t> edge_shell(const AdaptMesh& am, std::int32_t a, std::int32_t b);

/// True when edge ab lies on the boundary surface (one of its shell's faces is a boundary face).
bool is_boundary_edge(const AdaptMesh& am, std::int32_t a, std::int32_t b);

/// The patches of the boundary faces around vertex v (sorted, unique; empty for interior).
std::vector<std::int32_t> vertex_patches(const AdaptMesh& am, std::int32_t v);

/// The metric of the tet (log-Euclidean mean of its 4 vertex metrics) and its mean-ratio quality
/// in that metric (tet_quality_in_metric).
double tet_quality(const AdaptMesh& am, const std::array<std::int32_t, 4>& t);

/// The cached quality of live tet slot t (kept up to date by make_adapt_mesh and apply_cavity;
/// refresh_quality after changing a vertex's metric outside the cavity operator).
inline double tet_quality(const AdaptMesh& am, std::int32_t t) { return am.quality[t]; }
void refresh_quality(AdaptMesh& am, std::int32_t v);

/// Metric length of edge ab (edge_length of metric.h).
double edge_length(const AdaptMesh& am, std::int32_t a, std::int32_t b);

/// The distinct edges of the live tets.
std::vector<std::pair<std::int32_t, std::int32_t>> live_edges(const AdaptMesh& am);

/// The closest point to p on the input boundary triangles of `patch` (through the patch's
/// TriangleTree). Returns p when the patch has no triangle.
Vec3 project_to_patch(const AdaptMesh& am, std::int32_t patch, const Vec3& p);

/// The closest point to p on the input ridge edges between patches a and b (brute force over
/// them; ridge splits are rare). Returns p when there is none.
Vec3 project_to_ridge(const AdaptMesh& am, std::int32_t patch_a, std::int32_t patch_b,
                      const Vec3& p);

}  // namespace octomesh
