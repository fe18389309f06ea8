// Material interfaces in improve_tets (quality/tet_improve.h): a two-label box whose interface is
// the plane z = 2. By default interface vertices are fixed; with move_interfaces and a
// per-vertex projector onto the plane they move along it, the material volumes stay exact, the
// interface triangles stay the same, and vertices where the interface meets the boundary stay.
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <vector>

#include "quality/metrics.h"
#include "quality/predicates.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tests/tet_measures.h"
#include "test_meshes.h"

namespace octomesh {
namespace {

using tet_measures::min_dihedral;
using tet_measures::non_positive;

constexpr int kN = 4;           // a 4^3 Kuhn grid of unit cubes
constexpr double kPlane = 2.0;  // material 0 below, 1 above

bool on_box(const Vec3& p) {
  for (int a = 0; a < 3; ++a)
    if (p[a] == 0.0 || p[a] == kN) return true;
  return false;
}

// The two-label box with its tags, interior vertices jittered in 3-D by up to `jitter`,
// interface vertices inside the box by up to `in_plane` in x and y and `off_plane` in z.
Mesh two_label_box(unsigned seed, double jitter, double in_plane, double off_plane) {
  Mesh m = test_meshes::kuhn_grid(kN);
  for (const auto& t : m.tets.cells) {
    double z = 0.0;
    for (std::int32_t v : t) z += m.points[static_cast<size_t>(v)].z();
    m.tets.material.push_back(z / 4.0 < kPlane ? 0 : 1);
  }
  m.point_tags.assign(m.points.size(), 0);
  for (size_t v = 0; v < m.points.size(); ++v) {
    if (on_box(m.points[v])) m.point_tags[v] |= kTagBoundary;
    if (m.points[v].z() == kPlane) m.point_tags[v] |= kTagInterface;
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (size_t v = 0; v < m.points.size(); ++v) {
    if (on_box(m.points[v])) continue;
    Vec3& p = m.points[v];
    if (m.point_tags[v] & kTagInterface) {
      p += Vec3(in_plane * u(rng), in_plane * u(rng), off_plane * u(rng));
    } else {
      p += jitter * Vec3(u(rng), u(rng), u(rng));
    }
  }
  return m;
}

double material_volume(const Mesh& m, std::int32_t material) {
  double v = 0.0;
  for (size_t t = 0; t < m.tets.size(); ++t) {
    if (m.tets.material[t] != material) continue;
    const auto& c = m.tets.cells[t];
    const Vec3 &a = m.points[static_cast<size_t>(c[0])], &b = m.points[static_cast<size_t>(c[1])],
               &cc = m.points[static_cast<size_t>(c[2])], &d = m.points[static_cast<size_t>(c[3])];
    v += (b - a).cross(cc - a).dot(d - a) / 6.0;
  }
  return v;
}

// The faces between the two materials, as sorted vertex triples (ids mapped by `map` if given).
std::set<std::array<std::int32_t, 3>> interface_triangles(const Mesh& m,
                                                          const std::vector<std::int32_t>& map) {
  std::vector<std::pair<std::array<std::int32_t, 3>, std::int32_t>> faces;
  for (size_t t = 0; t < m.tets.size(); ++t)
    for (const auto& f : kTetFaces) {
      std::array<std::int32_t, 3> k = {m.tets.cells[t][static_cast<size_t>(f[0])],
                                       m.tets.cells[t][static_cast<size_t>(f[1])],
                                       m.tets.cells[t][static_cast<size_t>(f[2])]};
      if (!map.empty())
        for (std::int32_t& v : k) v = map[static_cast<size_t>(v)];
      std::sort(k.begin(), k.end());
      faces.push_back({k, m.tets.material[t]});
    }
  std::sort(faces.begin(), faces.end());
  std::set<std::array<std::int32_t, 3>> out;
  for (size_t i = 0; i + 1 < faces.size(); ++i)
    if (faces[i].first == faces[i + 1].first && faces[i].second != faces[i + 1].second)
      out.insert(faces[i].first);
  return out;
}

TetImproveOptions interface_options(const Mesh& m) {
  TetImproveOptions o;
  o.rounds = 3;
  o.move_interfaces = true;
  // The plane for interface vertices; no projection for the others (box faces stay).
  const std::vector<std::uint32_t> tags = m.point_tags;
  o.project_vertex = [tags](std::int32_t v, const Vec3& p, Vec3* out) {
    if (!(tags[static_cast<size_t>(v)] & kTagInterface)) return false;
    *out = Vec3(p.x(), p.y(), kPlane);
    return true;
  };
  return o;
}

TEST(QualityTetInterfaces, DefaultKeepsInterfaceVerticesFixed) {
  const Mesh original = two_label_box(7, 0.15, 0.4, 0.0);
  Mesh m = original;
  TetImproveOptions o;
  o.rounds = 3;
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_EQ(s.boundary_moves, 0);
  ASSERT_TRUE(s.point_map.empty() || s.point_map.size() == original.points.size());
  int moved = 0;
  for (size_t v = 0; v < original.points.size(); ++v) {
    if (!(original.point_tags[v] & kTagInterface)) continue;
    const size_t now = s.point_map.empty() ? v : static_cast<size_t>(s.point_map[v]);
    moved += m.points[now] != original.points[v];
  }
  EXPECT_EQ(moved, 0);
  // A projector alone does not free them either.
  Mesh p = original;
  TetImproveOptions po = interface_options(original);
  po.move_interfaces = false;
  const TetImproveStats sp = improve_tets(p, po);
  EXPECT_EQ(sp.boundary_moves, 0);
  EXPECT_EQ(p.points, m.points);
  EXPECT_EQ(p.tets.cells, m.tets.cells);
}

TEST(QualityTetInterfaces, InterfaceVerticesMoveAlongThePlane) {
  const Mesh original = two_label_box(7, 0.15, 0.4, 0.0);
  const double before = min_dihedral(original);
  ASSERT_EQ(non_positive(original), 0);
  Mesh fixed = original;
  TetImproveOptions fo;
  fo.rounds = 3;
  improve_tets(fixed, fo);
  Mesh m = original;
  const TetImproveStats s = improve_tets(m, interface_options(original));
  EXPECT_EQ(non_positive(m), 0);
  EXPECT_GE(s.min_dihedral_after, s.min_dihedral_before);
  EXPECT_GE(min_dihedral(m), before);
  // Moving the interface helps: better than with it fixed.
  EXPECT_GT(min_dihedral(m), min_dihedral(fixed) + 1.0)
      << min_dihedral(m) << " vs " << min_dihedral(fixed);
  EXPECT_GT(s.boundary_moves, 0);
  int moved = 0, off_plane = 0, junction_moved = 0, box_moved = 0;
  for (size_t v = 0; v < original.points.size(); ++v) {
    if (!s.point_map.empty() && s.point_map[v] < 0) continue;
    const size_t now = s.point_map.empty() ? v : static_cast<size_t>(s.point_map[v]);
    const std::uint32_t tag = original.point_tags[v];
    const bool changed = m.points[now] != original.points[v];
    if ((tag & kTagInterface) && (tag & kTagBoundary)) junction_moved += changed;
    else if (tag & kTagBoundary) box_moved += changed;
    else if (tag & kTagInterface) {
      moved += changed;
      off_plane += m.points[now].z() != kPlane;
    }
  }
  std::printf("two labels: min dihedral %.2f -> %.2f (interface fixed: %.2f), %d interface "
              "vertices moved, %lld boundary moves\n",
              before, min_dihedral(m), min_dihedral(fixed), moved,
              static_cast<long long>(s.boundary_moves));
  EXPECT_GT(moved, 5);
  EXPECT_EQ(off_plane, 0);
  EXPECT_EQ(junction_moved, 0);
  EXPECT_EQ(box_moved, 0);
  // Material volumes exact (the interface is still the plane), the same interface triangles.
  const double half = kN * kN * kPlane;
  EXPECT_NEAR(material_volume(m, 0), half, 1e-9);
  EXPECT_NEAR(material_volume(m, 1), kN * kN * kN - half, 1e-9);
  EXPECT_EQ(interface_triangles(m, {}), interface_triangles(original, s.point_map));
}

TEST(QualityTetInterfaces, InterfaceVerticesOffThePlaneAreFittedOntoIt) {
  const Mesh original = two_label_box(11, 0.15, 0.2, 0.15);
  Mesh m = original;
  TetImproveOptions o = interface_options(original);
  o.fit_distance = 0.01;
  const TetImproveStats s = improve_tets(m, o);
  EXPECT_EQ(non_positive(m), 0);
  EXPECT_GE(s.min_dihedral_after, s.min_dihedral_before);
  int inside = 0;
  for (size_t v = 0; v < original.points.size(); ++v)
    inside += (original.point_tags[v] & kTagInterface) && !(original.point_tags[v] & kTagBoundary) &&
              std::abs(original.points[v].z() - kPlane) > 0.01;
  ASSERT_GT(inside, 3);
  EXPECT_EQ(s.far_before, inside);
  EXPECT_GT(s.fits, 0);
  EXPECT_LT(s.far_after, s.far_before);
  std::printf("two labels off the plane: %lld far, %lld fitted, %lld left\n",
              static_cast<long long>(s.far_before), static_cast<long long>(s.fits),
              static_cast<long long>(s.far_after));
  // Every fitted or smoothed interface vertex is on the plane; the others did not move.
  int wrong = 0;
  for (size_t v = 0; v < original.points.size(); ++v) {
    if (!(original.point_tags[v] & kTagInterface)) continue;
    const size_t now = s.point_map.empty() ? v : static_cast<size_t>(s.point_map[v]);
    const bool changed = m.points[now] != original.points[v];
    wrong += changed && m.points[now].z() != kPlane;
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(interface_triangles(m, {}), interface_triangles(original, s.point_map));
}

}  // namespace
}  // namespace octomesh
