// Mesh -> VTK data set. An adapter header: it includes VTK, so only the VTK adapter targets
// (octomesh_mesh_io, octomesh_render, bench/) may include it, never a core file.
#pragma once

#include <vtkSmartPointer.h>
#include <vtkUnstructuredGrid.h>

#include "mesh/mesh.h"

namespace octomesh {

/// All cells of `mesh` as a vtkUnstructuredGrid: tris, quads, tets, hexes in that order
/// (VTK_TRIANGLE, VTK_QUAD, VTK_TETRA, VTK_HEXAHEDRON; the node orders are the same), double
/// points, cell data "material" (and "other_material" when a block has it, -1 elsewhere), point
/// data "tags" when the mesh has tags. Throws InputError for inconsistent arrays (check_mesh).
vtkSmartPointer<vtkUnstructuredGrid> to_vtk_unstructured_grid(const Mesh& mesh);

}  // namespace octomesh
