// improve_tets (quality/tet_improve.h) on meshes from tetrahedralize: a property test over random
// volumes (the minimum quality never drops, no tet is inverted, the boundary triangles are kept
// and their vertices stay on the isosurface) and the gain on implicit shapes.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <cstdio>
#include <random>
#include <vector>

#include "common/errors.h"
#include "quality/metrics.h"
#include "quality/tet_improve.h"
#include "quality/validate.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

// A sum of Gaussian blobs at random places on an n^3 grid, unit spacing.
Volume random_blobs(unsigned seed, int n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> at(4.0, n - 5.0), width(2.0, 5.0), height(0.6, 1.5);
  struct Blob {
    Vec3 c;
    double w, h;
  };
  std::vector<Blob> blobs;
  for (int b = 0; b < 5; ++b)
    blobs.push_back({Vec3(at(rng), at(rng), at(rng)), width(rng), height(rng)});
  Volume v;
  v.geometry.dims = {n, n, n};
  v.values.resize(static_cast<size_t>(n) * n * n);
  size_t i = 0;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        double f = 0.0;
        for (const Blob& b : blobs)
          f += b.h * std::exp(-(Vec3(x, y, z) - b.c).squaredNorm() / (b.w * b.w));
        v.values[i++] = static_cast<float>(f);
      }
  return v;
}

// Newton steps along the gradient onto value = iso (index coordinates inside), or the point
// itself when the walk does not converge.
std::function<Vec3(const Vec3&)> onto_isosurface(const GridField& f, double iso) {
  return [&f, iso](const Vec3& x) {
    Vec3 p = f.geometry().to_index(x);
    for (int it = 0; it < 20; ++it) {
      const double r = f.value(p) - iso;
      const Vec3 g = f.gradient(p);
      const double gg = g.squaredNorm();
      if (!(gg > 0.0)) break;
      if (std::abs(r) < 1e-7 * std::sqrt(gg)) return f.geometry().to_physical(p);
      p -= r * g / gg;
    }
    return x;
  };
}

// Distance (voxels, first order) of a point to the isosurface.
double iso_distance(const GridField& f, double iso, const Vec3& x) {
  const Vec3 p = f.geometry().to_index(x);
  return std::abs(f.value(p) - iso) / std::max(f.gradient(p).norm(), 1e-12);
}

double verdict_min_dihedral(const Mesh& m) {
  double d = 180.0;
  for (const auto& t : m.tets.cells)
    d = std::min(d, tet_metrics({m.points[static_cast<size_t>(t[0])],
                                 m.points[static_cast<size_t>(t[1])],
                                 m.points[static_cast<size_t>(t[2])],
                                 m.points[static_cast<size_t>(t[3])]})
                        .min_dihedral);
  return d;
}

// The oriented boundary triangles, each rotated to start at its smallest id, sorted.
std::vector<std::array<std::int32_t, 3>> sorted_boundary(const Mesh& m) {
  std::vector<std::array<std::int32_t, 3>> f = boundary_surface(m).tris.cells;
  for (auto& t : f) std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
  std::sort(f.begin(), f.end());
  return f;
}

// The surface operations `octomesh tet` turns on inside an isosurface (apps/cmd_tet.cpp), for a
// unit-spacing grid: fitting beyond 0.1, caps and boundary edges within 0.5, clusters under 0.1,
// the worst-angle ascent under 15 degrees.
TetImproveOptions surface_operations(const GridField& field, double iso) {
  TetImproveOptions io;
  io.project = onto_isosurface(field, iso);
  io.fit_distance = 0.1;
  io.surface_tolerance = 0.5;
  io.cluster_length = 0.1;
  io.optimise_below = 15.0;
  return io;
}

// A random-blob volume quantised to integers (values x 20, rounded), so that at the integer
// isovalue 10 samples lie exactly at iso and give clusters of almost coincident vertices.
Volume quantised_blobs(unsigned seed) {
  Volume volume = random_blobs(seed, 22);
  for (float& x : volume.values) x = std::round(x * 20.0f);
  return volume;
}

// The tets inside `field` at `iso`, or false when that volume meshes to nothing.
bool tets_inside(const VolumeField& field, double iso, Mesh* mesh) {
  TetOptions o;
  o.iso = iso;
  try {
    *mesh = tetrahedralize(field, o);
  } catch (const MeshingError&) {
    return false;
  }
  return true;
}

// The property test: on random volumes (uniform and adaptive), with the boundary flow on, the
// minimum dihedral angle and mean ratio never drop, no tet is inverted, the mesh stays
// conforming with the same boundary triangles (same vertex ids), boundary vertices that moved lie
// on the isosurface, the others did not move.
TEST(TetImprove, NeverLowersTheMinimumQualityNorInvertsAndKeepsTheBoundaryOnTheSurface) {
  int meshed = 0;
  std::int64_t removals = 0, contractions = 0, boundary_moves = 0, moves = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    const Volume volume = random_blobs(seed, 22);
    const VolumeField field(volume);
    TetOptions o;
    o.iso = 0.5;
    o.adaptive = seed % 2 == 0;
    Mesh mesh;
    try {
      mesh = tetrahedralize(field, o);
    } catch (const MeshingError&) {
      continue;  // iso 0.5 above every blob: nothing inside
    }
    ++meshed;
    const VolumeCheck before = check_volume(mesh);
    const Mesh original = mesh;
    TetImproveOptions io;
    io.project = onto_isosurface(field, o.iso);
    const TetImproveStats s = improve_tets(mesh, io);
    const VolumeCheck after = check_volume(mesh);
    EXPECT_GE(s.min_mean_ratio_after, s.min_mean_ratio_before) << "seed " << seed;
    EXPECT_GE(s.min_dihedral_after, s.min_dihedral_before) << "seed " << seed;
    EXPECT_GE(verdict_min_dihedral(mesh), verdict_min_dihedral(original) - 1e-9) << seed;
    EXPECT_LE(s.bad_after, s.bad_before) << "seed " << seed;
    EXPECT_LE(after.inverted, before.inverted) << "seed " << seed;
    if (!o.adaptive) {
      EXPECT_EQ(after.inverted, 0) << "seed " << seed;
    }
    EXPECT_EQ(after.conforming(), before.conforming()) << "seed " << seed << (o.adaptive ? " adaptive" : "");
    EXPECT_EQ(after.boundary.closed_manifold(), before.boundary.closed_manifold()) << seed;
    EXPECT_EQ(after.boundary_faces, before.boundary_faces);
    // Boundary vertices move from the dual-contouring points onto the interpolant's isosurface.
    EXPECT_NEAR(after.total_volume, before.total_volume, 0.03 * before.total_volume);
    EXPECT_EQ(static_cast<std::int64_t>(original.points.size() - mesh.points.size()),
              s.contractions);
    // The original boundary triangles with the ids after contraction: none was removed.
    std::vector<std::array<std::int32_t, 3>> renamed = sorted_boundary(original);
    if (!s.point_map.empty()) {
      for (auto& t : renamed)
        for (std::int32_t& v : t) v = s.point_map[static_cast<size_t>(v)];
    }
    for (auto& t : renamed) std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    std::sort(renamed.begin(), renamed.end());
    EXPECT_TRUE(sorted_boundary(mesh) == renamed) << "seed " << seed;
    const Mesh boundary = boundary_surface(original);
    std::vector<char> on(original.points.size(), 0);
    for (const auto& f : boundary.tris.cells)
      for (std::int32_t v : f) on[static_cast<size_t>(v)] = 1;
    int off = 0;
    for (size_t v = 0; v < on.size(); ++v) {
      if (!on[v]) continue;
      const Vec3& now =
          mesh.points[s.point_map.empty() ? v : static_cast<size_t>(s.point_map[v])];
      if (now != original.points[v] && iso_distance(field, o.iso, now) > 1e-5) ++off;
    }
    EXPECT_EQ(off, 0) << "seed " << seed;
    // Without a projection the boundary vertices stay where they are: same volume.
    Mesh fixed = original;
    const TetImproveStats sf = improve_tets(fixed);
    EXPECT_EQ(sf.boundary_moves, 0);
    EXPECT_GE(sf.min_dihedral_after, sf.min_dihedral_before) << "seed " << seed;
    EXPECT_GE(sf.min_mean_ratio_after, sf.min_mean_ratio_before) << "seed " << seed;
    EXPECT_NEAR(check_volume(fixed).total_volume, before.total_volume,
                1e-9 * before.total_volume);
    bool still = true;
    for (size_t v = 0; v < on.size(); ++v)
      still = still && (!on[v] || fixed.points[sf.point_map.empty()
                                                     ? v
                                                     : static_cast<size_t>(sf.point_map[v])] ==
                                          original.points[v]);
    EXPECT_TRUE(still) << "seed " << seed;
    removals += s.edge_removals + s.face_swaps;
    contractions += s.contractions;
    boundary_moves += s.boundary_moves;
    moves += s.moves;
  }
  EXPECT_GE(meshed, 8);
  // Every operator was used somewhere.
  EXPECT_GT(removals, 0);
  EXPECT_GT(contractions, 0);
  EXPECT_GT(boundary_moves, 0);
  EXPECT_GT(moves, 0);
}

// The same property with every operation `octomesh tet` turns on inside an isosurface (fitting,
// caps, boundary contraction, clusters), on volumes quantised to integers with an integer
// isovalue, so that samples exactly at iso give clusters of almost coincident vertices.
TEST(TetImprove, WithTheSurfaceOperationsNeverLowersTheMinimumNorInverts) {
  int meshed = 0;
  std::int64_t clusters = 0, voids = 0, refusals = 0;
  for (unsigned seed = 1; seed <= 16; ++seed) {
    const Volume volume = quantised_blobs(100 + seed);
    const VolumeField field(volume);
    const double iso = 10.0;
    Mesh mesh;
    if (!tets_inside(field, iso, &mesh)) continue;
    ++meshed;
    const VolumeCheck before = check_volume(mesh);
    const Mesh original = mesh;
    const TetImproveStats s = improve_tets(mesh, surface_operations(field, iso));
    const VolumeCheck after = check_volume(mesh);
    EXPECT_GE(s.min_mean_ratio_after, s.min_mean_ratio_before) << "seed " << seed;
    EXPECT_GE(s.min_dihedral_after, s.min_dihedral_before) << "seed " << seed;
    EXPECT_GE(verdict_min_dihedral(mesh), verdict_min_dihedral(original) - 1e-9) << seed;
    EXPECT_EQ(after.inverted, 0) << "seed " << seed;
    EXPECT_TRUE(after.conforming()) << "seed " << seed;
    EXPECT_EQ(after.boundary.closed_manifold(), before.boundary.closed_manifold()) << seed;
    // The boundary's topology is kept (fill_voids is off): same components, same Euler
    // characteristic.
    EXPECT_EQ(s.voids_filled, 0) << "seed " << seed;
    EXPECT_EQ(after.boundary.components, before.boundary.components) << "seed " << seed;
    EXPECT_EQ(after.boundary.euler_characteristic, before.boundary.euler_characteristic)
        << "seed " << seed;
    EXPECT_NEAR(after.total_volume, before.total_volume, 0.03 * before.total_volume);
    EXPECT_EQ(static_cast<std::int64_t>(original.points.size() - mesh.points.size()),
              s.contractions + s.corners_removed);
    // kTagBoundary is exactly the vertices of boundary faces.
    const Mesh surface = boundary_surface(mesh);
    std::vector<char> on(mesh.points.size(), 0);
    for (const auto& f : surface.tris.cells)
      for (std::int32_t v : f) on[static_cast<size_t>(v)] = 1;
    std::int64_t mismatched = 0;
    for (size_t v = 0; v < on.size(); ++v)
      mismatched += (on[v] != 0) != ((mesh.point_tags[v] & kTagBoundary) != 0);
    EXPECT_EQ(mismatched, 0) << "seed " << seed;
    clusters += s.clusters;
    // With fill_voids each void filled in is one boundary component (a sphere) less.
    Mesh filled = original;
    TetImproveOptions fv = surface_operations(field, iso);
    fv.fill_voids = true;
    const TetImproveStats sv = improve_tets(filled, fv);
    const VolumeCheck after_filled = check_volume(filled);
    EXPECT_EQ(sv.void_refusals, 0) << "seed " << seed;
    EXPECT_EQ(after_filled.inverted, 0) << "seed " << seed;
    EXPECT_GE(sv.min_dihedral_after, sv.min_dihedral_before) << "seed " << seed;
    EXPECT_EQ(after_filled.boundary.components, before.boundary.components - sv.voids_filled)
        << "seed " << seed;
    EXPECT_EQ(after_filled.boundary.euler_characteristic,
              before.boundary.euler_characteristic - 2 * sv.voids_filled)
        << "seed " << seed;
    voids += sv.voids_filled;
    refusals += s.void_refusals;
  }
  std::printf("quantised blobs: %lld clusters, %lld voids filled with fill_voids, %lld collapses "
              "refused without\n",
              static_cast<long long>(clusters), static_cast<long long>(voids),
              static_cast<long long>(refusals));
  EXPECT_GE(meshed, 10);
  EXPECT_GT(clusters, 0);
}

// The per-vertex projector generalises `project`: the same projection through it gives the same
// mesh bit for bit, with every surface operation on (the default path is the one `octomesh tet`
// takes).
TEST(TetImprove, PerVertexProjectorWrappingProjectGivesTheSameMesh) {
  int compared = 0;
  for (unsigned seed = 101; seed <= 104; ++seed) {
    const Volume volume = quantised_blobs(seed);
    const VolumeField field(volume);
    const double iso = 10.0;
    Mesh mesh;
    if (!tets_inside(field, iso, &mesh)) continue;
    ++compared;
    Mesh other = mesh;
    const TetImproveOptions io = surface_operations(field, iso);
    const TetImproveStats s = improve_tets(mesh, io);
    TetImproveOptions pv = io;
    const auto project = io.project;
    pv.project_vertex = [project](std::int32_t, const Vec3& x, Vec3* out) {
      *out = project(x);
      return !(*out == x);
    };
    const TetImproveStats sp = improve_tets(other, pv);
    EXPECT_EQ(mesh.points, other.points) << "seed " << seed;
    EXPECT_EQ(mesh.tets.cells, other.tets.cells) << "seed " << seed;
    EXPECT_EQ(mesh.point_tags, other.point_tags) << "seed " << seed;
    EXPECT_EQ(s.boundary_moves, sp.boundary_moves) << "seed " << seed;
    EXPECT_EQ(s.fits, sp.fits) << "seed " << seed;
    EXPECT_GT(s.boundary_moves + s.fits, 0) << "seed " << seed;
  }
  EXPECT_GE(compared, 2);
}

TEST(TetImprove, RaisesTheWorstQualityOfTheSphere) {
  const auto sphere = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(sphere, grid_for(*sphere, 48));
  TetOptions o;
  Mesh mesh = tetrahedralize(field, o);
  Mesh fixed = mesh;
  TetImproveOptions io;
  io.project = onto_isosurface(field, 0.0);
  const TetImproveStats s = improve_tets(mesh, io);
  std::printf("sphere: mean ratio %.4f -> %.4f, min dihedral %.3f -> %.3f, %lld moves\n",
              s.min_mean_ratio_before, s.min_mean_ratio_after, s.min_dihedral_before,
              s.min_dihedral_after, static_cast<long long>(s.moves));
  EXPECT_GT(s.min_mean_ratio_after, s.min_mean_ratio_before);
  // The tracker's target (aim 15 degrees).
  EXPECT_GE(s.min_dihedral_after, 15.0);
  EXPECT_GE(s.min_mean_ratio_after, 0.4);
  EXPECT_EQ(check_volume(mesh).inverted, 0);
  EXPECT_NEAR(check_volume(mesh).total_volume, 4.0 / 3.0 * M_PI * 20.0 * 20.0 * 20.0,
              0.01 * 4.0 / 3.0 * M_PI * 20.0 * 20.0 * 20.0);
  // With the boundary fixed (no projection) the slivers between surface vertices remain, but the
  // aim is still reached.
  const TetImproveStats sf = improve_tets(fixed);
  std::printf("sphere, boundary fixed: mean ratio %.4f -> %.4f, min dihedral %.3f -> %.3f\n",
              sf.min_mean_ratio_before, sf.min_mean_ratio_after, sf.min_dihedral_before,
              sf.min_dihedral_after);
  EXPECT_GE(sf.min_dihedral_after, 15.0);
  EXPECT_GT(sf.min_mean_ratio_after, 0.35);
}

// With the boundary flow: the worst tets of octree meshes lie at the surface (slivers between
// dual-contouring vertices). Sphere and torus at 48^3, uniform and adaptive.
struct Shape {
  const char* name;
  ImplicitPtr f;
  bool adaptive;
};

TEST(TetImprove, ImplicitShapesWithTheBoundaryFlowReachTheTarget) {
  const std::vector<Shape> shapes = {
      {"sphere", make_sphere(Vec3::Zero(), 20.0), false},
      {"torus", make_torus(Vec3::Zero(), 14.0, 6.0), false},
      {"sphere adaptive", make_sphere(Vec3::Zero(), 20.0), true},
      {"torus adaptive", make_torus(Vec3::Zero(), 14.0, 6.0), true}};
  for (const Shape& sh : shapes) {
    const ImplicitField field(sh.f, grid_for(*sh.f, 48));
    TetOptions o;
    o.adaptive = sh.adaptive;
    Mesh mesh = tetrahedralize(field, o);
    TetImproveOptions io;
    io.project = onto_isosurface(field, 0.0);
    const TetImproveStats s = improve_tets(mesh, io);
    double far = 0.0;
    for (const auto& f : boundary_surface(mesh).tris.cells)
      for (std::int32_t v : f)
        far = std::max(far, iso_distance(field, 0.0, mesh.points[static_cast<size_t>(v)]));
    std::printf(
        "%s: %lld -> %lld tets, min dihedral %.2f -> %.2f, mean ratio %.3f -> %.3f, bad %lld -> "
        "%lld, %lld moves, %lld boundary moves, %lld removals, %lld swaps, %lld contractions, "
        "boundary within %.3f voxel\n",
        sh.name, static_cast<long long>(s.tets_before), static_cast<long long>(s.tets_after),
        s.min_dihedral_before, s.min_dihedral_after, s.min_mean_ratio_before,
        s.min_mean_ratio_after, static_cast<long long>(s.bad_before),
        static_cast<long long>(s.bad_after), static_cast<long long>(s.moves),
        static_cast<long long>(s.boundary_moves), static_cast<long long>(s.edge_removals),
        static_cast<long long>(s.face_swaps), static_cast<long long>(s.contractions), far);
    EXPECT_GE(s.min_dihedral_after, 15.0) << sh.name;  // the tracker's aim
    EXPECT_LT(far, 0.5) << sh.name;
    const VolumeCheck vc = check_volume(mesh);
    EXPECT_EQ(vc.inverted, 0) << sh.name;
    EXPECT_TRUE(vc.valid()) << sh.name;
  }
}

}  // namespace
}  // namespace octomesh
