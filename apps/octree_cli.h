// The adaptivity options shared by surface, tet and hex: --error, --error-tol, --distance-tol,
// --min-level, --max-level, --roi, --error-field, --balance.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "octree/octree_options.h"
#include "volumes/grid_field.h"
#include "volumes/volume.h"

namespace octomesh {

struct OctreeCli {
  OctreeOptions options;
  std::string error_kind = "feature";
  std::vector<std::string> regions;  // "box:x0,y0,z0,x1,y1,z1@level", "sphere:cx,cy,cz,r@level"
  std::string error_field_path;
  // Owned here so that options.error_field stays valid while meshing.
  Volume error_volume;
  std::unique_ptr<GridField> error_field;
};

void add_octree_options(CLI::App* cmd, OctreeCli& cli);

/// Parses --roi and --error, reads --error-field (it must have the input's dims). Throws
/// InputError naming the bad value and the accepted form.
void finalize_octree_options(OctreeCli& cli, const GridGeometry& input_grid);

/// The adaptivity options as they go into a JSON report.
nlohmann::json octree_parameters(const OctreeCli& cli);

/// Parses one --roi value (exposed for tests).
RegionOfInterest parse_region(const std::string& spec);

}  // namespace octomesh
