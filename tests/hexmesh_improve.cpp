// quality/hex_improve on its own: the analytic gradient of the condition-number objective, the
// worst-hex-first ascent of the minimum scaled Jacobian, and the ch2bet block around the whole
// brain's worst hex, whose minimum fell with the sweep order of session 3 (0.273 before it, 0.250
// after, as the whole brain's 0.275 -> 0.248), as a guard on the minimum (the whole brain is
// bench/hex_bench, minutes).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "common/errors.h"
#include "hexmesh/hexahedralize.h"
#include "quality/hex_improve.h"
#include "quality/pillow.h"
#include "quality/validate.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

// A padded block of ch2bet (volumes/volume.h crop_padded; the same block as `hex_bench --block`).
Volume brain_block(const Index3& lo, std::int64_t n) {
  return crop_padded(read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz"), lo, n);
}

std::array<Vec3, 8> unit_cube() {
  return {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0),
          Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(1, 1, 1), Vec3(0, 1, 1)};
}

double min_sj(const Mesh& m) {
  double s = 1.0;
  for (const auto& h : m.hexes.cells) {
    std::array<Vec3, 8> p;
    for (int i = 0; i < 8; ++i) p[i] = m.points[static_cast<size_t>(h[i])];
    s = std::min(s, hex_scaled_jacobian9(p));
  }
  return s;
}

TEST(HexmeshImprove, ConditionEnergyGradientMatchesFiniteDifferences) {
  // The unit cube: every corner has condition number 1, so the energy of a vertex's 4 corners
  // is 4 and the gradient vanishes.
  Vec3 g;
  EXPECT_NEAR(hex_vertex_condition_energy(unit_cube(), 3, &g), 4.0, 1e-12);
  EXPECT_LT(g.norm(), 1e-12);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.2, 0.2);
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::array<Vec3, 8> p = unit_cube();
    for (Vec3& x : p) x += Vec3(jitter(rng), jitter(rng), jitter(rng));
    for (int i = 0; i < 8; ++i) {
      const double e = hex_vertex_condition_energy(p, i, &g);
      if (!std::isfinite(e)) continue;
      const double h = 1e-6;
      for (int a = 0; a < 3; ++a) {
        std::array<Vec3, 8> q = p, r = p;
        q[static_cast<size_t>(i)][a] += h;
        r[static_cast<size_t>(i)][a] -= h;
        const double fd =
            (hex_vertex_condition_energy(q, i) - hex_vertex_condition_energy(r, i)) / (2 * h);
        EXPECT_NEAR(g[a], fd, 1e-5 * std::max(1.0, std::abs(fd))) << "trial " << trial;
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 1500);
  EXPECT_THROW(hex_vertex_condition_energy(unit_cube(), 8), InputError);
}

// A 3 x 3 x 3 block of unit cubes whose 8 interior vertices are displaced.
Mesh displaced_block() {
  Mesh m;
  auto id = [](int i, int j, int k) { return static_cast<std::int32_t>(i + 4 * (j + 4 * k)); };
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i) m.points.emplace_back(i, j, k);
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i)
        m.hexes.add({id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k),
                     id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1),
                     id(i, j + 1, k + 1)});
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  for (int k = 1; k < 3; ++k)
    for (int j = 1; j < 3; ++j)
      for (int i = 1; i < 3; ++i)
        m.points[static_cast<size_t>(id(i, j, k))] += Vec3(jitter(rng), jitter(rng), jitter(rng));
  return m;
}

TEST(HexmeshImprove, WorstFirstAscentAloneRaisesTheMinimum) {
  Mesh m = displaced_block();
  const double before = min_sj(m);
  ASSERT_GT(before, 0.0);
  ASSERT_LT(before, 0.6);
  std::printf("displaced block: min SJ %.4f\n", before);
  HexImproveOptions o;
  o.smoothing_iterations = 0;
  o.optimisation_rounds = 0;
  o.maximin_rounds = 0;
  o.raise_below = 0.999;
  HexImproveStats s;
  improve_hexes(m, o, nullptr, &s);
  // The cube corners and edges are features (fixed), the face vertices are on their planes
  // already; the interior ones go back toward the grid (one vertex at a time, so the ascent
  // stalls where two hexes' worst corners balance: measured 0.963 from 0.200).
  EXPECT_NEAR(s.min_scaled_jacobian_before, before, 1e-15);
  EXPECT_GT(s.min_scaled_jacobian_after, 0.95);
  EXPECT_NEAR(s.min_scaled_jacobian_after, min_sj(m), 1e-15);
  EXPECT_EQ(check_volume(m).inverted, 0);
  // raise_below = 0 leaves it alone.
  Mesh n = displaced_block();
  o.raise_below = 0.0;
  improve_hexes(n, o, nullptr, &s);
  EXPECT_EQ(s.min_scaled_jacobian_after, before);
  o.raise_below = 1.5;
  EXPECT_THROW(improve_hexes(n, o, nullptr), InputError);
}


// improve_hexes with hex_fit_options and the hex projector toward field >= 60 (as `octomesh
// hex`); the check of the result and its hexes with two or more boundary faces.
VolumeCheck improve_to_iso60(Mesh& m, const VolumeField& field, HexImproveStats* is,
                             std::int64_t* two_plus) {
  improve_hexes(m, hex_fit_options(field.geometry()), hex_isosurface_projector(field, 60.0), is,
                hex_isosurface_distance(field, 60.0));
  const VolumeCheck vc = check_volume(m);
  *two_plus = 0;
  for (size_t k = 2; k < vc.hexes_by_boundary_faces.size(); ++k)
    *two_plus += vc.hexes_by_boundary_faces[k];
  return vc;
}

TEST(HexmeshImprove, BrainBlockMinimumScaledJacobian) {
  // ch2bet >= 60, the 32^3 block from (55, 84, 28) at 1 mm cells, around the worst hex of the
  // whole brain (`hex_bench --worst 5`: SJ 0.248 at voxel (71, 100, 44); this block alone is
  // `hex_bench --block 55 84 28 32`). Measured (2026-12-15, session 4): 35,768 hexes, min SJ
  // 0.327 (session 3's improvement: 0.250; session 2's: 0.273), mean 0.904; 211 of 8,572
  // boundary vertices beyond 0.5 voxel (session 3: 254; target 0, not met). Session 5 (the
  // searching projector, joint moves with the pillow copies, boundary_distance's search and
  // foot-point steps): min 0.360, mean 0.903, 169 beyond 0.5 (still not 0).
  const Volume v = brain_block({55, 84, 28}, 32);
  const VolumeField field(v);
  HexOptions o;
  o.iso = 60;
  o.level = -1;
  Mesh m = hexahedralize_pillowed(field, o, PillowOptions{});
  HexImproveStats is;
  std::int64_t two_plus = 0;
  const VolumeCheck vc = improve_to_iso60(m, field, &is, &two_plus);
  std::printf("brain block (55, 84, 28, 32): %zu hexes, SJ min %.4f -> %.4f mean %.4f\n",
              m.hexes.size(), is.min_scaled_jacobian_before, is.min_scaled_jacobian_after,
              is.mean_scaled_jacobian_after);
  EXPECT_TRUE(vc.valid());
  EXPECT_EQ(vc.inverted, 0);
  EXPECT_EQ(two_plus, 0);
  EXPECT_EQ(m.hexes.size(), 35768u);
  EXPECT_NEAR(is.min_scaled_jacobian_after, min_sj(m), 1e-15);
  EXPECT_GE(is.min_scaled_jacobian_after, 0.35);
  EXPECT_GE(is.mean_scaled_jacobian_after, 0.9);
  const BoundaryDistance bd = boundary_distance(m, field, 60.0);
  EXPECT_EQ(bd.vertices, vc.boundary.vertices);
  EXPECT_LE(bd.beyond_half_voxel, 169);
}

TEST(HexmeshImprove, FittingKeepsEveryHexAboveItsFloor) {
  // The worst hex of the whole brain in session 5 (SJ 0.211 at brain voxel (78.2, 131.3, 49.8),
  // `hex_bench --iso 60 --block 62 115 34 32 --worst 1`: 0.2085) is a pillow hex with four
  // boundary vertices at a staircase corner. The fitting's acceptance compared the smallest value
  // around the moved vertex only, so a move could take a good hex down to the level of a bad
  // neighbour (the pillowed boxes start at 0.05) once the vertex sat on the surface, and the
  // ascent could not raise it again. This is the 16^3 block centred there: session 5's
  // improvement ended at 0.234 on it; with the per-hex floor (no hex below min(its value, the
  // floor)) and the alternating last approach: measured (2026-12-15, session 6) min 0.309, mean
  // 0.739, 107 boundary vertices beyond 0.5 voxel (session 5: 110).
  const Volume v = brain_block({70, 123, 42}, 16);
  const VolumeField field(v);
  HexOptions o;
  o.iso = 60;
  Mesh m = hexahedralize_pillowed(field, o, PillowOptions{});
  ASSERT_EQ(m.hexes.size(), 4397u);
  HexImproveStats is;
  std::int64_t two_plus = 0;
  const VolumeCheck vc = improve_to_iso60(m, field, &is, &two_plus);
  const BoundaryDistance bd = boundary_distance(m, field, 60.0);
  std::printf("brain block (70, 123, 42, 16): SJ min %.4f -> %.4f mean %.4f, %lld beyond 0.5\n",
              is.min_scaled_jacobian_before, is.min_scaled_jacobian_after,
              is.mean_scaled_jacobian_after, static_cast<long long>(bd.beyond_half_voxel));
  EXPECT_TRUE(vc.valid());
  EXPECT_EQ(two_plus, 0);
  EXPECT_LT(is.min_scaled_jacobian_before, 0.1);
  EXPECT_NEAR(is.min_scaled_jacobian_after, min_sj(m), 1e-15);
  EXPECT_GE(is.min_scaled_jacobian_after, 0.3);
  EXPECT_GE(is.mean_scaled_jacobian_after, 0.73);
  EXPECT_LE(bd.beyond_half_voxel, 110);
}

}  // namespace
}  // namespace octomesh
