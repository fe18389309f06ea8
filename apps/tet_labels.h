// octomesh tet --labels: multi-material tets of a label image (tetmesh/label_tets.h), then quality
// improvement (label_improve_options(surface): interface and boundary vertices slide within their
// sheet of the label surface, junctions fixed, no operation across materials: the interface and
// boundary triangles are kept, quality/tet_improve.h) unless --no-improve; with
// --fixed-interfaces the label surface's vertices stay (label_improve_options()).
#pragma once

#include <string>

#include "apps/input.h"
#include "apps/output_frame.h"

namespace octomesh {

class Report;

struct TetLabelsRun {
  InputOptions input;  // input.labels is set
  bool improve = true;
  /// Improvement moves the interface and boundary vertices along the label surface
  /// (label_improve_options(surface)); false (--fixed-interfaces): they stay where the label
  /// surface has them (label_improve_options()), so the labels' volumes stay exactly.
  bool move_interfaces = true;
  std::string output;
  std::string report_path;
  OutputFrame frame = OutputFrame::kLps;
};

/// Reads the label image, meshes the selected labels, improves, reports and writes. Throws
/// InputError for bad input (not a label image, one label only, unknown labels), MeshingError
/// when meshing fails.
void run_tet_labels(const TetLabelsRun& run, Report& report);

}  // namespace octomesh
