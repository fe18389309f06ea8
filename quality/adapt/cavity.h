// The unique cavity operator (seeds/000 "Insertion of P", "Validity principle", "Cavity-based
// operators"): remove a set C of tets and reconnect the boundary of C to one point P,
//   H_{k+1} = H_k - C + cone(P, boundary faces of C not containing P).
// If H_k is valid, C is connected by faces and P sees every reconnected face from inside C (each
// new tet positive by the exact orient3d), H_{k+1} is valid. Different initial cavities give the
// classical operators: edge split (C = shell(A, B), P on AB), edge collapse (C = ball(B), P = A),
// vertex move (C = ball(A), P = A at its new place), face swap 2-3 (C = the two tets of a face,
// P = an apex) and edge swap (C = shell(A, B), P = a vertex of the ring).
//
// When some new tet is not positive, the cavity is corrected before anything changes: a tet of C
// that is not part of the initial cavity and holds the offending face is taken out (shrink), else
// the tet across the offending face is added (grow), until every new tet is positive or the
// cavity is refused.
//
// On the boundary the operator also re-inserts P into the surface: the boundary faces of C that
// contain P, a removed vertex or the removed edge (the "surface cavity") are replaced by the cone
// of P over the surface cavity's rim. Each new boundary face takes the patch of the old face across
// its rim edge and must keep that face's normal (tol::kAdaptSurfaceNormalCos); a ridge edge may
// disappear only with a removed vertex or edge, and new ridge edges only join ridge vertices.
//
// A cavity that cannot be used is a status value, not an exception; the mesh changes only in
// apply_cavity, after every check passed.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "quality/adapt/adapt_mesh.h"

namespace octomesh {

enum class CavityStatus {
  kOk = 0,
  kInvisible,      // some new tet is not positive and correction failed
  kRemovesVertex,  // a vertex that must survive would disappear (or a removed one would stay)
  kMaterial,       // the cavity would span two materials
  kNotConforming,  // the reconnected faces do not match the cavity's boundary
  kSurface,        // the new boundary faces leave the surface, cross a ridge or lose one
  kFeature,        // the operator is not allowed on this kind of vertex / edge
  kTooLarge,       // correction grew the cavity beyond the limit
  kQuality,        // every check passed but the acceptance criteria (quality, length) did not
  kStale,          // the request names a dead tet or vertex, or an edge that no longer exists
};

const char* to_string(CavityStatus s);

/// What to re-insert and where.
struct CavityRequest {
  std::vector<std::int32_t> tets;  // the initial cavity (live tets; never taken out)
  std::int32_t point = -1;         // existing vertex re-inserted (collapse target, moved or
                                   // swapped vertex), or -1 for a new vertex
  Vec3 position = Vec3::Zero();    // where P is (for an existing vertex: its new place)
  Mat3 metric = Mat3::Identity();  // the metric at P (new or moved vertex)
  Mat3 log_metric = Mat3::Zero();  // its logarithm (metric_log(metric); set both together)
  VertexKind kind = VertexKind::kInterior;              // kind of a new vertex
  std::vector<std::int32_t> removed_vertices;           // must disappear (collapse: B)
  std::array<std::int32_t, 2> removed_edge = {-1, -1};  // must disappear (split: AB)
  int max_corrections = 16;                             // shrink/grow steps allowed
  size_t max_tets = 128;                                // cavity size limit after growth
};

/// A checked re-connection, ready to apply.
struct CavityPlan {
  std::vector<std::int32_t> cavity;                            // tets removed
  std::vector<std::array<std::int32_t, 4>> new_tets;           // P is written as -2 when new
  std::vector<std::pair<FaceKey, std::int32_t>> new_boundary;  // faces (P as -2) and patches
  std::vector<FaceKey> old_boundary;                           // boundary faces removed
  std::vector<EdgeKey> lost_ridges;
  std::vector<std::pair<std::int32_t, std::int32_t>> new_ridges;  // P as -2 when new
  std::int32_t material = 0;
  int corrections = 0;
};

/// Plans the re-connection of `req` on `am` without changing it. kOk: `plan` is filled.
CavityStatus plan_cavity(const AdaptMesh& am, const CavityRequest& req, CavityPlan* plan);

/// Applies a plan made by plan_cavity on the same, unchanged mesh. Returns the id of P.
std::int32_t apply_cavity(AdaptMesh& am, const CavityRequest& req, const CavityPlan& plan);

/// Acceptance criteria of an operator in the metric (checked on the planned tets before applying).
struct AcceptCriteria {
  /// Every new tet must have quality >= min(min_quality, relative * worst quality of the removed
  /// tets).
  double min_quality = 0.0;
  double relative = 1.0;
  /// When true the worst new quality must also exceed the worst removed one by `improve_by`.
  bool improve = false;
  double improve_by = 1e-3;
  /// Metric length of every new edge at P must be <= this.
  double max_edge = std::numeric_limits<double>::infinity();
};

/// Worst and new quality of a plan: min over the removed tets and over the new ones (P placed as
/// in `req`).
std::pair<double, double> plan_qualities(const AdaptMesh& am, const CavityRequest& req,
                                         const CavityPlan& plan);

/// Plans `req` and checks `c` on it without changing the mesh: kOk when it may be applied
/// (apply_cavity(am, req, *plan)). `new_worst`, when not null, receives the worst quality of the
/// planned tets whenever the plan itself succeeded (also when the criteria refuse it).
CavityStatus check_request(const AdaptMesh& am, const CavityRequest& req, const AcceptCriteria& c,
                           CavityPlan* plan, double* new_worst);

/// The requests of the operators below, built without changing the mesh (kOk when `out` is
/// filled; the refusals before planning: kStale, kFeature, kSurface).
CavityStatus split_request(const AdaptMesh& am, std::int32_t a, std::int32_t b,
                           CavityRequest* out);
CavityStatus collapse_request(const AdaptMesh& am, std::int32_t remove_b, std::int32_t keep_a,
                              CavityRequest* out);
CavityStatus move_request(const AdaptMesh& am, std::int32_t v, const Vec3& position,
                          const Mat3& metric, const Mat3* log_metric, CavityRequest* out);

/// Splits edge ab at its metric midpoint (edge_metric_midpoint; a boundary point is projected on
/// its patch), the new metric log-interpolated. kOk when done. `new_vertex` receives the id.
CavityStatus split_edge(AdaptMesh& am, std::int32_t a, std::int32_t b, const AcceptCriteria& c,
                        std::int32_t* new_vertex = nullptr);

/// Collapses edge ab by removing `b` and re-inserting `a` into ball(b). Refused for corners, for a
/// ridge vertex unless ab is a ridge edge, for a surface vertex unless ab is a boundary edge.
CavityStatus collapse_edge(AdaptMesh& am, std::int32_t remove_b, std::int32_t keep_a,
                           const AcceptCriteria& c);

/// Moves vertex v to `position` with metric `metric` (C = ball(v)). Refused (kFeature) for ridge
/// and corner vertices; a surface vertex must be given a point on the input triangles of its patch
/// (within tol::kAdaptOnSurface, else kSurface).
/// `log_metric`, when given, is metric_log(metric) (saves its computation).
CavityStatus move_vertex(AdaptMesh& am, std::int32_t v, const Vec3& position, const Mat3& metric,
                         const AcceptCriteria& c, const Mat3* log_metric = nullptr);

/// Edge swap of the interior edge ab: C = shell(a, b), P = each vertex of the ring in turn; the
/// best accepted configuration is applied. Refused for boundary edges.
CavityStatus swap_edge(AdaptMesh& am, std::int32_t a, std::int32_t b, const AcceptCriteria& c);

/// Face swap 2-3 of the interior face f of tet t: C = t and its neighbour across f, P = the apex
/// of t opposite f.
CavityStatus swap_face(AdaptMesh& am, std::int32_t t, int f, const AcceptCriteria& c);

}  // namespace octomesh
