#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkDataSetSurfaceFilter.h>
#include <vtkExtractGeometry.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkPlane.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolyDataNormals.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkUnstructuredGrid.h>
#include <vtkWindowToImageFilter.h>

#include <algorithm>
#include <set>

#include "apps/render.h"
#include "common/atomic_file.h"
#include "common/errors.h"
#include "mesh/vtk_convert.h"

namespace octomesh {

namespace {

// The cells drawn: the volume cells of a volume mesh (cut open below), else its surface cells.
Mesh cells_to_draw(const Mesh& mesh) {
  Mesh cells;
  cells.points = mesh.points;
  if (mesh.has_volume_cells()) {
    cells.tets = mesh.tets;
    cells.hexes = mesh.hexes;
  } else {
    cells.tris = mesh.tris;
    cells.quads = mesh.quads;
  }
  return cells;
}

}  // namespace

void render_mesh_png(const Mesh& mesh, const std::string& png_path, const RenderOptions& o) {
  if (mesh.cell_count() == 0) throw InputError("nothing to render: the mesh has no cells");
  AtomicOutput out(png_path);
  const bool volume = mesh.has_volume_cells();
  vtkSmartPointer<vtkUnstructuredGrid> grid = to_vtk_unstructured_grid(cells_to_draw(mesh));

  vtkNew<vtkDataSetSurfaceFilter> surface;
  vtkNew<vtkExtractGeometry> clip;
  double bounds[6];
  grid->GetBounds(bounds);
  if (volume) {
    // Keep the whole cells on one side of a plane through the centre.
    vtkNew<vtkPlane> plane;
    plane->SetOrigin(0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]),
                     0.5 * (bounds[4] + bounds[5]));
    plane->SetNormal(o.clip_axis == 'x' ? 1 : 0, o.clip_axis == 'y' ? 1 : 0,
                     o.clip_axis == 'z' ? 1 : 0);
    clip->SetInputData(grid);
    clip->SetImplicitFunction(plane);
    clip->ExtractInsideOn();
    clip->ExtractBoundaryCellsOn();
    surface->SetInputConnection(clip->GetOutputPort());
  } else {
    surface->SetInputData(grid);
  }
  vtkNew<vtkPolyDataNormals> normals;
  normals->SetInputConnection(surface->GetOutputPort());
  normals->SetFeatureAngle(60.0);
  normals->SplittingOn();
  normals->ConsistencyOff();  // our surfaces are oriented; keep their orientation

  std::set<int> materials;
  for (const auto* m : {&mesh.tris.material, &mesh.quads.material, &mesh.tets.material,
                        &mesh.hexes.material}) {
    materials.insert(m->begin(), m->end());
  }
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(normals->GetOutputPort());
  if (materials.size() > 1) {
    vtkNew<vtkLookupTable> lut;
    lut->SetHueRange(0.0, 0.85);
    lut->SetSaturationRange(0.55, 0.55);
    lut->SetValueRange(0.95, 0.95);
    lut->Build();
    mapper->SetLookupTable(lut);
    mapper->SetScalarRange(*materials.begin(), *materials.rbegin());
    mapper->SetScalarModeToUseCellFieldData();
    mapper->SelectColorArray("material");
    mapper->ScalarVisibilityOn();
  } else {
    mapper->ScalarVisibilityOff();
  }
  vtkNew<vtkActor> actor;
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(0.93, 0.82, 0.70);
  actor->GetProperty()->SetSpecular(0.2);
  actor->GetProperty()->SetSpecularPower(20);
  if (o.edges && mesh.cell_count() <= o.edge_limit) {
    actor->GetProperty()->EdgeVisibilityOn();
    actor->GetProperty()->SetEdgeColor(0.25, 0.22, 0.2);
    actor->GetProperty()->SetLineWidth(0.6f);
  }

  vtkNew<vtkRenderer> renderer;
  renderer->AddActor(actor);
  renderer->SetBackground(1.0, 1.0, 1.0);
  renderer->SetBackground2(0.78, 0.82, 0.88);
  renderer->GradientBackgroundOn();
  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  window->AddRenderer(renderer);
  window->SetSize(o.width, o.height);
  // Physical LPS frame: look from the anterior (-y) with the superior (+z) axis up, then turn.
  vtkCamera* camera = renderer->GetActiveCamera();
  const double centre[3] = {0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]),
                            0.5 * (bounds[4] + bounds[5])};
  camera->SetFocalPoint(centre);
  camera->SetPosition(centre[0], centre[1] - 1.0, centre[2]);
  camera->SetViewUp(0.0, 0.0, 1.0);
  camera->Azimuth(o.azimuth);
  camera->Elevation(o.elevation);
  camera->OrthogonalizeViewUp();
  renderer->ResetCamera();
  camera->Zoom(1.4);
  window->Render();

  vtkNew<vtkWindowToImageFilter> capture;
  capture->SetInput(window);
  capture->ReadFrontBufferOff();
  capture->Update();
  vtkNew<vtkPNGWriter> writer;
  writer->SetFileName(out.path().c_str());
  writer->SetInputConnection(capture->GetOutputPort());
  writer->Write();
  if (writer->GetErrorCode() != 0) throw InputError("cannot write picture '" + png_path + "'");
  out.commit();
}

}  // namespace octomesh
