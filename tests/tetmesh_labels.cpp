// tetrahedralize_labels: multi-material tets of label images, conforming at the interfaces of the
// label surface (contour/labels_dc.h). On nested spheres, a split box, three sectors meeting at a
// junction line, random label volumes (pinched tet cells, several components per cell, mirrored
// grids) and the AAL atlas: every tet positive, every interior face in exactly two tets, the
// faces between two materials exactly the surface's interface triangles (same ids, oriented from
// the lower label to the higher), the boundary exactly its background triangles, per-label
// volumes against the exact or the voxel volume.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <vector>

#include <tbb/global_control.h>

#include "common/errors.h"
#include "quality/predicates.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tests/label_fixtures.h"
#include "tetmesh/label_tets.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The tests' label volumes sit at an origin off zero (physical = origin + index * spacing).
const Vec3 kOrigin(-3.0, 2.0, 1.5);
Volume label_volume(int nx, int ny, int nz, const std::function<int(int, int, int)>& f,
                    const Vec3& spacing = Vec3::Ones()) {
  return testing::label_volume(nx, ny, nz, f, spacing, kOrigin);
}

using Key = std::array<std::int32_t, 3>;
Key sorted(std::array<std::int32_t, 3> t) {
  std::sort(t.begin(), t.end());
  return t;
}
// Same cyclic order (orientation) of two triangles on the same vertices.
bool same_orientation(const std::array<std::int32_t, 3>& a, const std::array<std::int32_t, 3>& b) {
  for (int r = 0; r < 3; ++r)
    if (a[0] == b[r] && a[1] == b[(r + 1) % 3] && a[2] == b[(r + 2) % 3]) return true;
  return false;
}

struct Checked {
  std::map<std::int32_t, double> volume;  // per material, mm^3
  std::int64_t interface_faces = 0;
};

// Validity, conformity, interfaces and boundary against the label surface; volumes per material.
Checked check_label_tets(const Mesh& mesh, const Mesh& surface) {
  Checked out;
  const VolumeCheck vc = check_volume(mesh);
  EXPECT_EQ(vc.inverted, 0);
  EXPECT_TRUE(vc.conforming());
  EXPECT_TRUE(vc.valid());
  EXPECT_EQ(vc.overshared_faces, 0);
  EXPECT_EQ(mesh.tets.material.size(), mesh.tets.size());
  // Every face of every tet (outward), sorted by its vertex set; the surface's triangles alike.
  struct Side {
    Key key;
    std::array<std::int32_t, 3> face;
    std::int32_t material;
  };
  std::vector<Side> sides;
  sides.reserve(4 * mesh.tets.size());
  for (size_t t = 0; t < mesh.tets.size(); ++t) {
    const auto& c = mesh.tets.cells[t];
    const std::int32_t m = mesh.tets.material[t];
    const Vec3& a = mesh.points[static_cast<size_t>(c[0])];
    const Vec3& b = mesh.points[static_cast<size_t>(c[1])];
    const Vec3& cc = mesh.points[static_cast<size_t>(c[2])];
    const Vec3& d = mesh.points[static_cast<size_t>(c[3])];
    out.volume[m] += (b - a).cross(cc - a).dot(d - a) / 6.0;
    for (const auto& f : kTetFaces) {
      const std::array<std::int32_t, 3> tri{c[static_cast<size_t>(f[0])], c[static_cast<size_t>(f[1])],
                                            c[static_cast<size_t>(f[2])]};
      sides.push_back({sorted(tri), tri, m});
    }
  }
  std::sort(sides.begin(), sides.end(), [](const Side& x, const Side& y) { return x.key < y.key; });
  std::vector<std::pair<Key, size_t>> surface_of;
  for (size_t t = 0; t < surface.tris.size(); ++t) surface_of.push_back({sorted(surface.tris.cells[t]), t});
  std::sort(surface_of.begin(), surface_of.end());
  for (size_t i = 1; i < surface_of.size(); ++i)
    EXPECT_NE(surface_of[i].first, surface_of[i - 1].first) << "a repeated surface triangle";
  std::int64_t interfaces = 0, boundary = 0, bad = 0;
  for (size_t i = 0; i < sides.size();) {
    size_t j = i;
    while (j < sides.size() && sides[j].key == sides[i].key) ++j;
    const auto it = std::lower_bound(surface_of.begin(), surface_of.end(),
                                     std::pair<Key, size_t>{sides[i].key, 0});
    const bool on_surface = it != surface_of.end() && it->first == sides[i].key;
    const size_t n = j - i;
    if (n > 2) {
      ++bad;
    } else if (n == 2 && sides[i].material == sides[i + 1].material) {
      bad += on_surface;  // inside one material: no surface triangle there
    } else if (!on_surface) {
      ++bad;
    } else {
      const size_t t = it->second;
      const auto& tri = surface.tris.cells[t];
      const std::int32_t m = surface.tris.material[t], o = surface.tris.other_material[t];
      if (n == 1) {
        // Boundary: the surface's background triangle, facing out of the same material.
        ++boundary;
        bad += !(o == -1 && sides[i].material == m && same_orientation(sides[i].face, tri));
      } else {
        ++interfaces;
        // The tet of material m faces along the triangle (from m to o), the other one against it.
        const Side& sm = sides[i].material == m ? sides[i] : sides[i + 1];
        const Side& so = sides[i].material == m ? sides[i + 1] : sides[i];
        bad += !(sm.material == m && so.material == o && same_orientation(sm.face, tri) &&
                 !same_orientation(so.face, tri));
      }
    }
    i = j;
  }
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(interfaces + boundary, static_cast<std::int64_t>(surface.tris.size()));
  EXPECT_EQ(vc.boundary_faces, boundary);
  out.interface_faces = interfaces;
  return out;
}

std::map<std::int32_t, double> voxel_volumes(const Volume& v) {
  std::map<std::int32_t, double> out;
  const double voxel = v.geometry.spacing.prod();
  for (std::int32_t l : v.labels)
    if (l != 0) out[l] += voxel;
  return out;
}

TEST(TetmeshLabels, NestedSpheres) {
  // Label 2 inside r = 10, label 1 between r = 10 and r = 18, background outside (voxels, 1 mm).
  const double c = 23.5;
  const Volume v = label_volume(48, 48, 48, [&](int i, int j, int k) {
    const double r = std::sqrt((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c));
    return r < 10.0 ? 2 : (r < 18.0 ? 1 : 0);
  });
  Mesh surface;
  LabelTetStats stats;
  const Mesh mesh = tetrahedralize_labels(v, {}, &stats, &surface);
  EXPECT_EQ(stats.non_positive_tets, 0);
  EXPECT_GT(stats.interface_triangles, 0);
  const Checked ch = check_label_tets(mesh, surface);
  EXPECT_EQ(ch.interface_faces, stats.interface_triangles);
  const double inner = 4.0 / 3.0 * kPi * 1000.0, outer = 4.0 / 3.0 * kPi * 18.0 * 18.0 * 18.0;
  EXPECT_NEAR(ch.volume.at(2), inner, 0.01 * inner);
  EXPECT_NEAR(ch.volume.at(1), outer - inner, 0.01 * (outer - inner));
  std::cout << "nested spheres: " << mesh.tets.size() << " tets, label 2 "
            << ch.volume.at(2) / inner - 1.0 << ", label 1 "
            << ch.volume.at(1) / (outer - inner) - 1.0 << " off the exact volume\n";
}

TEST(TetmeshLabels, SplitBoxOnAnAnisotropicMirroredGrid) {
  // A box of 24 x 20 x 16 voxels split in two at i = 14, on 0.8 x 1.1 x 1.3 mm voxels with the
  // first axis mirrored (tets must be flipped to stay positive). The label surface lies half a
  // voxel out of the voxel centres, so each part is its voxel volume but for the box's corners
  // and edges, which the one-vertex cells cut.
  Volume v = label_volume(30, 26, 22, [](int i, int j, int k) {
    if (i < 3 || i >= 27 || j < 3 || j >= 23 || k < 3 || k >= 19) return 0;
    return i < 14 ? 5 : 8;
  }, Vec3(0.8, 1.1, 1.3));
  Mat3 d = Mat3::Identity();
  d(0, 0) = -1.0;
  v.geometry.set_direction(d);
  Mesh surface;
  LabelTetStats stats;
  const Mesh mesh = tetrahedralize_labels(v, {}, &stats, &surface);
  EXPECT_EQ(stats.non_positive_tets, 0);
  const Checked ch = check_label_tets(mesh, surface);
  const auto vox = voxel_volumes(v);
  EXPECT_NEAR(ch.volume.at(5), vox.at(5), 0.01 * vox.at(5));
  EXPECT_NEAR(ch.volume.at(8), vox.at(8), 0.01 * vox.at(8));
  // The interface between 5 and 8 is the 20 x 16 voxel plane at i = 13.5: its triangles' area.
  EXPECT_EQ(ch.interface_faces, stats.interface_triangles);
  EXPECT_GT(stats.interface_triangles, 0);
}

TEST(TetmeshLabels, ThreeSectorsMeetAtAJunctionLine) {
  // A ball of radius 14 cut into three 120-degree sectors about the z axis (labels 1, 2, 3): the
  // three interfaces meet along the axis. Each sector is a third of the ball.
  const double c = 19.5;
  const Volume v = label_volume(40, 40, 40, [&](int i, int j, int k) {
    const double x = i - c, y = j - c, z = k - c;
    if (x * x + y * y + z * z >= 14.0 * 14.0) return 0;
    const double a = std::atan2(y, x) + kPi;  // [0, 2 pi]
    return 1 + std::min(2, static_cast<int>(a / (2.0 * kPi / 3.0)));
  });
  Mesh surface;
  LabelTetStats stats;
  const Mesh mesh = tetrahedralize_labels(v, {}, &stats, &surface);
  EXPECT_EQ(stats.non_positive_tets, 0);
  const Checked ch = check_label_tets(mesh, surface);
  const double third = 4.0 / 3.0 * kPi * 14.0 * 14.0 * 14.0 / 3.0;
  for (int l = 1; l <= 3; ++l) {
    EXPECT_NEAR(ch.volume.at(l), third, 0.01 * third) << "label " << l;
    std::cout << "sector " << l << ": " << ch.volume.at(l) / third - 1.0 << " off a third\n";
  }
  // Edges where three materials meet: the junction line along the axis.
  std::map<std::array<std::int32_t, 2>, std::vector<std::int32_t>> edge_materials;
  for (size_t t = 0; t < mesh.tets.size(); ++t) {
    const auto& tt = mesh.tets.cells[t];
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) {
        auto& m = edge_materials[{std::min(tt[a], tt[b]), std::max(tt[a], tt[b])}];
        if (std::find(m.begin(), m.end(), mesh.tets.material[t]) == m.end())
          m.push_back(mesh.tets.material[t]);
      }
  }
  std::int64_t triple = 0;
  for (const auto& [e, m] : edge_materials) triple += m.size() == 3;
  EXPECT_GE(triple, 27);  // at least one per voxel layer of the 28 the ball spans
}

TEST(TetmeshLabels, RandomLabelVolumes) {
  // Random labels voxel by voxel: pinched cells (split into 12 tets), cells with several
  // components, three- and four-label junctions, every other grid mirrored.
  LabelTetStats total;
  for (unsigned seed = 1; seed <= 24; ++seed) {
    std::mt19937 rng(seed);
    const int labels = 3 + static_cast<int>(seed % 4);  // background included
    std::uniform_int_distribution<int> pick(0, labels - 1);
    Volume v = label_volume(7, 6, 5, [&](int, int, int) { return pick(rng); }, Vec3(1.0, 0.8, 1.3));
    if (seed % 2) {
      Mat3 d = Mat3::Identity();
      d(0, 0) = -1.0;
      v.geometry.set_direction(d);
    }
    SCOPED_TRACE("seed " + std::to_string(seed));
    Mesh surface;
    LabelTetStats stats;
    const Mesh mesh = tetrahedralize_labels(v, {}, &stats, &surface);
    EXPECT_EQ(stats.non_positive_tets, 0);
    check_label_tets(mesh, surface);
    total.tet_cells += stats.tet_cells;
    total.apex_fans += stats.apex_fans;
    total.added_points += stats.added_points;
  }
  EXPECT_GT(total.tet_cells, 0);
  EXPECT_GT(total.apex_fans + total.added_points, 0);  // regions touching several components
  std::cout << "random volumes: " << total.tet_cells << " tet cells, regions touching several "
            << "components fanned from one of their vertices " << total.apex_fans
            << ", from an added point " << total.added_points << "\n";
}

TEST(TetmeshLabels, SameMeshForAnyNumberOfThreads) {
  // Layers of cells are built in parallel and merged in order: one thread and two give the same
  // points (bit for bit), tets, materials and tags. Random labels on 26 x 22 x 18 voxels: tet
  // cells, fans and added points in many layers, voxel centres shared between layers.
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, 4);
  const Volume v =
      label_volume(26, 22, 18, [&](int, int, int) { return pick(rng); }, Vec3(1.0, 0.9, 1.2));
  auto run = [&](int threads, LabelTetStats* stats) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(threads));
    return tetrahedralize_labels(v, {}, stats);
  };
  LabelTetStats s1, s2;
  const Mesh one = run(1, &s1);
  const Mesh two = run(2, &s2);
  ASSERT_GT(s1.tet_cells, 0);
  ASSERT_GT(s1.added_points + s1.apex_fans, 0);
  ASSERT_EQ(one.points.size(), two.points.size());
  for (size_t p = 0; p < one.points.size(); ++p) ASSERT_EQ(one.points[p], two.points[p]) << p;
  EXPECT_EQ(one.tets.cells, two.tets.cells);
  EXPECT_EQ(one.tets.material, two.tets.material);
  EXPECT_EQ(one.point_tags, two.point_tags);
  EXPECT_EQ(s1.tets, s2.tets);
  EXPECT_EQ(s1.added_points, s2.added_points);
  EXPECT_EQ(s1.apex_fans, s2.apex_fans);
  EXPECT_EQ(s1.cone_cells, s2.cone_cells);
  EXPECT_EQ(s1.plain_cells, s2.plain_cells);
  EXPECT_EQ(s1.non_positive_tets, 0);
}

TEST(TetmeshLabels, SelectedLabelsAndErrors) {
  const Volume v = label_volume(8, 6, 6, [](int i, int, int) { return i < 3 ? 4 : (i < 5 ? 9 : 11); });
  LabelTetOptions o;
  o.labels = {9, 11};
  Mesh surface;
  const Mesh mesh = tetrahedralize_labels(v, o, nullptr, &surface);
  for (std::int32_t m : mesh.tets.material) EXPECT_TRUE(m == 9 || m == 11);
  check_label_tets(mesh, surface);
  // One label only (with or without background): an InputError.
  const Volume one = label_volume(5, 5, 5, [](int i, int, int) { return i < 2 ? 0 : 3; });
  EXPECT_THROW(tetrahedralize_labels(one), InputError);
  const Volume empty = label_volume(5, 5, 5, [](int, int, int) { return 0; });
  EXPECT_THROW(tetrahedralize_labels(empty), InputError);
  o.labels = {7};
  EXPECT_THROW(tetrahedralize_labels(v, o), InputError);
}

// 32^3 samples: a ball of label 3 (radius 6, squeezed along k) inside a ball (radius 12) split
// into labels 1 (i < 16) and 2: two interface sheets (1-2 a plane disk, 3-1/3-2 a sphere) and
// junction curves where three sides meet.
Volume split_ball() {
  const double c = 15.5;
  return label_volume(32, 32, 32, [&](int i, int j, int k) {
    const double r = std::sqrt((i - c) * (i - c) + (j - c) * (j - c) + 0.5 * (k - c) * (k - c));
    return r < 6.0 ? 3 : (r < 12.0 ? (i < 16 ? 1 : 2) : 0);
  });
}

TEST(TetmeshLabels, ImprovementKeepsInterfaces) {
  // Interface and boundary vertices are fixed and no operation crosses materials: after
  // improve_tets the interfaces and the boundary are the same triangles, the volumes per
  // material the same, and the minimum dihedral angle no smaller.
  const Volume v = split_ball();
  Mesh surface;
  Mesh mesh = tetrahedralize_labels(v, {}, nullptr, &surface);
  const Checked before = check_label_tets(mesh, surface);
  const TetImproveStats s = improve_tets(mesh);
  ASSERT_TRUE(s.point_map.empty() ||
              std::all_of(s.point_map.begin(),
                          s.point_map.begin() + static_cast<std::ptrdiff_t>(surface.points.size()),
                          [&](std::int32_t x) { return x >= 0; }));
  // Surface points keep their ids (they come first and are never removed).
  for (size_t p = 0; p < surface.points.size() && !s.point_map.empty(); ++p)
    ASSERT_EQ(s.point_map[p], static_cast<std::int32_t>(p));
  const Checked after = check_label_tets(mesh, surface);
  EXPECT_GE(s.min_dihedral_after, s.min_dihedral_before);
  for (const auto& [m, vol] : before.volume) EXPECT_NEAR(after.volume.at(m), vol, 1e-9 * vol);
  std::cout << "improvement: min dihedral " << s.min_dihedral_before << " -> "
            << s.min_dihedral_after << " deg, " << s.tets_before << " -> " << s.tets_after
            << " tets\n";
  // The options of `tet --labels` (the tets under 15 degrees only): the same guarantees.
  Mesh relaxed = tetrahedralize_labels(v);
  const TetImproveStats r = improve_tets(relaxed, label_improve_options());
  const Checked after_relaxed = check_label_tets(relaxed, surface);
  EXPECT_GE(r.min_dihedral_after, r.min_dihedral_before);
  EXPECT_GE(r.min_dihedral_after, 10.0);
  for (const auto& [m, vol] : before.volume) EXPECT_NEAR(after_relaxed.volume.at(m), vol, 1e-9 * vol);
  std::cout << "label options: min dihedral " << r.min_dihedral_before << " -> "
            << r.min_dihedral_after << " deg, " << r.tets_before << " -> " << r.tets_after
            << " tets\n";
}

// The triangles of each surface point (indices into surface.tris).
std::vector<std::vector<size_t>> point_stars(const Mesh& surface) {
  std::vector<std::vector<size_t>> stars(surface.points.size());
  for (size_t t = 0; t < surface.tris.size(); ++t)
    for (std::int32_t v : surface.tris.cells[t]) stars[static_cast<size_t>(v)].push_back(t);
  return stars;
}

// Distance from p to the nearest of the triangles `star` of `surface` (at their positions there),
// computed apart from the projector's closest-point code: the plane distance when p projects into
// the triangle, else the nearest of its edges.
double star_distance(const Mesh& surface, const std::vector<size_t>& star, const Vec3& p) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t t : star) {
    const auto& c = surface.tris.cells[t];
    const Vec3& a = surface.points[static_cast<size_t>(c[0])];
    const Vec3& b = surface.points[static_cast<size_t>(c[1])];
    const Vec3& cc = surface.points[static_cast<size_t>(c[2])];
    const Vec3 n = (b - a).cross(cc - a);
    if (!(n.norm() > 0.0)) continue;
    // p's projection into the plane, inside the triangle (barycentric coordinates >= -1e-9)?
    const Vec3 q = p - n.dot(p - a) / n.squaredNorm() * n;
    const double area = n.norm();
    const double u = (b - q).cross(cc - q).dot(n) / (area * area),
                 w = (cc - q).cross(a - q).dot(n) / (area * area);
    if (u >= -1e-9 && w >= -1e-9 && u + w <= 1.0 + 1e-9) best = std::min(best, (p - q).norm());
    // ... or on its edges.
    for (const auto& [x, y] : {std::pair<Vec3, Vec3>{a, b}, {b, cc}, {cc, a}}) {
      const double s = std::clamp((p - x).dot(y - x) / (y - x).squaredNorm(), 0.0, 1.0);
      best = std::min(best, (p - (x + s * (y - x))).norm());
    }
  }
  return best;
}

// Surface points whose triangles separate more than one pair of sides (junctions).
std::vector<char> junction_points(const Mesh& surface) {
  std::vector<std::set<std::pair<std::int32_t, std::int32_t>>> pairs(surface.points.size());
  for (size_t t = 0; t < surface.tris.size(); ++t) {
    const std::int32_t a = surface.tris.material[t], b = surface.tris.other_material[t];
    for (std::int32_t v : surface.tris.cells[t])
      pairs[static_cast<size_t>(v)].insert(std::minmax(a, b));
  }
  std::vector<char> out(surface.points.size());
  for (size_t v = 0; v < out.size(); ++v) out[v] = pairs[v].size() > 1;
  return out;
}

TEST(TetmeshLabels, SheetProjectorMapsOntoTheStarOfItsSheet) {
  // The split box: the interface between labels 5 and 8 is the plane at i = 13.5 (index), the
  // rest the box's boundary. A point on the interface sheet only, pushed off the plane by 0.3
  // voxel, comes back onto it within its star (points whose triangles all lie in the plane);
  // points on two sheets (where the interface meets the boundary) and the interior points are
  // refused.
  const Volume v = label_volume(30, 26, 22, [](int i, int j, int k) {
    if (i < 3 || i >= 27 || j < 3 || j >= 23 || k < 3 || k >= 19) return 0;
    return i < 14 ? 5 : 8;
  });
  Mesh surface;
  const Mesh mesh = tetrahedralize_labels(v, {}, nullptr, &surface);
  const auto project = label_sheet_projector(surface);
  const std::vector<char> junction = junction_points(surface);
  const std::vector<std::vector<size_t>> stars = point_stars(surface);
  const double plane = kOrigin[0] + 13.5;
  // Points whose triangles all lie in the plane.
  std::vector<char> flat(surface.points.size(), 1);
  for (const auto& t : surface.tris.cells) {
    bool in = true;
    for (std::int32_t w : t)
      in = in && std::fabs(surface.points[static_cast<size_t>(w)][0] - plane) < 1e-9;
    if (!in)
      for (std::int32_t w : t) flat[static_cast<size_t>(w)] = 0;
  }
  std::int64_t on_plane = 0, refused = 0;
  for (size_t p = 0; p < surface.points.size(); ++p) {
    const Vec3& x = surface.points[p];
    const auto id = static_cast<std::int32_t>(p);
    Vec3 out(0, 0, 0);
    if (junction[p]) {
      EXPECT_FALSE(project(id, x, &out)) << "point " << p;
      ++refused;
      continue;
    }
    // Back onto itself, exactly.
    ASSERT_TRUE(project(id, x, &out));
    EXPECT_LT((out - x).norm(), 1e-12);
    if (!flat[p]) continue;  // a boundary point, or next to where the plane meets the boundary
    ++on_plane;
    const Vec3 off = x + Vec3(0.3, 0.2, -0.1);
    ASSERT_TRUE(project(id, off, &out));
    EXPECT_NEAR(out[0], plane, 1e-9);
    EXPECT_LT(star_distance(surface, stars[p], out), 1e-9);
    // The nearest point of the star: no nearer point on it.
    EXPECT_LE((out - off).norm(), star_distance(surface, stars[p], off) + 1e-9);
  }
  EXPECT_GT(on_plane, 100);
  EXPECT_GT(refused, 0);
  Vec3 out;
  EXPECT_FALSE(project(static_cast<std::int32_t>(surface.points.size()), mesh.points.back(), &out));
  EXPECT_FALSE(project(-1, mesh.points.front(), &out));
}

// Runs improve_tets on copies of `base` (made by tetrahedralize_labels with `surface`) with the
// label surface's vertices fixed and with them moving (label_improve_options(surface)), and
// checks the moving run: the same interface and boundary triangles (ids, labels, orientation),
// conforming, no inverted tet; the surface points keep their ids; junctions unmoved, every moved
// surface point on its own star of the label surface; each label's volume within
// `volume_change` of the fixed run's (= before: fixed interfaces keep it) and within `voxel_tol`
// of its voxel volume; the minimum dihedral angle no lower than the fixed run's. Returns the
// moved interface and boundary points.
struct MovedSurface {
  std::int64_t interface_points = 0, boundary_points = 0;
  double min_fixed = 0, min_moving = 0, worst_change = 0;
};
MovedSurface check_moving_interfaces(const Mesh& base, const Mesh& surface, const Volume& v,
                                     double volume_change, double voxel_tol) {
  MovedSurface out;
  Mesh fixed = base, moving = base;
  const TetImproveStats sf = improve_tets(fixed, label_improve_options());
  const TetImproveStats sm = improve_tets(moving, label_improve_options(surface));
  const Checked before = check_label_tets(fixed, surface);
  const Checked after = check_label_tets(moving, surface);
  EXPECT_EQ(sm.inverted_after, 0);
  EXPECT_EQ(after.interface_faces, before.interface_faces);
  const size_t ns = surface.points.size();
  for (size_t p = 0; p < ns && !sm.point_map.empty(); ++p)
    EXPECT_EQ(sm.point_map[p], static_cast<std::int32_t>(p));
  const std::vector<char> junction = junction_points(surface);
  const std::vector<std::vector<size_t>> stars = point_stars(surface);
  for (size_t p = 0; p < ns; ++p) {
    const Vec3& x = moving.points[p];
    if (x == surface.points[p]) continue;
    EXPECT_FALSE(junction[p]) << "junction point " << p << " moved";
    EXPECT_LT(star_distance(surface, stars[p], x), 1e-9) << "point " << p;
    const bool interface = (moving.point_tags[p] & kTagInterface) != 0;
    out.interface_points += interface;
    out.boundary_points += !interface;
  }
  const auto vox = voxel_volumes(v);
  for (const auto& [m, vol] : before.volume) {
    const double change = std::fabs(after.volume.at(m) / vol - 1.0);
    EXPECT_LE(change, volume_change) << "label " << m;
    out.worst_change = std::max(out.worst_change, change);
    EXPECT_LE(std::fabs(after.volume.at(m) / vox.at(m) - 1.0), voxel_tol) << "label " << m;
  }
  EXPECT_GE(sm.min_dihedral_after, sm.min_dihedral_before);
  EXPECT_GE(sm.min_dihedral_after, sf.min_dihedral_after);
  out.min_fixed = sf.min_dihedral_after;
  out.min_moving = sm.min_dihedral_after;
  std::cout << "fixed interfaces: min dihedral " << sf.min_dihedral_before << " -> "
            << sf.min_dihedral_after << " deg, " << sf.bad_after
            << " bad; moving: " << sm.min_dihedral_after << " deg, " << sm.bad_after << " bad, "
            << out.interface_points << " interface and " << out.boundary_points
            << " boundary points moved (" << sm.boundary_moves << " moves), worst volume change "
            << out.worst_change << "\n";
  return out;
}

TEST(TetmeshLabels, MovingInterfacesKeepTrianglesJunctionsAndVolumes) {
  // split_ball: both interface sheets move, the junction curves stay.
  const Volume v = split_ball();
  Mesh surface;
  const Mesh base = tetrahedralize_labels(v, {}, nullptr, &surface);
  const MovedSurface m = check_moving_interfaces(base, surface, v, 0.005, 0.02);
  EXPECT_GT(m.interface_points, 10);
  EXPECT_GT(m.boundary_points, 10);
}

std::vector<std::int32_t> labels_present_in(const Volume& v) {
  std::vector<std::int32_t> l;
  for (const auto& [label, volume] : voxel_volumes(v)) l.push_back(label);
  return l;
}

Volume read_labels(const std::string& name) {
  VolumeReadOptions o;
  o.labels = true;
  return read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/" + name, o);
}

TEST(TetmeshLabelsRealData, AalAtlasLabelsWithinTwoPercentOfTheirVoxels) {
  // Every 8th of the 116 AAL labels (15 regions, the others background) so that the test takes
  // seconds; `octomesh tet aal.nii.gz --labels` meshes all 116 (figures in the report).
  const Volume v = read_labels("aal.nii.gz");
  std::vector<std::int32_t> present = labels_present_in(v);
  ASSERT_EQ(present.size(), 116u);
  LabelTetOptions o;
  for (size_t i = 0; i < present.size(); i += 8) o.labels.push_back(present[i]);
  Mesh surface;
  LabelTetStats stats;
  const auto start = std::chrono::steady_clock::now();
  const Mesh mesh = tetrahedralize_labels(v, o, &stats, &surface);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(stats.non_positive_tets, 0);
  // The counts of session 3's serial scan of the cells (labels 1, 9, ..., 113): the layers built
  // in parallel give the same mesh.
  EXPECT_EQ(mesh.tets.size(), 2578224u);
  EXPECT_EQ(mesh.points.size(), 494939u);
  EXPECT_EQ(stats.surface_points, 161849);
  EXPECT_EQ(stats.cone_cells, 80265);
  EXPECT_EQ(stats.plain_cells, 146244);
  EXPECT_EQ(stats.tet_cells, 1);
  EXPECT_EQ(stats.added_points, 9);
  EXPECT_EQ(stats.apex_fans, 0);
  const Checked ch = check_label_tets(mesh, surface);
  EXPECT_GT(ch.interface_faces, 0);  // some chosen regions touch each other
  const auto vox = voxel_volumes(v);
  ASSERT_EQ(ch.volume.size(), o.labels.size());
  double worst = 0.0;
  std::int32_t worst_label = 0;
  for (std::int32_t l : o.labels) {
    const double dev = std::fabs(ch.volume.at(l) / vox.at(l) - 1.0);
    EXPECT_LE(dev, 0.02) << "label " << l;
    if (dev > worst) {
      worst = dev;
      worst_label = l;
    }
  }
  // Before improvement: the cones keep at least 10 degrees on the atlas (10.05 on all 116 labels),
  // fans over several components pick their best apex.
  double min_dihedral = 180.0;
  for (const auto& t : mesh.tets.cells)
    min_dihedral = std::min(min_dihedral, tet_min_dihedral_checked(
                                              mesh.points[static_cast<size_t>(t[0])],
                                              mesh.points[static_cast<size_t>(t[1])],
                                              mesh.points[static_cast<size_t>(t[2])],
                                              mesh.points[static_cast<size_t>(t[3])]));
  EXPECT_GE(min_dihedral, 10.0);
  std::cout << "AAL, " << o.labels.size() << " labels: min dihedral " << min_dihedral << " deg, "
            << mesh.tets.size() << " tets, "
            << stats.interface_triangles << " interface triangles, " << stats.apex_fans
            << " apex fans, " << stats.added_points << " added points, worst label " << worst_label
            << " " << worst << " off its voxel volume, " << seconds << " s\n";
}

TEST(TetmeshLabelsRealData, AalInterfacesSlideAlongTheLabelSurface) {
  // Three adjacent AAL labels (110, 111, 112: 1,822, 5,324 and 2,956 voxels; 111 touches both
  // others): the checks of check_moving_interfaces on real data, each label within 2 % of its
  // voxels and 0.5 % of its volume with fixed interfaces.
  const Volume v = read_labels("aal.nii.gz");
  LabelTetOptions o;
  o.labels = {110, 111, 112};
  Mesh surface;
  LabelTetStats stats;
  const Mesh base = tetrahedralize_labels(v, o, &stats, &surface);
  EXPECT_GT(stats.interface_triangles, 0);
  const MovedSurface m = check_moving_interfaces(base, surface, v, 0.005, 0.02);
  EXPECT_GT(m.interface_points, 100);
  EXPECT_GT(m.boundary_points, 100);
}

}  // namespace
}  // namespace octomesh
