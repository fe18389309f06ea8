// Off-screen pictures of meshes (VTK). Surfaces are shaded; volume meshes are cut by a plane
// through their centre, keeping whole cells, so that the inside elements show.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace octomesh {

struct RenderOptions {
  int width = 1200;
  int height = 900;
  bool edges = true;      // draw cell edges (skipped above edge_limit cells)
  size_t edge_limit = 400000;
  double azimuth = -40.0;  // degrees about the superior axis, from the anterior view
  double elevation = 15.0;
  char clip_axis = 'x';   // volume meshes: the normal of the cutting plane
};

/// Renders `mesh` into the PNG file `png_path` (atomically). Needs an X display (see
/// apps/virtual_display.h). Throws InputError for an empty mesh or a bad output path.
void render_mesh_png(const Mesh& mesh, const std::string& png_path, const RenderOptions& options);

}  // namespace octomesh
