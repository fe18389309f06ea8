// Exact comparisons of two uniform dual contouring results, shared by the fast-path tests
// (tests/contour_uniform_fastpath.cpp: stored fields against the block path;
// tests/contour_uniform_computed.cpp: computed fields against the block path and the sampled
// volume): the same points, faces and order, and the same counts in the stats.
#pragma once

#include <gtest/gtest.h>

#include "contour/surface.h"
#include "mesh/mesh.h"

namespace octomesh::uniform_compare {

inline void expect_same_stats(const SurfaceStats& a, const SurfaceStats& b) {
  EXPECT_EQ(a.blocks, b.blocks);
  EXPECT_EQ(a.active_blocks, b.active_blocks);
  EXPECT_EQ(a.surface_cells, b.surface_cells);
  EXPECT_EQ(a.multi_sheet_cells, b.multi_sheet_cells);
  EXPECT_EQ(a.ambiguous_faces, b.ambiguous_faces);
  EXPECT_EQ(a.flipped_faces, b.flipped_faces);
  EXPECT_EQ(a.mass_point_vertices, b.mass_point_vertices);
  EXPECT_EQ(a.reverted_vertices, b.reverted_vertices);
  EXPECT_EQ(a.crossings, b.crossings);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.quads, b.quads);
}

// Point for point and face for face; a must not be empty.
inline void expect_same_mesh(const Mesh& a, const Mesh& b) {
  EXPECT_GT(a.points.size(), 0u);
  EXPECT_TRUE(a.points == b.points) << a.points.size() << " vs " << b.points.size();
  EXPECT_TRUE(a.tris.cells == b.tris.cells) << a.tris.size() << " vs " << b.tris.size();
  EXPECT_TRUE(a.quads.cells == b.quads.cells) << a.quads.size() << " vs " << b.quads.size();
}

}  // namespace octomesh::uniform_compare
