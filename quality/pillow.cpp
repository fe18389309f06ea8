// Pillowing: one layer of hexes along the boundary of every material region.
#include "quality/pillow.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/errors.h"
#include "quality/validate.h"

namespace octomesh {

namespace {

using Hex = std::array<std::int32_t, 8>;

struct LayerFace {
  std::int64_t hex;  // the input hex whose face this is
  int face;          // kHexFaces index
  bool boundary;     // on the domain boundary (else on an interface)
};

// The faces of each region's boundary: used by one hex, or by hexes of different regions (from
// the shared face table of quality/validate), ordered by hex and local face.
std::vector<LayerFace> layer_faces(const Mesh& mesh, const std::vector<std::int32_t>& region) {
  const std::vector<CellFace> faces = cell_faces(mesh);
  const auto nt = static_cast<std::int64_t>(mesh.tets.size());
  auto hex_of = [&](const CellFace& f) { return f.cell() - nt; };
  std::vector<LayerFace> out;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i + 1;
    while (j < faces.size() && faces[j].same_face(faces[i])) ++j;
    if (faces[i].cell() < nt) {  // a tet face (pillow works on the hexes only)
      i = j;
      continue;
    }
    if (j - i == 1) {
      out.push_back({hex_of(faces[i]), faces[i].local(), true});
    } else {
      for (size_t a = i; a < j; ++a) {
        bool foreign = false;
        for (size_t b = i; b < j; ++b)
          if (b != a && region[static_cast<size_t>(hex_of(faces[b]))] !=
                            region[static_cast<size_t>(hex_of(faces[a]))])
            foreign = true;
        if (foreign) out.push_back({hex_of(faces[a]), faces[a].local(), false});
      }
    }
    i = j;
  }
  std::sort(out.begin(), out.end(), [](const LayerFace& a, const LayerFace& b) {
    return a.hex != b.hex ? a.hex < b.hex : a.face < b.face;
  });
  return out;
}

std::array<Vec3, 8> corners(const std::vector<Vec3>& pts, const Hex& h) {
  std::array<Vec3, 8> p;
  for (int i = 0; i < 8; ++i) p[i] = pts[static_cast<size_t>(h[i])];
  return p;
}

}  // namespace

Mesh pillow(const Mesh& mesh, const PillowOptions& options, const SurfaceProjector& project,
            PillowStats* stats) {
  if (!(options.depth > 0 && options.depth < 1)) {
    throw InputError("pillow option depth = " + std::to_string(options.depth) +
                     ": accepted (0, 1)");
  }
  check_vertex_ids(mesh);
  const auto& hexes = mesh.hexes.cells;
  for (size_t c = 0; c < hexes.size(); ++c) {
    if (!(hex_scaled_jacobian9(corners(mesh.points, hexes[c])) > tol::kHexValidScaledJacobian)) {
      throw InputError("pillow: input hex " + std::to_string(c) +
                       " is not valid (9-point scaled Jacobian <= " +
                       std::to_string(tol::kHexValidScaledJacobian) + "); accepted: valid hexes");
    }
  }
  PillowStats local;
  PillowStats& st = stats ? *stats : local;
  st = PillowStats{};

  std::vector<std::int32_t> region(hexes.size(), 0);
  if (options.materials)
    for (size_t c = 0; c < hexes.size(); ++c) region[c] = mesh.hexes.material_of(c);
  const std::vector<LayerFace> faces = layer_faces(mesh, region);

  Mesh out = mesh;
  const size_t n0 = mesh.points.size();
  out.point_tags.resize(n0, 0);
  // The L2 copy of (vertex, region).
  std::unordered_map<std::uint64_t, std::int32_t> copy_of;
  auto key = [](std::int32_t v, std::int32_t r) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(r)) << 32) |
           static_cast<std::uint32_t>(v);
  };
  std::vector<std::int32_t> copy_vertex;  // copy index -> original vertex
  std::vector<std::int32_t> copy_region;
  std::vector<char> on_boundary(n0, 0), on_interface(n0, 0);
  for (const LayerFace& f : faces) {
    const Hex& h = hexes[static_cast<size_t>(f.hex)];
    const std::int32_t r = region[static_cast<size_t>(f.hex)];
    for (int k = 0; k < 4; ++k) {
      const std::int32_t v = h[kHexFaces[f.face][k]];
      (f.boundary ? on_boundary : on_interface)[static_cast<size_t>(v)] = 1;
      if (copy_of.emplace(key(v, r), static_cast<std::int32_t>(n0 + copy_vertex.size())).second) {
        copy_vertex.push_back(v);
        copy_region.push_back(r);
      }
    }
    (f.boundary ? st.boundary_faces : st.interface_faces) += 1;
  }
  const size_t nc = copy_vertex.size();
  st.new_points = static_cast<std::int64_t>(nc);

  // Region hexes use the copies.
  for (size_t c = 0; c < hexes.size(); ++c) {
    for (int i = 0; i < 8; ++i) {
      const auto it = copy_of.find(key(hexes[c][i], region[c]));
      if (it != copy_of.end()) out.hexes.cells[c][i] = it->second;
    }
  }
  // The layer hexes: L2 face below, L1 face above (the L1 face is counter-clockwise seen from
  // outside R, i.e. from above, as VTK wants the bottom face).
  for (const LayerFace& f : faces) {
    const Hex& h = hexes[static_cast<size_t>(f.hex)];
    Hex nh;
    for (int k = 0; k < 4; ++k) {
      const std::int32_t v = h[kHexFaces[f.face][k]];
      nh[k] = copy_of.at(key(v, region[static_cast<size_t>(f.hex)]));
      nh[4 + k] = v;
    }
    out.hexes.add(nh, mesh.hexes.material_of(static_cast<size_t>(f.hex)));
  }
  st.new_hexes = static_cast<std::int64_t>(faces.size());

  // Inward target of each copy: far ends of the region's edges at v that leave L1, else the
  // centroid of v's hexes in the region.
  std::vector<char> on_layer(n0, 0);
  for (size_t v = 0; v < n0; ++v) on_layer[v] = on_boundary[v] || on_interface[v];
  std::vector<Vec3> far_sum(nc, Vec3::Zero()), centroid_sum(nc, Vec3::Zero());
  std::vector<int> far_count(nc, 0), centroid_count(nc, 0);
  // Edges of a hex in VTK order: bottom ring, top ring, verticals.
  static constexpr int kEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                        {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  for (size_t c = 0; c < hexes.size(); ++c) {
    const Hex& h = hexes[c];
    Vec3 centre = Vec3::Zero();
    for (std::int32_t v : h) centre += mesh.points[static_cast<size_t>(v)];
    centre /= 8.0;
    for (int i = 0; i < 8; ++i) {
      const auto it = copy_of.find(key(h[i], region[c]));
      if (it == copy_of.end()) continue;
      const size_t ci = static_cast<size_t>(it->second) - n0;
      centroid_sum[ci] += centre;
      ++centroid_count[ci];
    }
    for (const auto& e : kEdges) {
      for (int s = 0; s < 2; ++s) {
        const std::int32_t a = h[e[s]], b = h[e[1 - s]];
        if (on_layer[static_cast<size_t>(b)]) continue;
        const auto it = copy_of.find(key(a, region[c]));
        if (it == copy_of.end()) continue;
        const size_t ci = static_cast<size_t>(it->second) - n0;
        far_sum[ci] += mesh.points[static_cast<size_t>(b)];
        ++far_count[ci];
      }
    }
  }
  std::vector<Vec3> inward(nc);
  for (size_t i = 0; i < nc; ++i) {
    inward[i] = far_count[i] > 0 ? Vec3(far_sum[i] / far_count[i])
                                 : Vec3(centroid_sum[i] / std::max(centroid_count[i], 1));
  }
  std::vector<Vec3> surface(n0);
  std::vector<double> lift(n0, 0.0);  // fraction of the way to the surface
  for (size_t v = 0; v < n0; ++v) {
    surface[v] = mesh.points[v];
    if (on_boundary[v] && project) {
      const Vec3 p = project(mesh.points[v]);
      if (p.allFinite()) {
        surface[v] = p;
        lift[v] = 1.0;
      }
    }
  }
  std::vector<double> depth(nc, options.depth);
  // Fallback direction of a copy whose hexes stay invalid: against the mean outward normal of its
  // L1 faces, one mean edge length deep.
  std::vector<Vec3> normal_sum(nc, Vec3::Zero());
  std::vector<double> edge_sum(nc, 0.0);
  std::vector<int> edge_count(nc, 0);
  std::vector<std::vector<Vec3>> corner_normals(nc);
  for (const LayerFace& f : faces) {
    const Hex& h = hexes[static_cast<size_t>(f.hex)];
    std::array<Vec3, 4> q;
    for (int k = 0; k < 4; ++k) q[k] = mesh.points[static_cast<size_t>(h[kHexFaces[f.face][k]])];
    for (int k = 0; k < 4; ++k) {
      // The quad's own normal at this corner (unit), so every corner counts alike.
      Vec3 n = (q[(k + 1) % 4] - q[k]).cross(q[(k + 3) % 4] - q[k]);
      if (n.norm() > 0) n.normalize();
      const size_t ci = static_cast<size_t>(copy_of.at(
                            key(h[kHexFaces[f.face][k]], region[static_cast<size_t>(f.hex)]))) -
                        n0;
      normal_sum[ci] += n;
      corner_normals[ci].push_back(n);
      edge_sum[ci] += (q[(k + 1) % 4] - q[k]).norm();
      ++edge_count[ci];
    }
  }
  std::vector<char> switched(nc, 0);

  out.points.resize(n0 + nc);
  out.point_tags.resize(n0 + nc, 0);
  for (size_t v = 0; v < n0; ++v) {
    if (on_boundary[v]) out.point_tags[v] |= kTagBoundary;
    if (on_interface[v]) out.point_tags[v] |= kTagInterface;
  }
  for (size_t i = 0; i < nc; ++i) {
    out.point_tags[n0 + i] = mesh.point_tags.size() == n0
                                 ? mesh.point_tags[static_cast<size_t>(copy_vertex[i])] &
                                       ~static_cast<std::uint32_t>(kTagBoundary | kTagInterface)
                                 : 0u;
  }
  auto place = [&] {
    for (size_t v = 0; v < n0; ++v)
      out.points[v] = mesh.points[v] + lift[v] * (surface[v] - mesh.points[v]);
    for (size_t i = 0; i < nc; ++i) {
      const Vec3& x = mesh.points[static_cast<size_t>(copy_vertex[i])];
      out.points[n0 + i] = x + depth[i] * (inward[i] - x);
    }
  };
  // Shrink the moves around invalid hexes until none is left: first the lift of the layer hexes'
  // surface vertices, then the depth of the copies.
  constexpr int kRounds = 40;
  constexpr int kSwitchRound = kRounds / 2;
  const size_t n_old = hexes.size();
  std::vector<char> reduced(nc, 0);
  for (int round = 0;; ++round) {
    place();
    std::int64_t invalid = 0;
    for (size_t c = 0; c < out.hexes.size(); ++c) {
      const Hex& h = out.hexes.cells[c];
      if (hex_scaled_jacobian9(corners(out.points, h)) > tol::kHexValidScaledJacobian) continue;
      ++invalid;
      bool lifted = false;
      if (c >= n_old) {
        for (int k = 4; k < 8; ++k) {
          double& l = lift[static_cast<size_t>(h[k])];
          if (l > 0) {
            l = round + 1 >= kRounds / 2 ? 0.0 : 0.5 * l;
            lifted = true;
          }
        }
      }
      if (lifted) continue;
      for (std::int32_t v : h) {
        if (static_cast<size_t>(v) < n0) continue;
        const size_t i = static_cast<size_t>(v) - n0;
        reduced[i] = 1;
        if (!switched[i] && round + 1 >= kSwitchRound && normal_sum[i].norm() > 0) {
          const Vec3& x = mesh.points[static_cast<size_t>(copy_vertex[i])];
          // Push the direction away from the corner normals it is closest to facing, so that it
          // points into every L1 quad at this vertex where that is possible.
          Vec3 d = -normal_sum[i].normalized();
          for (int it = 0; it < 32; ++it) {
            const Vec3* worst = nullptr;
            double w = -1.0;
            for (const Vec3& n : corner_normals[i]) {
              if (n.dot(d) > w || !worst) {
                w = n.dot(d);
                worst = &n;
              }
            }
            if (!worst || w < -0.3) break;
            d = (d - 0.5 * *worst).normalized();
          }
          inward[i] = x + d * edge_sum[i] / std::max(edge_count[i], 1);
          depth[i] = options.depth;
          switched[i] = 1;
        } else {
          depth[i] = std::max(0.5 * depth[i], 1e-3 * options.depth);
        }
      }
    }
    st.rounds = round + 1;
    if (invalid == 0) break;
    if (round + 1 >= kRounds) {
      for (size_t c = 0; c < out.hexes.size(); ++c) {
        const Hex& h = out.hexes.cells[c];
        if (hex_scaled_jacobian9(corners(out.points, h)) > tol::kHexValidScaledJacobian) continue;
        for (std::int32_t v : h) {
          const size_t u = static_cast<size_t>(v);
          st.failed_vertices.push_back(u < n0 ? v : copy_vertex[u - n0]);
        }
      }
      std::sort(st.failed_vertices.begin(), st.failed_vertices.end());
      st.failed_vertices.erase(std::unique(st.failed_vertices.begin(), st.failed_vertices.end()),
                               st.failed_vertices.end());
      throw MeshingError("pillow: " + std::to_string(invalid) + " hexes stay invalid after " +
                         std::to_string(kRounds) + " rounds of shrinking the layer");
    }
  }
  st.reduced_depth = std::count(reduced.begin(), reduced.end(), 1);
  for (size_t v = 0; v < n0; ++v)
    if (on_boundary[v] && project && lift[v] < 1.0) ++st.unprojected;
  return out;
}

}  // namespace octomesh
