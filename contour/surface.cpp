#include "contour/surface.h"

#include <chrono>

#include "common/errors.h"
#include "contour/uniform_dc.h"

#if __has_include("contour/adaptive_dc.h")
#include "contour/adaptive_dc.h"
#define OCTOMESH_HAVE_ADAPTIVE_DC 1
#endif

namespace octomesh {

Mesh extract_surface(const GridField& field, const SurfaceOptions& options, SurfaceStats* stats) {
  if (!options.adaptive) return uniform_dual_contour(field, options, stats);
#ifdef OCTOMESH_HAVE_ADAPTIVE_DC
  const auto start = std::chrono::steady_clock::now();
  AdaptiveStats adaptive;
  Mesh mesh = adaptive_dual_contour(field, options, &adaptive);
  if (stats != nullptr) {
    *stats = SurfaceStats{};
    stats->adaptive = true;
    stats->vertices = static_cast<std::int64_t>(mesh.points.size());
    stats->triangles = static_cast<std::int64_t>(mesh.tris.size());
    stats->quads = static_cast<std::int64_t>(mesh.quads.size());
    stats->seconds_total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return mesh;
#else
  throw MeshingError("--adaptive: adaptive dual contouring is not yet available in this build");
#endif
}

}  // namespace octomesh
