// fill_cavity (tetmesh/kernel_repair.h): cavities that need added points (Schoenhardt's twisted
// prism) and that no single point sees (a twisted triangular tube bent round three quarters of a
// circle) are filled with positive tets, conforming, bounded by exactly the given faces, of the
// cavity's exact volume; repair_by_kernels uses it where a region has no kernel; a surface that
// intersects itself is refused.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include "quality/predicates.h"
#include "tetmesh/kernel_repair.h"

namespace octomesh {
namespace {

using Tet = std::array<std::int32_t, 4>;
using Tri = std::array<std::int32_t, 3>;

constexpr double kPi = 3.14159265358979323846;

struct Cavity {
  std::vector<Vec3> points;
  std::vector<Tri> faces;  // the cavity on their positive side
};

// A triangular tube: `sections` + 1 triangles (radius r) centred on the arc of radius R round the
// z axis from angle 0 to `arc`, each turned by `twist` about the arc's tangent from the one
// before; each side quad split along its reflex diagonal (the one along which the quad folds
// inwards: Schoenhardt's choice), the two end triangles closing it. R = 0: a straight tube along
// z of length 1 per section instead.
Cavity twisted_tube(int sections, double arc, double big_r, double r, double twist) {
  Cavity c;
  std::vector<Vec3> centre;
  for (int s = 0; s <= sections; ++s) {
    const double u = arc * s / sections;
    Vec3 o, t, n1, n2;  // centre, tangent, section frame
    if (big_r > 0.0) {
      o = Vec3(big_r * std::cos(u), big_r * std::sin(u), 0.0);
      t = Vec3(-std::sin(u), std::cos(u), 0.0);
      n1 = Vec3(std::cos(u), std::sin(u), 0.0);
    } else {
      o = Vec3(0.0, 0.0, s);
      t = Vec3(0.0, 0.0, 1.0);
      n1 = Vec3(1.0, 0.0, 0.0);
    }
    n2 = t.cross(n1);
    centre.push_back(o);
    for (int k = 0; k < 3; ++k) {
      const double w = 2.0 * kPi * k / 3.0 + twist * s;
      c.points.push_back(o + r * (std::cos(w) * n1 + std::sin(w) * n2));
    }
  }
  auto id = [](int s, int k) { return static_cast<std::int32_t>(3 * s + (k % 3)); };
  // Oriented so that `inside` is on the positive side.
  auto add = [&](Tri f, const Vec3& inside) {
    if (orient3d(c.points[f[0]], c.points[f[1]], c.points[f[2]], inside) < 0) std::swap(f[1], f[2]);
    c.faces.push_back(f);
  };
  for (int s = 0; s < sections; ++s) {
    const Vec3 mid = 0.5 * (centre[s] + centre[s + 1]);
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a0 = id(s, k), a1 = id(s, k + 1), b0 = id(s + 1, k), b1 = id(s + 1, k + 1);
      // Split along a0-b1 or a1-b0: the one where the quad's fourth corner lies on the outer
      // side of the first triangle's plane (a reflex edge: a convex one has it inside).
      Tri t1{a0, a1, b1}, t2{a0, b1, b0};
      if (orient3d(c.points[t1[0]], c.points[t1[1]], c.points[t1[2]], mid) < 0) std::swap(t1[1], t1[2]);
      if (orient3d(c.points[t1[0]], c.points[t1[1]], c.points[t1[2]], c.points[b0]) > 0) {
        t1 = {a0, a1, b0};
        t2 = {a1, b1, b0};
      }
      add(t1, mid);
      add(t2, mid);
    }
  }
  add({id(0, 0), id(0, 1), id(0, 2)}, centre[1]);
  add({id(sections, 0), id(sections, 1), id(sections, 2)}, centre[sections - 1]);
  return c;
}

// Every directed edge once, its reverse once: a closed, consistently oriented surface.
bool closed_and_oriented(const std::vector<Tri>& faces) {
  std::map<std::pair<std::int32_t, std::int32_t>, int> directed;
  for (const Tri& f : faces)
    for (int k = 0; k < 3; ++k) ++directed[{f[k], f[(k + 1) % 3]}];
  for (const auto& [e, n] : directed) {
    if (n != 1) return false;
    const auto it = directed.find({e.second, e.first});
    if (it == directed.end() || it->second != 1) return false;
  }
  return true;
}

// The cavity's volume by the divergence theorem (faces oriented inwards).
double enclosed_volume(const std::vector<Vec3>& p, const std::vector<Tri>& faces) {
  double v = 0.0;
  for (const Tri& f : faces) v -= p[f[0]].dot(p[f[1]].cross(p[f[2]])) / 6.0;
  return v;
}

double tet_volume(const std::vector<Vec3>& p, const Tet& t) {
  return (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]).dot(p[t[3]] - p[t[0]]) / 6.0;
}

// Everything fill_cavity promises: every tet positive (exact), every face of a tet either one of
// the cavity's faces (once, with the cavity's orientation: the tet on its positive side) or shared
// by exactly two tets in opposite directions, and the tets' volume the cavity's.
void expect_filled(const std::vector<Vec3>& p, const std::vector<Tri>& cavity,
                   const std::vector<Tet>& tets) {
  ASSERT_FALSE(tets.empty());
  std::int64_t bad = 0;
  double volume = 0.0;
  std::map<std::pair<std::int32_t, std::int32_t>, int> directed;  // of faces seen from inside
  std::map<Tri, int> faces;                                         // canonical rotation -> count
  auto rotation = [](Tri f) {
    while (f[0] > f[1] || f[0] > f[2]) f = {f[1], f[2], f[0]};
    return f;
  };
  for (const Tet& t : tets) {
    bad += orient3d(p[t[0]], p[t[1]], p[t[2]], p[t[3]]) > 0 ? 0 : 1;
    volume += tet_volume(p, t);
    // The faces with the tet on their positive side.
    for (const Tri& f : {Tri{t[1], t[3], t[2]}, Tri{t[0], t[2], t[3]}, Tri{t[1], t[0], t[3]},
                         Tri{t[0], t[1], t[2]}})
      ++faces[rotation(f)];
  }
  EXPECT_EQ(bad, 0);
  std::map<Tri, int> expected;
  for (const Tri& f : cavity) ++expected[rotation(f)];
  std::int64_t unmatched = 0, overshared = 0;
  for (const auto& [f, n] : faces) {
    const Tri reverse = rotation({f[0], f[2], f[1]});
    const auto r = faces.find(reverse);
    const int opposite = r == faces.end() ? 0 : r->second;
    if (n != 1) ++overshared;
    if (opposite == 0 && expected.count(f) == 0) ++unmatched;  // a boundary face not the cavity's
    if (opposite != 0 && expected.count(f) != 0) ++unmatched;  // a cavity face inside the tets
  }
  for (const auto& [f, n] : expected) EXPECT_EQ(faces.count(f), 1u);
  EXPECT_EQ(overshared, 0);
  EXPECT_EQ(unmatched, 0);
  const double exact = enclosed_volume(p, cavity);
  EXPECT_NEAR(volume, exact, 1e-12 * exact);
}

// For a cavity star-shaped from o (every face sees o): x lies outside when some face whose cone
// from o holds x has x on its negative side (exact signs).
bool outside_star(const Cavity& c, const Vec3& o, const Vec3& x) {
  for (const Tri& f : c.faces) {
    const Vec3 centroid = (c.points[f[0]] + c.points[f[1]] + c.points[f[2]]) / 3.0;
    bool in_cone = true;
    for (int k = 0; k < 3 && in_cone; ++k) {
      const Vec3& u = c.points[f[k]];
      const Vec3& v = c.points[f[(k + 1) % 3]];
      in_cone = orient3d(o, u, v, x) * orient3d(o, u, v, centroid) >= 0;
    }
    if (in_cone && orient3d(c.points[f[0]], c.points[f[1]], c.points[f[2]], x) < 0) return true;
  }
  return false;
}

TEST(CavityFill, SchoenhardtPrismNeedsAnAddedPoint) {
  const Cavity c = twisted_tube(1, 0.0, 0.0, 1.0, kPi / 6.0);
  ASSERT_EQ(c.points.size(), 6u);
  ASSERT_EQ(c.faces.size(), 8u);
  ASSERT_TRUE(closed_and_oriented(c.faces));
  ASSERT_TRUE(cavity_is_embedded(c.points, c.faces));
  const Vec3 o(0.0, 0.0, 0.5);
  for (const Tri& f : c.faces) ASSERT_GT(orient3d(c.points[f[0]], c.points[f[1]], c.points[f[2]], o), 0);
  // Every tet of four of its corners has an edge whose midpoint lies outside (Schoenhardt): no
  // filling without an added point.
  auto is_edge = [&](int u, int v) {
    for (const Tri& f : c.faces)
      for (int k = 0; k < 3; ++k)
        if ((f[k] == u && f[(k + 1) % 3] == v) || (f[k] == v && f[(k + 1) % 3] == u)) return true;
    return false;
  };
  auto sticks_out = [&](int u, int v) {
    return !is_edge(u, v) && outside_star(c, o, 0.5 * (c.points[u] + c.points[v]));
  };
  for (int a = 0; a < 6; ++a)
    for (int b = a + 1; b < 6; ++b)
      for (int d = b + 1; d < 6; ++d)
        for (int e = d + 1; e < 6; ++e) {
          const bool out = sticks_out(a, b) || sticks_out(a, d) || sticks_out(a, e) ||
                           sticks_out(b, d) || sticks_out(b, e) || sticks_out(d, e);
          EXPECT_TRUE(out) << a << b << d << e;
        }
  std::vector<Vec3> p = c.points;
  std::vector<Tet> tets;
  std::int64_t steiner = 0;
  ASSERT_TRUE(fill_cavity(p, c.faces, &tets, &steiner));
  EXPECT_GT(steiner, 0);
  EXPECT_EQ(p.size(), c.points.size() + static_cast<size_t>(steiner));
  expect_filled(p, c.faces, tets);
}

TEST(CavityFill, TwistedTubeThatNoPointSeesIsFilled) {
  // Twelve Schoenhardt sections round three quarters of a circle: no kernel.
  const Cavity c = twisted_tube(12, 1.5 * kPi, 4.0, 1.0, kPi / 6.0);
  ASSERT_EQ(c.faces.size(), 12u * 6u + 2u);
  ASSERT_TRUE(closed_and_oriented(c.faces));
  ASSERT_TRUE(cavity_is_embedded(c.points, c.faces));
  Vec3 at;
  EXPECT_FALSE(kernel_centre(c.points, c.faces, &at));
  std::vector<Vec3> p = c.points;
  std::vector<Tet> tets;
  std::int64_t steiner = 0;
  ASSERT_TRUE(fill_cavity(p, c.faces, &tets, &steiner));
  std::printf("tube: %zu tets, %lld added points\n", tets.size(), static_cast<long long>(steiner));
  EXPECT_GE(steiner, 12);  // at least one per Schoenhardt section
  expect_filled(p, c.faces, tets);
}

TEST(CavityFill, SelfIntersectingSurfaceIsRefused) {
  // Two tetrahedra's surfaces, one poking through the other: closed and oriented, not embedded.
  Cavity c;
  c.points = {Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0, 2, 0), Vec3(0, 0, 2),
              Vec3(0.5, 0.5, 0.5), Vec3(3, 0.5, 0.5), Vec3(0.5, 3, 0.5), Vec3(0.5, 0.5, 3)};
  for (int base : {0, 4}) {
    const Vec3 inside = (c.points[base] + c.points[base + 1] + c.points[base + 2] + c.points[base + 3]) / 4.0;
    for (const Tri& f : {Tri{0, 1, 2}, Tri{0, 1, 3}, Tri{0, 2, 3}, Tri{1, 2, 3}}) {
      Tri g{base + f[0], base + f[1], base + f[2]};
      if (orient3d(c.points[g[0]], c.points[g[1]], c.points[g[2]], inside) < 0) std::swap(g[1], g[2]);
      c.faces.push_back(g);
    }
  }
  ASSERT_TRUE(closed_and_oriented(c.faces));
  EXPECT_FALSE(cavity_is_embedded(c.points, c.faces));
  std::vector<Vec3> p = c.points;
  std::vector<Tet> tets{{0, 1, 2, 3}};
  EXPECT_FALSE(fill_cavity(p, c.faces, &tets));
  EXPECT_TRUE(tets.empty());
  EXPECT_EQ(p.size(), c.points.size());
}

TEST(CavityFill, RepairFillsARegionWithoutKernel) {
  // The tube fanned from one interior point near its middle: conforming, boundary = the tube, but
  // many fan tets are inverted and the point's star (the whole tube) has no kernel.
  const Cavity c = twisted_tube(12, 1.5 * kPi, 4.0, 1.0, kPi / 6.0);
  std::vector<Vec3> p = c.points;
  const auto first_interior = static_cast<std::int32_t>(p.size());
  p.push_back(Vec3(4.0 * std::cos(0.75 * kPi), 4.0 * std::sin(0.75 * kPi), 0.0));
  std::vector<Tet> tets;
  for (const Tri& f : c.faces) tets.push_back({f[0], f[1], f[2], first_interior});
  std::int64_t inverted = 0;
  for (const Tet& t : tets) inverted += orient3d(p[t[0]], p[t[1]], p[t[2]], p[t[3]]) > 0 ? 0 : 1;
  ASSERT_GT(inverted, 10);
  const KernelRepairStats s = repair_by_kernels(p, tets, first_interior);
  EXPECT_EQ(s.left, 0);
  EXPECT_EQ(s.filled, 1);
  EXPECT_GT(s.steiner, 0);
  EXPECT_EQ(s.removed, 1);  // the fan point
  // Boundary points unchanged, in place.
  for (size_t v = 0; v < c.points.size(); ++v) EXPECT_EQ(p[v], c.points[v]);
  expect_filled(p, c.faces, tets);
}

}  // namespace
}  // namespace octomesh
