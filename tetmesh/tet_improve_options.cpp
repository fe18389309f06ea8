#include "tetmesh/tet_improve_options.h"

#include "hexmesh/hexahedralize.h"

namespace octomesh {

namespace {

// The projector onto the region's boundary surface (see the header).
SurfaceProjector region_projector(const GridField& field, const TetOptions& tet) {
  if (tet.region != TetRegion::kInterval) return isosurface_projector(field, tet.iso);
  const SurfaceProjector lo = isosurface_projector(field, tet.interval_lo);
  const SurfaceProjector hi = isosurface_projector(field, tet.interval_hi);
  const GridField* f = &field;
  const double mid = 0.5 * (tet.interval_lo + tet.interval_hi);
  return [f, lo, hi, mid](const Vec3& x) -> Vec3 {
    const double v = f->value(f->geometry().to_index(x));
    return v < mid ? lo(x) : hi(x);
  };
}

}  // namespace

TetImproveOptions tet_improve_options(const GridField& field, const TetOptions& tet) {
  TetImproveOptions o;
  o.project = region_projector(field, tet);
  if (tet.region == TetRegion::kInside) {
    const double voxel = field.geometry().spacing.minCoeff();
    o.fit_distance = 0.1 * voxel;
    o.surface_tolerance = 0.5 * voxel;
    o.cluster_length = 0.1 * voxel;
  }
  o.optimise_below = 15.0;
  return o;
}

}  // namespace octomesh
