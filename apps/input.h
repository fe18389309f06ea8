// The input every meshing subcommand takes: an image file, or a built-in implicit function
// sampled on a grid (--implicit NAME --resolution N).
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "volumes/grid_field.h"
#include "volumes/volume.h"

namespace octomesh {

struct InputOptions {
  std::string path;
  std::string implicit;   // a parse_implicit spec, instead of a file
  int resolution = 64;    // samples along the longest axis of an implicit shape's box
  bool labels = false;     // --labels given (the image is read as integer labels)
  std::string label_list;  // --labels=LIST: "all" for a bare --labels, else e.g. "3,7,12"
  std::optional<float> nan_as;
};

/// Adds INPUT (positional), --implicit, --resolution, --labels and --nan-as to `cmd`.
void add_input_options(CLI::App* cmd, InputOptions& options, bool allow_implicit);

struct LoadedInput {
  std::string description;          // the file name, or "implicit:<spec>"
  Volume volume;                    // the samples of an image (empty for implicit inputs)
  ImplicitPtr implicit;             // the function of an implicit input
  std::unique_ptr<GridField> field; // what the octree reads (null for label images)
  const GridGeometry& geometry() const;
};

/// Reads the image or builds the implicit field. Throws InputError (no input, both inputs, bad
/// file, bad spec).
LoadedInput load_input(const InputOptions& options);

/// Checks a mesh output path before any work is done: a known mesh extension (the message lists
/// them) in an existing, writable folder. Throws InputError.
void check_mesh_output(const std::string& path);

/// Throws InputError when a label input holds no label but the background 0.
void check_labels(const LoadedInput& input);

/// The labels --labels=LIST selects, ascending (empty for a bare --labels: every label). Throws
/// InputError when LIST is not comma-separated integers, names the background 0, or names a
/// label the image does not hold (the message lists the labels it holds).
std::vector<std::int32_t> selected_labels(const LoadedInput& input, const InputOptions& options);

/// The isovalue to mesh at: `iso` when given (an InputError when it is outside [min, max] of the
/// image's samples; the message gives the range), else 0 for an implicit input (its surface);
/// an image input without --iso is an InputError.
double resolve_isovalue(const LoadedInput& input, const std::optional<double>& iso);

}  // namespace octomesh
