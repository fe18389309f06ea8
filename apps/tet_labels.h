// octomesh tet --labels: multi-material tets of a label image (tetmesh/label_tets.h), then quality
// improvement with the interfaces and the boundary kept (their vertices fixed, no operation
// across materials: quality/tet_improve.h) unless --no-improve.
#pragma once

#include <string>

#include "apps/input.h"
#include "apps/output_frame.h"

namespace octomesh {

class Report;

struct TetLabelsRun {
  InputOptions input;  // input.labels is set
  bool improve = true;
  std::string output;
  std::string report_path;
  OutputFrame frame = OutputFrame::kLps;
};

/// Reads the label image, meshes the selected labels, improves, reports and writes. Throws
/// InputError for bad input (not a label image, one label only, unknown labels), MeshingError
/// when meshing fails.
void run_tet_labels(const TetLabelsRun& run, Report& report);

}  // namespace octomesh
