#include "apps/octree_cli.h"

#include <sstream>

#include "common/errors.h"
#include "volumes/read_volume.h"

namespace octomesh {

void add_octree_options(CLI::App* cmd, OctreeCli& cli) {
  cmd->add_option("--error", cli.error_kind, "refinement error: feature (sum |f^{i+1}-f^i|/|grad f^i|) or qef")
      ->check(CLI::IsMember({"feature", "qef"}))
      ->default_str("feature");
  cmd->add_option("--error-tol", cli.options.error_tol, "refine cells whose error exceeds this")
      ->check(CLI::PositiveNumber)
      ->default_val(cli.options.error_tol);
  cmd->add_option("--distance-tol", cli.options.distance_tol,
                  "images: refine cells whose crossings lie further than this (voxels) from "
                  "their vertex's tangent plane (0: off)")
      ->check(CLI::NonNegativeNumber)
      ->default_val(cli.options.distance_tol);
  cmd->add_option("--min-level", cli.options.min_level, "refine every cell at least to this level")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-level", cli.options.max_level,
                  "refine no cell beyond this level (-1: the voxel level)");
  cmd->add_option("--roi", cli.regions,
                  "region refined at least to a level: box:x0,y0,z0,x1,y1,z1@L or "
                  "sphere:cx,cy,cz,r@L (mm, physical)");
  cmd->add_option("--error-field", cli.error_field_path,
                  "an image on the same grid: refine where its value exceeds --error-tol");
  cmd->add_option("--balance", cli.options.max_level_difference,
                  "largest level difference between neighbouring cells")
      ->check(CLI::IsMember({1, 2}));
}

nlohmann::json octree_parameters(const OctreeCli& cli) {
  return {{"error", cli.error_kind},
          {"error_tol", cli.options.error_tol},
          {"distance_tol", cli.options.distance_tol},
          {"min_level", cli.options.min_level},
          {"max_level", cli.options.max_level},
          {"balance", cli.options.max_level_difference},
          {"regions", cli.regions}};
}

RegionOfInterest parse_region(const std::string& spec) {
  const std::string usage =
      "expected box:x0,y0,z0,x1,y1,z1@LEVEL or sphere:cx,cy,cz,r@LEVEL";
  const auto colon = spec.find(':');
  const auto at = spec.rfind('@');
  if (colon == std::string::npos || at == std::string::npos || at < colon) {
    throw InputError("--roi '" + spec + "': " + usage);
  }
  const std::string shape = spec.substr(0, colon);
  std::vector<double> v;
  std::stringstream numbers(spec.substr(colon + 1, at - colon - 1));
  std::string item;
  while (std::getline(numbers, item, ',')) {
    try {
      size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw InputError("--roi '" + spec + "': '" + item + "' is not a number; " + usage);
    }
  }
  RegionOfInterest r;
  try {
    size_t used = 0;
    const std::string level = spec.substr(at + 1);
    r.level = std::stoi(level, &used);
    if (used != level.size() || r.level < 0) throw std::invalid_argument(level);
  } catch (const std::exception&) {
    throw InputError("--roi '" + spec + "': the level after '@' must be a whole number >= 0");
  }
  if (shape == "box" && v.size() == 6) {
    r.shape = RegionOfInterest::Shape::kBox;
    r.a = Vec3(std::min(v[0], v[3]), std::min(v[1], v[4]), std::min(v[2], v[5]));
    r.b = Vec3(std::max(v[0], v[3]), std::max(v[1], v[4]), std::max(v[2], v[5]));
  } else if (shape == "sphere" && v.size() == 4 && v[3] > 0) {
    r.shape = RegionOfInterest::Shape::kSphere;
    r.a = Vec3(v[0], v[1], v[2]);
    r.b = Vec3(v[3], 0, 0);
  } else {
    throw InputError("--roi '" + spec + "': " + usage);
  }
  return r;
}

void finalize_octree_options(OctreeCli& cli, const GridGeometry& grid) {
  cli.options.error = cli.error_kind == "qef" ? OctreeOptions::Error::kQefResidual
                                              : OctreeOptions::Error::kFeatureSensitive;
  cli.options.regions.clear();
  for (const auto& s : cli.regions) cli.options.regions.push_back(parse_region(s));
  if (cli.options.max_level >= 0 && cli.options.max_level < cli.options.min_level) {
    throw InputError("--max-level " + std::to_string(cli.options.max_level) +
                     " is below --min-level " + std::to_string(cli.options.min_level));
  }
  if (!cli.error_field_path.empty()) {
    cli.error_volume = read_volume(cli.error_field_path);
    if (cli.error_volume.geometry.dims != grid.dims) {
      const auto& d = cli.error_volume.geometry.dims;
      throw InputError("--error-field '" + cli.error_field_path + "' has dims " +
                       std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" +
                       std::to_string(d[2]) + ", expected the input's " +
                       std::to_string(grid.dims[0]) + "x" + std::to_string(grid.dims[1]) + "x" +
                       std::to_string(grid.dims[2]));
    }
    cli.error_field = std::make_unique<VolumeField>(cli.error_volume);
    cli.options.error_field = cli.error_field.get();
  }
}

}  // namespace octomesh
