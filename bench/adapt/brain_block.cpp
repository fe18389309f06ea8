// brain_block: the input of the README's Hessian-metric example (and of tests/adapt_brain.cpp):
// a block of ch2bet averaged to coarse voxels (default: 48 x 56 x 48 mm of the left hemisphere
// from voxel (28, 78, 68), 4 mm voxels) and meshed into tets at iso 60 (tetmesh/tetrahedralize,
// uniform), written in the image's physical frame so that `octomesh adapt --field IMAGE` can
// sample the 1 mm image's Hessian at its vertices.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "common/errors.h"
#include "mesh/mesh_io.h"
#include "tetmesh/tetrahedralize.h"
#include "volumes/grid_field.h"
#include "volumes/read_volume.h"
#include "volumes/volume.h"

int main(int argc, char** argv) {
  CLI::App app("a coarse tet mesh of a ch2bet block (the README's Hessian-metric example input)");
  std::string input = "/usr/share/mricron/templates/ch2bet.nii.gz", output;
  std::vector<int> lo = {28, 78, 68}, n = {12, 14, 12};
  int factor = 4;
  double iso = 60.0;
  app.add_option("--input", input, "the 1 mm image (default ch2bet of mricron-data)");
  app.add_option("-o,--output", output, "tet mesh (.mesh .meshb .vtu ...)")->required();
  app.add_option("--lo", lo, "first voxel of the block")->expected(3);
  app.add_option("--blocks", n, "coarse voxels per axis")->expected(3);
  app.add_option("--factor", factor, "voxels averaged per coarse voxel and axis")
      ->check(CLI::PositiveNumber);
  app.add_option("--iso", iso, "isovalue");
  CLI11_PARSE(app, argc, argv);
  try {
    const octomesh::Volume full = octomesh::read_volume(input);
    for (int a = 0; a < 3; ++a) {
      if (lo[a] < 0 || n[a] < 2 || lo[a] + factor * n[a] > full.geometry.dims[a]) {
        throw octomesh::InputError("block axis " + std::to_string(a) + " leaves the image");
      }
    }
    const octomesh::Volume coarse =
        octomesh::block_average(full, {lo[0], lo[1], lo[2]}, {n[0], n[1], n[2]}, factor);
    const octomesh::VolumeField vf(coarse);
    octomesh::TetOptions to;
    to.iso = iso;
    const octomesh::Mesh mesh = octomesh::tetrahedralize(vf, to);
    if (mesh.tets.empty()) throw octomesh::MeshingError("no tets at this isovalue in the block");
    octomesh::write_mesh(mesh, output);
    std::printf("%zu points, %zu tets -> %s\n", mesh.points.size(), mesh.tets.size(),
                output.c_str());
  } catch (const octomesh::InputError& e) {
    std::fprintf(stderr, "brain_block: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "brain_block: %s\n", e.what());
    return 1;
  }
  return 0;
}
