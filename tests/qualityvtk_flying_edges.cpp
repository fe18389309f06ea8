// The exact self-intersection test on a surface with many exact degeneracies: vtkFlyingEdges3D on
// Colin27 ch2bet at iso 60, in index coordinates (float points), as in ANCHORS.md. Its counts were
// established by the first version of the test (a BVH broad phase, GMP exact stage) and must not
// move with the faster one.
#include <gtest/gtest.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <string>
#include <utility>
#include <vector>

#include "quality/self_intersection.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

Mesh flying_edges(const Volume& v, double iso) {
  vtkNew<vtkFloatArray> scalars;
  scalars->SetArray(const_cast<float*>(v.values.data()), static_cast<vtkIdType>(v.values.size()),
                    /*save=*/1);
  vtkNew<vtkImageData> image;
  image->SetDimensions(static_cast<int>(v.dims()[0]), static_cast<int>(v.dims()[1]),
                       static_cast<int>(v.dims()[2]));
  image->GetPointData()->SetScalars(scalars);
  vtkNew<vtkFlyingEdges3D> fe;
  fe->SetInputData(image);
  fe->SetValue(0, iso);
  fe->ComputeNormalsOff();
  fe->ComputeGradientsOff();
  fe->ComputeScalarsOff();
  fe->Update();
  vtkPolyData* poly = fe->GetOutput();
  Mesh m;
  vtkPoints* pts = poly->GetPoints();
  m.points.resize(static_cast<size_t>(pts->GetNumberOfPoints()));
  for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i) {
    double p[3];
    pts->GetPoint(i, p);
    m.points[static_cast<size_t>(i)] = Vec3(p[0], p[1], p[2]);
  }
  vtkCellArray* polys = poly->GetPolys();
  polys->InitTraversal();
  vtkIdType n = 0;
  const vtkIdType* ids = nullptr;
  while (polys->GetNextCell(n, ids)) {
    EXPECT_EQ(n, 3);
    m.tris.add({static_cast<std::int32_t>(ids[0]), static_cast<std::int32_t>(ids[1]),
                static_cast<std::int32_t>(ids[2])});
  }
  return m;
}

TEST(FlyingEdgesSelfIntersection, Ch2betAtIso60HasTheKnownDegenerateAndIntersectingCounts) {
  const Volume v = read_volume(std::string(OCTOMESH_MRICRON_DIR) + "/ch2bet.nii.gz");
  const Mesh m = flying_edges(v, 60.0);
  ASSERT_EQ(m.tris.size(), 604564u);
  const SelfIntersection si = find_self_intersections(m, 4);
  EXPECT_EQ(si.degenerate_faces, 16186u);
  EXPECT_EQ(si.pairs, 126947u);
  // The convention of ANCHORS.md: pairs of non-zero-area faces plus one per zero-area face.
  EXPECT_EQ(si.pairs_without_degenerate + si.degenerate_faces, 103805u);
  // The smallest pairs, as the first version reported them.
  const std::vector<std::pair<int, int>> smallest = {{2240, 2258}, {2240, 3615}, {2240, 3636},
                                                     {2240, 3637}};
  EXPECT_EQ(si.examples, smallest);
}

}  // namespace
}  // namespace octomesh
