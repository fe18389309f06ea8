// Options of the surface extraction (uniform and adaptive dual contouring).
#pragma once

#include "octree/octree_options.h"

namespace octomesh {

struct SurfaceOptions {
  double iso = 0.0;          // inside is value >= iso
  bool quads = false;        // quads; otherwise each quad is split along its better diagonal
  bool adaptive = false;     // adaptive octree (octree options below); otherwise voxel level
  OctreeOptions octree;
};

}  // namespace octomesh
