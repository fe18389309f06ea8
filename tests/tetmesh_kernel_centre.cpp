// kernel_centre against a brute-force reference: on random star-shaped and folded polyhedra (a
// subdivided octahedron with random radii) the point it returns sees every face (exact
// orientation), its clearance (distance to the nearest face plane) is at least that of every
// kernel vertex found by intersecting all plane triples and of their mean, and it finds a kernel
// exactly when the brute force finds one with positive clearance.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "quality/predicates.h"
#include "tetmesh/kernel_repair.h"

namespace octomesh {
namespace {

using Tri = std::array<std::int32_t, 3>;

// The octahedron's faces subdivided `levels` times, points on the unit sphere, oriented towards
// the centre.
void sphere(int levels, std::vector<Vec3>* p, std::vector<Tri>* faces) {
  *p = {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1), Vec3(0, 0, -1)};
  faces->clear();
  for (int x : {0, 1})
    for (int y : {2, 3})
      for (int z : {4, 5}) faces->push_back({x, y, z});
  for (int l = 0; l < levels; ++l) {
    std::vector<Tri> next;
    std::vector<std::pair<std::pair<int, int>, int>> mids;
    auto mid = [&](int a, int b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      for (const auto& m : mids)
        if (m.first == key) return m.second;
      p->push_back(((*p)[a] + (*p)[b]).normalized());
      mids.push_back({key, static_cast<int>(p->size()) - 1});
      return mids.back().second;
    };
    for (const Tri& f : *faces) {
      const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
      next.push_back({f[0], ab, ca});
      next.push_back({ab, f[1], bc});
      next.push_back({ca, bc, f[2]});
      next.push_back({ab, bc, ca});
    }
    *faces = next;
  }
  for (Tri& f : *faces) {
    const Vec3 n = ((*p)[f[1]] - (*p)[f[0]]).cross((*p)[f[2]] - (*p)[f[0]]);
    if (n.dot(-(*p)[f[0]]) < 0) std::swap(f[1], f[2]);
  }
}

// The faces' unit normals and offsets (n . x - o >= 0 on the side they face).
struct Planes {
  std::vector<Vec3> n;
  std::vector<double> o;
  Planes(const std::vector<Vec3>& p, const std::vector<Tri>& faces) {
    for (const Tri& f : faces) {
      n.push_back((p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]).normalized());
      o.push_back(n.back().dot(p[f[0]]));
    }
  }
  double clearance(const Vec3& x) const {
    double worst = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < n.size(); ++i) worst = std::min(worst, n[i].dot(x) - o[i]);
    return worst;
  }
  // The kernel's vertices by intersecting every triple of planes.
  std::vector<Vec3> kernel_vertices() const {
    std::vector<Vec3> out;
    const size_t m = n.size();
    for (size_t i = 0; i < m; ++i)
      for (size_t j = i + 1; j < m; ++j)
        for (size_t k = j + 1; k < m; ++k) {
          const double det = n[i].cross(n[j]).dot(n[k]);
          if (std::fabs(det) < 1e-12) continue;
          const Vec3 x = (o[i] * n[j].cross(n[k]) + o[j] * n[k].cross(n[i]) + o[k] * n[i].cross(n[j])) / det;
          if (clearance(x) > -1e-12) out.push_back(x);
        }
    return out;
  }
};

TEST(KernelCentre, HasTheLargestClearanceOnRandomPolyhedraAndFindsEveryKernel) {
  std::mt19937 rng(12345);
  int with_kernel = 0, without = 0;
  for (int shape = 0; shape < 120; ++shape) {
    std::vector<Vec3> p;
    std::vector<Tri> faces;
    sphere(shape % 6 == 0 ? 2 : 1, &p, &faces);
    const double amplitude = shape % 3 == 0 ? 0.15 : (shape % 3 == 1 ? 0.3 : 0.5);
    std::uniform_real_distribution<double> r(1.0 - amplitude, 1.0 + amplitude), d(-amplitude, amplitude);
    const Vec3 shift(0.3 * shape, -7.0, 100.0);
    for (Vec3& x : p) x = x * r(rng) + Vec3(d(rng), d(rng), d(rng)) + shift;
    const Planes planes(p, faces);
    const std::vector<Vec3> vertices = planes.kernel_vertices();
    double reference = -std::numeric_limits<double>::infinity();
    if (!vertices.empty()) {
      Vec3 mean = Vec3::Zero();
      for (const Vec3& v : vertices) mean += v;
      mean /= static_cast<double>(vertices.size());
      reference = planes.clearance(mean);
      for (const Vec3& v : vertices) reference = std::max(reference, planes.clearance(0.5 * (mean + v)));
    }
    Vec3 at(0, 0, 0);
    const bool found = kernel_centre(p, faces, &at);
    if (reference > 1e-6) {
      ASSERT_TRUE(found) << "shape " << shape << " reference clearance " << reference;
    }
    if (vertices.empty()) {
      ASSERT_FALSE(found) << "shape " << shape;
    }
    if (!found) {
      ++without;
      continue;
    }
    ++with_kernel;
    for (const Tri& f : faces) ASSERT_GT(orient3d(p[f[0]], p[f[1]], p[f[2]], at), 0) << "shape " << shape;
    EXPECT_GE(planes.clearance(at), reference - 1e-9) << "shape " << shape;
  }
  // Both outcomes occur: the test covers kernels and folds.
  EXPECT_GT(with_kernel, 20);
  EXPECT_GT(without, 20);
}

}  // namespace
}  // namespace octomesh
