#include "apps/input.h"

#include <algorithm>
#include <climits>
#include <sstream>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "contour/labels_dc.h"
#include "mesh/mesh_io.h"
#include "volumes/implicit.h"
#include "volumes/read_volume.h"

namespace octomesh {

void add_input_options(CLI::App* cmd, InputOptions& o, bool allow_implicit) {
  cmd->add_option("input", o.path,
                  "image file: .nii .nii.gz .mha .mhd .nrrd .nhdr .vti .vdb, or a DICOM folder");
  if (allow_implicit) {
    cmd->add_option("--implicit", o.implicit,
                    "a built-in implicit shape instead of a file, e.g. sphere, torus:R=20,r=8");
    cmd->add_option("--resolution", o.resolution,
                    "samples along the longest axis of the implicit shape's box")
        ->check(CLI::Range(4, 1 << 20));
  }
  cmd->add_flag("--labels{all}", o.label_list,
                "read the image as integer labels (a segmentation); --labels=3,7,12 keeps only "
                "those labels (the others become background 0)")
      ->each([&o](const std::string&) { o.labels = true; });
  cmd->add_option("--nan-as", o.nan_as, "replace NaN and infinite voxels by this value");
}

const GridGeometry& LoadedInput::geometry() const {
  return field ? field->geometry() : volume.geometry;
}

LoadedInput load_input(const InputOptions& o) {
  LoadedInput in;
  if (!o.path.empty() && !o.implicit.empty()) {
    throw InputError("give an input file or --implicit, not both");
  }
  if (o.path.empty() && o.implicit.empty()) {
    throw InputError("no input: give an image file (or --implicit NAME)");
  }
  if (!o.implicit.empty()) {
    in.description = "implicit:" + o.implicit;
    in.implicit = parse_implicit(o.implicit);
    in.field = std::make_unique<ImplicitField>(in.implicit, grid_for(*in.implicit, o.resolution));
    return in;
  }
  in.description = o.path;
  VolumeReadOptions ro;
  ro.labels = o.labels;
  ro.nan_as = o.nan_as;
  in.volume = read_volume(o.path, ro);
  if (!in.volume.is_labels()) in.field = std::make_unique<VolumeField>(in.volume);
  return in;
}

void check_mesh_output(const std::string& path) {
  const std::vector<std::string> known = mesh_extensions();
  const std::string ext = file_extension(path);
  if (std::find(known.begin(), known.end(), ext) == known.end()) {
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : " ") + k;
    throw InputError("output '" + path + "': unknown mesh extension '" + ext +
                     "'; known: " + list);
  }
  check_output_path(path);
}

void check_labels(const LoadedInput& input) {
  const auto& l = input.volume.labels;
  if (std::all_of(l.begin(), l.end(), [](std::int32_t v) { return v == 0; })) {
    throw InputError("label image '" + input.description +
                     "' holds no label other than the background 0");
  }
}

std::vector<std::int32_t> selected_labels(const LoadedInput& input, const InputOptions& options) {
  std::vector<std::int32_t> ids;
  if (options.label_list.empty() || options.label_list == "all") return ids;
  std::stringstream list(options.label_list);
  std::string item;
  while (std::getline(list, item, ',')) {
    std::size_t used = 0;
    long value = 0;
    try {
      value = std::stol(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (item.empty() || used != item.size() || value < INT32_MIN || value > INT32_MAX) {
      throw InputError("--labels=" + options.label_list + ": '" + item +
                       "' is not an integer label; give e.g. --labels=3,7,12 (or --labels for all)");
    }
    ids.push_back(static_cast<std::int32_t>(value));
  }
  std::vector<std::int32_t> present;
  for (std::int32_t l : labels_present(input.volume))
    if (l != 0) present.push_back(l);
  for (std::int32_t l : ids) {
    if (l == 0 || !std::binary_search(present.begin(), present.end(), l)) {
      throw InputError("--labels: label " + std::to_string(l) +
                       (l == 0 ? " is the background" : " does not exist in '" + input.description + "'") +
                       "; its labels are " + label_ranges(present) + " (0 is the background)");
    }
  }
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

double resolve_isovalue(const LoadedInput& input, const std::optional<double>& given) {
  if (!given) {
    if (!input.implicit) throw InputError("--iso is required for an image input");
    return 0.0;
  }
  const double iso = *given;
  if (input.implicit || input.volume.values.empty()) return iso;
  const auto [lo, hi] = std::minmax_element(input.volume.values.begin(), input.volume.values.end());
  if (iso < *lo || iso > *hi) {
    std::ostringstream s;
    s << "isovalue " << iso << " is outside the data range [" << *lo << ", " << *hi << "] of '"
      << input.description << "'";
    throw InputError(s.str());
  }
  return iso;
}

}  // namespace octomesh
