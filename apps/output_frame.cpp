#include "apps/output_frame.h"

#include <Eigen/LU>
#include <map>
#include <utility>

#include "apps/report.h"
#include "mesh/mesh_io.h"

namespace octomesh {

void add_output_frame_option(CLI::App* cmd, OutputFrame& frame) {
  const std::map<std::string, OutputFrame> names{
      {"lps", OutputFrame::kLps}, {"ras", OutputFrame::kRas}, {"voxel", OutputFrame::kVoxel}};
  cmd->add_option("--coords", frame, "coordinates of the output: lps (physical, ITK), ras, voxel")
      ->transform(CLI::CheckedTransformer(names, CLI::ignore_case))
      ->default_str("lps");
}

namespace {

// Reverses the orientation of every cell: surfaces flip their normal, volume cells their sign.
void reverse_orientation(Mesh& mesh) {
  for (auto& t : mesh.tris.cells) std::swap(t[1], t[2]);
  for (auto& q : mesh.quads.cells) std::swap(q[1], q[3]);
  for (auto& t : mesh.tets.cells) std::swap(t[1], t[2]);
  for (auto& h : mesh.hexes.cells) {
    std::swap(h[1], h[3]);
    std::swap(h[5], h[7]);
  }
}

}  // namespace

void apply_output_frame(Mesh& mesh, const GridGeometry& grid, OutputFrame frame) {
  switch (frame) {
    case OutputFrame::kLps:
      return;
    case OutputFrame::kRas:  // a rotation by pi about z: orientation is kept
      for (auto& p : mesh.points) p = Vec3(-p.x(), -p.y(), p.z());
      return;
    case OutputFrame::kVoxel: {
      for (auto& p : mesh.points) p = grid.to_index(p);
      const double det = grid.direction.determinant() * grid.spacing.prod();
      if (det < 0) reverse_orientation(mesh);
      return;
    }
  }
}

void write_in_frame(Mesh& mesh, const GridGeometry& grid, OutputFrame frame,
                    const std::string& path, Report& report) {
  apply_output_frame(mesh, grid, frame);
  {
    PhaseTimer t(report, "write");
    write_mesh(mesh, path);
  }
  report.json()["output"] = path;
}

}  // namespace octomesh
