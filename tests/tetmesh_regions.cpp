// tetrahedralize's regions: the interval volume between two isosurfaces (a shell of two nested
// spheres), the exterior of a sphere up to the image box, and the errors for empty regions and
// bad intervals.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "common/errors.h"
#include "contour/surface.h"
#include "quality/validate.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Ids of `whole`'s points by position: exact, or within `tol` (buckets of 0.01 mm).
class PointLookup {
 public:
  PointLookup(const Mesh& whole, double tol) : whole_(whole), tol_(tol) {
    for (size_t v = 0; v < whole.points.size(); ++v)
      buckets_[bucket(whole.points[v])].push_back(static_cast<std::int32_t>(v));
  }
  std::int32_t find(const Vec3& p) const {
    const auto b = bucket(p);
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const auto it = buckets_.find({b[0] + dx, b[1] + dy, b[2] + dz});
          if (it == buckets_.end()) continue;
          for (std::int32_t v : it->second) {
            const Vec3& q = whole_.points[static_cast<size_t>(v)];
            if (tol_ == 0.0 ? q == p : (q - p).norm() <= tol_) return v;
          }
        }
    return -1;
  }

 private:
  static std::array<std::int64_t, 3> bucket(const Vec3& p) {
    return {static_cast<std::int64_t>(std::floor(p[0] * 100.0)),
            static_cast<std::int64_t>(std::floor(p[1] * 100.0)),
            static_cast<std::int64_t>(std::floor(p[2] * 100.0))};
  }
  const Mesh& whole_;
  double tol_;
  std::map<std::array<std::int64_t, 3>, std::vector<std::int32_t>> buckets_;
};

// The triangles of `part` (a surface) that occur in `whole` (a boundary surface) with the same
// points (bit for bit when `tol` is 0, else within tol mm) and the orientation given
// (`reversed`: the opposite one). Returns the count found.
size_t matching_triangles(const Mesh& whole, const Mesh& part, bool reversed, double tol) {
  const PointLookup lookup(whole, tol);
  auto canonical = [](std::array<std::int32_t, 3> t) {
    while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
    return t;
  };
  std::vector<std::array<std::int32_t, 3>> tris;
  for (const auto& t : whole.tris.cells) tris.push_back(canonical(t));
  std::sort(tris.begin(), tris.end());
  size_t found = 0;
  for (const auto& t : part.tris.cells) {
    std::array<std::int32_t, 3> m{};
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      m[k] = lookup.find(part.points[static_cast<size_t>(t[k])]);
      ok = m[k] >= 0;
    }
    if (!ok) continue;
    if (reversed) std::swap(m[1], m[2]);
    found += std::binary_search(tris.begin(), tris.end(), canonical(m)) ? 1 : 0;
  }
  return found;
}

Mesh surface_at(const GridField& field, double iso) {
  SurfaceOptions s;
  s.iso = iso;
  return extract_surface(field, s);
}

void expect_valid(const VolumeCheck& c) {
  EXPECT_TRUE(c.valid());
  EXPECT_EQ(c.inverted, 0);
  EXPECT_TRUE(c.conforming());
  EXPECT_EQ(c.overshared_faces, 0);
  EXPECT_EQ(c.hanging_nodes, 0);
  EXPECT_EQ(c.boundary.boundary_edges, 0);
  EXPECT_EQ(c.boundary.nonmanifold_edges, 0);
  EXPECT_TRUE(c.boundary.oriented());
}

TEST(TetRegions, IntervalBetweenTwoSpheresIsAValidShellBoundedByBoth) {
  // The sphere's field is 20 - |x|: the interval [0, 10] is the shell 10 <= |x| <= 20.
  const auto sphere = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(sphere, grid_for(*sphere, 64));
  TetOptions o;
  o.region = TetRegion::kInterval;
  o.interval_lo = 0.0;
  o.interval_hi = 10.0;
  TetStats stats;
  const Mesh mesh = tetrahedralize(field, o, &stats);
  EXPECT_EQ(stats.non_positive_tets, 0);
  const VolumeCheck c = check_volume(mesh);
  expect_valid(c);
  EXPECT_EQ(c.boundary.components, 2);
  const double exact = 4.0 / 3.0 * kPi * (20.0 * 20.0 * 20.0 - 10.0 * 10.0 * 10.0);
  EXPECT_NEAR(c.total_volume, exact, 0.01 * exact);
  // The boundary is the outer sphere's surface (same points, same orientation) and the inner
  // sphere's (orientation reversed: the shell lies outside it), and nothing else.
  const Mesh boundary = boundary_surface(mesh);
  const Mesh outer = surface_at(field, 0.0), inner = surface_at(field, 10.0);
  EXPECT_EQ(boundary.tris.size(), outer.tris.size() + inner.tris.size());
  EXPECT_EQ(matching_triangles(boundary, outer, false, 0.0), outer.tris.size());
  EXPECT_EQ(matching_triangles(boundary, inner, true, 1e-9), inner.tris.size());
  EXPECT_EQ(stats.boundary_points, static_cast<std::int64_t>(outer.points.size() + inner.points.size()));
}

TEST(TetRegions, ExteriorOfASphereIsValidAndBoundedByTheSphereReversed) {
  const auto sphere = make_sphere(Vec3::Zero(), 20.0);
  const ImplicitField field(sphere, grid_for(*sphere, 48));
  TetOptions o;
  o.region = TetRegion::kExterior;
  TetStats stats;
  const Mesh exterior = tetrahedralize(field, o, &stats);
  const VolumeCheck c = check_volume(exterior);
  expect_valid(c);
  EXPECT_EQ(c.boundary.components, 2);
  // The sphere's surface is part of the boundary, every triangle reversed (negating the field
  // gives the same crossings and vertices up to rounding: 1e-9 mm).
  const Mesh boundary = boundary_surface(exterior);
  const Mesh sphere_surface = surface_at(field, 0.0);
  EXPECT_EQ(matching_triangles(boundary, sphere_surface, true, 1e-9), sphere_surface.tris.size());
  // Inside and exterior together fill the box that the whole grid's mesh fills.
  const Mesh inside = tetrahedralize(field, TetOptions{});
  TetOptions all = o;
  all.iso = 1e6;  // every sample is <= iso: the region is the whole box
  const Mesh box = tetrahedralize(field, all);
  const double v_in = check_volume(inside).total_volume, v_ext = c.total_volume;
  const double v_box = check_volume(box).total_volume;
  EXPECT_NEAR(v_in + v_ext, v_box, 1e-6 * v_box);
  const double sphere_volume = 4.0 / 3.0 * kPi * 20.0 * 20.0 * 20.0;
  EXPECT_NEAR(v_box - v_ext, sphere_volume, 0.01 * sphere_volume);
}

TEST(TetRegions, EmptyRegionsAndBadIntervalsAreClearErrors) {
  const auto sphere = make_sphere(Vec3::Zero(), 10.0);
  const ImplicitField field(sphere, grid_for(*sphere, 16));
  TetOptions o;
  o.iso = 100.0;  // above every sample (the field is at most 10)
  EXPECT_THROW(tetrahedralize(field, o), EmptyRegionError);
  o.region = TetRegion::kExterior;
  o.iso = -1000.0;  // below every sample: nothing is outside
  EXPECT_THROW(tetrahedralize(field, o), EmptyRegionError);
  o.region = TetRegion::kInterval;
  o.interval_lo = 50.0;
  o.interval_hi = 60.0;
  EXPECT_THROW(tetrahedralize(field, o), EmptyRegionError);
  o.interval_lo = 5.0;
  o.interval_hi = 5.0;
  EXPECT_THROW(tetrahedralize(field, o), InputError);
  o.interval_hi = 1.0;
  EXPECT_THROW(tetrahedralize(field, o), InputError);
  o.interval_hi = std::nan("");
  EXPECT_THROW(tetrahedralize(field, o), InputError);
}

}  // namespace
}  // namespace octomesh
