// The quality report of any mesh: counts, the validators of quality/validate.h and the Verdict
// metrics of quality/metrics.h in one call, as JSON for scripts and as a table for the terminal.
// Used by `octomesh quality MESH [--report R.json]` and by the --report of the meshing commands.
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "mesh/mesh.h"
#include "quality/metrics.h"
#include "quality/validate.h"

namespace octomesh {

struct QualityReport {
  std::int64_t points = 0, triangles = 0, quads = 0, tets = 0, hexes = 0;
  bool has_surface = false;    // the mesh has triangles or quads
  bool has_volume = false;     // the mesh has tetrahedra or hexahedra
  SurfaceCheck surface;        // of the triangles and quads (when has_surface)
  VolumeCheck volume;          // of the tets and hexes, with their boundary (when has_volume)
  MeshMetrics metrics;         // per cell type, every metric with min / mean / max / histogram
  Histogram tet_min_dihedral;  // degrees, [0, 180] by 5 (empty without tets)
  std::int64_t hexes_with_2plus_boundary_faces = 0;  // hexes with >= 2 faces on the boundary
  /// Pairs of surface triangles (quads split along 0-2) that intersect other than in the
  /// vertices or edge they share (exact, quality/self_intersection.h); -1 without surface cells.
  std::int64_t self_intersecting_pairs = -1;
  // A volume mesh is valid when check_volume says so (conforming, no inverted cell, closed and
  // oriented boundary); a surface-only mesh when it is a closed, oriented manifold without
  // degenerate faces or self-intersections that encloses a positive volume (an inside-out
  // surface is not valid). Surface cells of a volume mesh are reported but do not decide validity.
  // A mesh without cells is not valid. (Multi-material interface surfaces are non-manifold by
  // nature; check each material's region separately.)
  bool valid = false;
  std::vector<std::string> problems;  // one short line per failed check ("3 inverted cells")
};

/// Computes every check and metric of `mesh`.
/// Throws InputError when a cell references a vertex id outside the points (names the cell).
QualityReport compute_quality_report(const Mesh& mesh);

/// The report as JSON: {"points", "cells": {...}, "valid", "problems", "surface": {...},
/// "volume": {..., "boundary": {...}}, "metrics": {"triangle"|"quad"|"tetrahedron"|"hexahedron":
/// {metric: {"count", "min", "mean", "max", "histogram": {"lo", "hi", "counts", "below",
/// "above"}}}}, "tet_min_dihedral_histogram", "hexes_with_2plus_boundary_faces"}.
/// Sections of absent cell types are omitted.
nlohmann::json to_json(const QualityReport& report);

/// A readable multi-line table for the terminal (ends with a newline).
std::string to_text(const QualityReport& report);

}  // namespace octomesh
