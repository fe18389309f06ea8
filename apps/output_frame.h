// Meshes are made in physical coordinates (ITK's LPS frame, mm). --coords writes them in RAS
// (x and y negated, as 3D Slicer and FreeSurfer expect) or in voxel (index) coordinates instead.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "mesh/mesh.h"
#include "volumes/volume.h"

namespace octomesh {

enum class OutputFrame { kLps, kRas, kVoxel };

/// Adds --coords lps|ras|voxel to `cmd`.
void add_output_frame_option(CLI::App* cmd, OutputFrame& frame);

/// Maps the points of `mesh` (physical LPS) into `frame`. Where the map reverses orientation
/// (a voxel frame of a grid whose direction*spacing has a negative determinant), cells are
/// reordered so that surfaces stay outward and volume cells positive.
void apply_output_frame(Mesh& mesh, const GridGeometry& grid, OutputFrame frame);

class Report;

/// The last step of every meshing command: maps `mesh` into `frame` (apply_output_frame),
/// writes it to `path` (mesh/mesh_io.h) in a timed "write" phase of `report`, and records the
/// path as report["output"].
void write_in_frame(Mesh& mesh, const GridGeometry& grid, OutputFrame frame,
                    const std::string& path, Report& report);

}  // namespace octomesh
