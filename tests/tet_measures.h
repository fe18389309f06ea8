// Whole-mesh measures shared by the tet improvement tests: the smallest dihedral angle (-1 when
// a tet is not positive), the count of non-positive tets by the exact predicate, the signed
// total volume.
#pragma once

#include <algorithm>

#include "mesh/mesh.h"
#include "quality/metrics.h"
#include "quality/predicates.h"

namespace octomesh::tet_measures {

inline double min_dihedral(const Mesh& m) {
  double d = 180.0;
  for (const auto& t : m.tets.cells) {
    const TetMetrics q = tet_metrics({m.points[static_cast<size_t>(t[0])],
                                      m.points[static_cast<size_t>(t[1])],
                                      m.points[static_cast<size_t>(t[2])],
                                      m.points[static_cast<size_t>(t[3])]});
    d = std::min(d, q.volume > 0 ? q.min_dihedral : -1.0);
  }
  return d;
}

inline int non_positive(const Mesh& m) {
  int n = 0;
  for (const auto& t : m.tets.cells)
    n += orient3d(m.points[static_cast<size_t>(t[0])], m.points[static_cast<size_t>(t[1])],
                  m.points[static_cast<size_t>(t[2])], m.points[static_cast<size_t>(t[3])]) <= 0;
  return n;
}

inline double total_volume(const Mesh& m) {
  double v = 0.0;
  for (const auto& t : m.tets.cells)
    v += tet_volume(m.points[static_cast<size_t>(t[0])], m.points[static_cast<size_t>(t[1])],
                    m.points[static_cast<size_t>(t[2])], m.points[static_cast<size_t>(t[3])]);
  return v;
}

}  // namespace octomesh::tet_measures
