// What the adaptive surface suites (tests/contour_adaptive*.cpp) share: the Colin27 images read
// once per test binary, the options of the brain surfaces (iso 60, --error-tol 16), the checks of
// a closed outward surface and the worst sample of a mesh by surface_error's distance.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "contour/surface_error.h"
#include "contour/surface_options.h"
#include "mesh/mesh.h"
#include "quality/validate.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"

namespace octomesh::adaptive_test {

/// ch2bet.nii.gz (181 x 217 x 181, 1 mm), read once.
inline const Volume& ch2bet() {
  static const Volume v = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  return v;
}

/// ch2better.nii.gz (301 x 370 x 316, 0.5 mm), read once.
inline const Volume& ch2better() {
  static const Volume v = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2better.nii.gz");
  return v;
}

/// The adaptive brain surface of the benchmark: iso 60, error_tol 16, this collapse tolerance.
inline SurfaceOptions brain_options(double collapse_tol) {
  SurfaceOptions o;
  o.iso = 60.0;
  o.adaptive = true;
  o.octree.error_tol = 16.0;
  o.collapse_tol = collapse_tol;
  return o;
}

/// Closed, oriented, no degenerate face or unused point, outward (positive enclosed volume).
inline void expect_closed_outward(const SurfaceCheck& c) {
  EXPECT_TRUE(c.closed_manifold()) << "boundary " << c.boundary_edges << " non-manifold edges "
                                   << c.nonmanifold_edges << " vertices " << c.nonmanifold_vertices;
  EXPECT_TRUE(c.oriented()) << c.misoriented_edges << " misoriented edges";
  EXPECT_EQ(c.degenerate_faces, 0);
  EXPECT_EQ(c.unreferenced_vertices, 0);
  EXPECT_GT(c.enclosed_volume, 0.0);
}

/// The largest distance_to_isosurface over the mesh's points and triangle centroids (index
/// coordinates of the field), and where it is (*at, index coordinates).
inline double worst_sample(const Mesh& m, const GridField& field, double iso, Vec3* at) {
  double worst = 0.0;
  auto check = [&](const Vec3& physical) {
    const Vec3 p = field.geometry().to_index(physical);
    const double d = distance_to_isosurface(field, iso, p);
    if (d > worst) {
      worst = d;
      *at = p;
    }
  };
  for (const Vec3& p : m.points) check(p);
  for (const auto& t : m.tris.cells) check((m.points[t[0]] + m.points[t[1]] + m.points[t[2]]) / 3.0);
  return worst;
}

}  // namespace octomesh::adaptive_test
