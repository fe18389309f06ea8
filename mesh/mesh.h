// Mesh: points and one flat connectivity block per cell type (struct of arrays).
//
// Orientation conventions (the VTK / Verdict ones, also used by Gmsh and Medit):
//  - triangles and quads: counter-clockwise seen from outside (the normal points outward);
//  - tetrahedron (a, b, c, d) is positive when dot((b - a) x (c - a), d - a) > 0;
//  - hexahedron: 0-1-2-3 is the bottom face, counter-clockwise seen from the top 4-5-6-7, with
//    vertex 4 above 0 (VTK_HEXAHEDRON order).
// Adjacency is derived when needed (quality/), never stored here.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace octomesh {

using Vec3 = Eigen::Vector3d;

/// Bits of Mesh::point_tags.
enum PointTag : std::uint32_t {
  kTagBoundary = 1u << 0,   // on the boundary surface
  kTagFeature = 1u << 1,    // on a sharp edge or corner
  kTagInterface = 1u << 2,  // on an interface between two materials
};

/// Cells of one type. `material` is empty (every cell has material 0) or one id per cell.
/// `other_material` is used by interface surfaces only: the material on the back side of each
/// face (empty otherwise; -1 where the back side is outside every material).
template <int N>
struct CellBlock {
  std::vector<std::array<std::int32_t, N>> cells;
  std::vector<std::int32_t> material;
  std::vector<std::int32_t> other_material;

  size_t size() const { return cells.size(); }
  bool empty() const { return cells.empty(); }
  std::int32_t material_of(size_t i) const { return material.empty() ? 0 : material[i]; }
  void add(const std::array<std::int32_t, N>& c, std::int32_t m = 0) {
    if (!material.empty() || m != 0) {
      material.resize(cells.size(), 0);
      material.push_back(m);
    }
    cells.push_back(c);
  }
};

struct Mesh {
  std::vector<Vec3> points;               // physical coordinates (mm)
  std::vector<std::uint32_t> point_tags;  // empty, or one PointTag bit set per point
  CellBlock<3> tris;
  CellBlock<4> quads;
  CellBlock<4> tets;
  CellBlock<8> hexes;

  size_t cell_count() const { return tris.size() + quads.size() + tets.size() + hexes.size(); }
  bool has_volume_cells() const { return !tets.empty() || !hexes.empty(); }
  bool has_surface_cells() const { return !tris.empty() || !quads.empty(); }
};

}  // namespace octomesh
