// quality/metrics.h against VTK 9.1's vtkMeshQuality (Verdict) on random valid tetrahedra and
// hexahedra: every metric both compute agrees to 1e-12 relative, except the three documented
// departures of VTK 9.1's bundled Verdict, which are asserted as departures (VTK's value matches
// its own formula, ours the documented definition, and the two differ).
#include <gtest/gtest.h>
#include <vtkHexahedron.h>
#include <vtkMeshQuality.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkTetra.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "quality/metrics.h"
#include "quality/predicates.h"

namespace octomesh {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kSamples = 500;

// |a - b| <= tol max(|a|, |b|, 1e-300)
bool close(double a, double b, double tol = 1e-12) {
  return std::fabs(a - b) <= tol * std::max({std::fabs(a), std::fabs(b), 1e-300});
}

template <typename Cell, std::size_t N>
void set_points(Cell& cell, const std::array<Vec3, N>& p) {
  for (std::size_t i = 0; i < N; ++i) {
    cell.GetPoints()->SetPoint(static_cast<vtkIdType>(i), p[i].x(), p[i].y(), p[i].z());
    cell.GetPointIds()->SetId(static_cast<vtkIdType>(i), static_cast<vtkIdType>(i));
  }
}

// A random rotation times a random anisotropic scaling, and a random offset.
struct Affine {
  Eigen::Matrix3d m;
  Vec3 t;
  Vec3 operator()(const Vec3& p) const { return m * p + t; }
};

Affine random_affine(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), s(0.3, 3.0);
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
  Affine a;
  a.m = q.toRotationMatrix() * Eigen::Vector3d(s(rng), s(rng), s(rng)).asDiagonal();
  a.t = Vec3(10 * u(rng), 10 * u(rng), 10 * u(rng));
  return a;
}

// Random positive tets with scaled Jacobian at least 0.05 (well away from flat).
std::vector<std::array<Vec3, 4>> random_tets(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<std::array<Vec3, 4>> out;
  while (static_cast<int>(out.size()) < kSamples) {
    std::array<Vec3, 4> p;
    for (Vec3& x : p) x = Vec3(u(rng), u(rng), u(rng)) * 5.0;
    if (orient3d(p[0], p[1], p[2], p[3]) < 0) std::swap(p[2], p[3]);
    if (tet_metrics(p).scaled_jacobian < 0.05) continue;
    out.push_back(p);
  }
  return out;
}

// Random valid hexes: the unit cube (VTK order) with corners moved by up to 0.2, mapped by a
// random affine map; every corner tet positive and the scaled Jacobian at least 0.1.
std::vector<std::array<Vec3, 8>> random_hexes(std::mt19937_64& rng, double jitter) {
  const std::array<Vec3, 8> cube = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0),
                                    Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(1, 1, 1), Vec3(0, 1, 1)};
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<std::array<Vec3, 8>> out;
  while (static_cast<int>(out.size()) < kSamples) {
    const Affine a = random_affine(rng);
    std::array<Vec3, 8> p;
    for (int i = 0; i < 8; ++i) p[i] = a(cube[i] + jitter * Vec3(u(rng), u(rng), u(rng)));
    if (hex_orientation(p) != 1 || hex_metrics(p).scaled_jacobian < 0.1) continue;
    out.push_back(p);
  }
  return out;
}

struct Compared {
  std::string name;
  std::function<double(const TetMetrics&)> ours;
  double (*vtk)(vtkCell*);
};

TEST(QualityVtkCompare, TetMetricsAgreeWithVtkMeshQuality) {
  std::mt19937_64 rng(7);
  const std::vector<Compared> metrics = {
      {"volume", [](const TetMetrics& m) { return m.volume; }, vtkMeshQuality::TetVolume},
      {"aspect_ratio", [](const TetMetrics& m) { return m.aspect_ratio; },
       vtkMeshQuality::TetAspectRatio},
      {"radius_ratio", [](const TetMetrics& m) { return m.radius_ratio; },
       vtkMeshQuality::TetRadiusRatio},
      {"edge_ratio", [](const TetMetrics& m) { return m.edge_ratio; },
       vtkMeshQuality::TetEdgeRatio},
      {"scaled_jacobian", [](const TetMetrics& m) { return m.scaled_jacobian; },
       vtkMeshQuality::TetScaledJacobian},
      {"condition", [](const TetMetrics& m) { return m.condition; },
       vtkMeshQuality::TetCondition},
      // Verdict's tet "shape" is the mean ratio (Joe-Liu).
      {"mean_ratio", [](const TetMetrics& m) { return m.mean_ratio; }, vtkMeshQuality::TetShape},
  };
  vtkNew<vtkTetra> cell;
  for (const auto& p : random_tets(rng)) {
    set_points(*cell, p);
    const TetMetrics m = tet_metrics(p);
    for (const Compared& c : metrics) {
      const double vtk = c.vtk(cell);
      ASSERT_TRUE(close(c.ours(m), vtk)) << c.name << ": ours " << c.ours(m) << ", VTK " << vtk;
    }
  }
}

// The dihedral angle at edge (i, j): the angle between the two faces through it, i.e. between the
// other two vertices projected along the edge.
double dihedral(const std::array<Vec3, 4>& p, int i, int j) {
  int k = -1, l = -1;
  for (int v = 0; v < 4; ++v) {
    if (v == i || v == j) continue;
    (k < 0 ? k : l) = v;
  }
  const Vec3 e = (p[j] - p[i]).normalized();
  Vec3 a = p[k] - p[i], b = p[l] - p[i];
  a -= a.dot(e) * e;
  b -= b.dot(e) * e;
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / kPi;
}

TEST(QualityVtkCompare, TetMinDihedralIsTheGeometricAngleWhereVtk91Departs) {
  std::mt19937_64 rng(8);
  vtkNew<vtkTetra> cell;
  // The regular tet: both give arccos(1/3).
  const std::array<Vec3, 4> regular = {Vec3(1, 1, 1), Vec3(1, -1, -1), Vec3(-1, 1, -1),
                                       Vec3(-1, -1, 1)};
  std::array<Vec3, 4> positive = regular;
  if (orient3d(positive[0], positive[1], positive[2], positive[3]) < 0)
    std::swap(positive[2], positive[3]);
  set_points(*cell, positive);
  const double expected = std::acos(1.0 / 3.0) * 180.0 / kPi;
  EXPECT_NEAR(tet_metrics(positive).min_dihedral, expected, 1e-12);
  EXPECT_NEAR(vtkMeshQuality::TetMinAngle(cell), expected, 1e-12);
  // VTK 9.1's TetMinAngle is the minimum over four of the six edges only (01, 03, 12, 23: the
  // dihedral angles at edges 02 and 13 are left out), so it departs exactly when the smallest
  // angle sits at edge 02 or 13.
  int departs = 0;
  for (const auto& p : random_tets(rng)) {
    set_points(*cell, p);
    double reference = 180.0;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) reference = std::min(reference, dihedral(p, i, j));
    const double ours = tet_metrics(p).min_dihedral;
    ASSERT_TRUE(close(ours, reference, 1e-10)) << ours << " " << reference;
    const double four = std::min({dihedral(p, 0, 1), dihedral(p, 0, 3), dihedral(p, 1, 2),
                                  dihedral(p, 2, 3)});
    const double vtk = vtkMeshQuality::TetMinAngle(cell);
    ASSERT_TRUE(close(vtk, four, 1e-10)) << vtk << " " << four;
    if (!close(vtk, reference, 1e-10)) ++departs;
  }
  // With random tets the smallest angle is at one of the two left-out edges about a third of
  // the time.
  EXPECT_GT(departs, kSamples / 5);
  EXPECT_LT(departs, kSamples / 2);
}

struct HexCompared {
  std::string name;
  std::function<double(const HexMetrics&)> ours;
  double (*vtk)(vtkCell*);
};

const std::vector<HexCompared>& hex_agreeing() {
  static const std::vector<HexCompared> metrics = {
      {"jacobian", [](const HexMetrics& m) { return m.jacobian; }, vtkMeshQuality::HexJacobian},
      {"scaled_jacobian", [](const HexMetrics& m) { return m.scaled_jacobian; },
       vtkMeshQuality::HexScaledJacobian},
      {"condition", [](const HexMetrics& m) { return m.condition; },
       vtkMeshQuality::HexCondition},
      {"oddy", [](const HexMetrics& m) { return m.oddy; }, vtkMeshQuality::HexOddy},
      {"shape", [](const HexMetrics& m) { return m.shape; }, vtkMeshQuality::HexShape},
      {"skew", [](const HexMetrics& m) { return m.skew; }, vtkMeshQuality::HexSkew},
  };
  return metrics;
}

TEST(QualityVtkCompare, HexMetricsAgreeWithVtkMeshQuality) {
  std::mt19937_64 rng(9);
  vtkNew<vtkHexahedron> cell;
  for (const auto& p : random_hexes(rng, 0.2)) {
    set_points(*cell, p);
    const HexMetrics m = hex_metrics(p);
    for (const HexCompared& c : hex_agreeing()) {
      const double vtk = c.vtk(cell);
      // Oddy is 0 on the cube: compare it absolutely near 0.
      const bool ok = c.name == "oddy" ? std::fabs(c.ours(m) - vtk) <= 1e-12 * std::max(1.0, vtk)
                                       : close(c.ours(m), vtk);
      ASSERT_TRUE(ok) << c.name << ": ours " << c.ours(m) << ", VTK " << vtk;
    }
  }
}

// The 12 hex edges in VTK order.
constexpr std::array<std::array<int, 2>, 12> kHexEdges = {{{0, 1},
                                                           {1, 2},
                                                           {2, 3},
                                                           {3, 0},
                                                           {4, 5},
                                                           {5, 6},
                                                           {6, 7},
                                                           {7, 4},
                                                           {0, 4},
                                                           {1, 5},
                                                           {2, 6},
                                                           {3, 7}}};

TEST(QualityVtkCompare, HexVolumeAndEdgeRatioWhereVtk91Departs) {
  std::mt19937_64 rng(10);
  vtkNew<vtkHexahedron> cell;
  int volume_departs = 0, edge_ratio_departs = 0;
  for (const auto& p : random_hexes(rng, 0.2)) {
    set_points(*cell, p);
    const HexMetrics m = hex_metrics(p);
    // Volume: VTK 9.1 returns det X / 64 (X the principal axes); ours is the trilinear volume.
    const Vec3 x1 = (p[1] - p[0]) + (p[2] - p[3]) + (p[5] - p[4]) + (p[6] - p[7]);
    const Vec3 x2 = (p[3] - p[0]) + (p[2] - p[1]) + (p[7] - p[4]) + (p[6] - p[5]);
    const Vec3 x3 = (p[4] - p[0]) + (p[5] - p[1]) + (p[6] - p[2]) + (p[7] - p[3]);
    const double centre = x1.dot(x2.cross(x3)) / 64.0;
    const double vtk_volume = vtkMeshQuality::HexVolume(cell);
    ASSERT_TRUE(close(vtk_volume, centre)) << vtk_volume << " " << centre;
    ASSERT_TRUE(close(m.volume, hex_volume(p)));
    if (!close(m.volume, vtk_volume, 1e-9)) ++volume_departs;
    // Edge ratio: ours the longest over the shortest of all 12 edges; VTK 9.1 takes the longest
    // of the first six only (01 12 23 30 45 56) over the shortest of all 12.
    double lo = 1e300, hi = 0, hi6 = 0;
    for (std::size_t e = 0; e < kHexEdges.size(); ++e) {
      const double l = (p[kHexEdges[e][1]] - p[kHexEdges[e][0]]).norm();
      lo = std::min(lo, l);
      hi = std::max(hi, l);
      if (e < 6) hi6 = std::max(hi6, l);
    }
    ASSERT_TRUE(close(m.edge_ratio, hi / lo));
    const double vtk_edge_ratio = vtkMeshQuality::HexEdgeRatio(cell);
    ASSERT_TRUE(close(vtk_edge_ratio, hi6 / lo)) << vtk_edge_ratio << " " << hi6 / lo;
    if (!close(m.edge_ratio, vtk_edge_ratio, 1e-9)) ++edge_ratio_departs;
  }
  EXPECT_GT(volume_departs, kSamples * 9 / 10);
  EXPECT_GT(edge_ratio_departs, kSamples / 10);  // whenever the longest edge is a vertical one
  // On parallelepipeds (affine images of the cube) det X / 64 is the volume: both agree.
  const std::array<Vec3, 8> cube = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0),
                                    Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(1, 1, 1), Vec3(0, 1, 1)};
  for (int t = 0; t < 20; ++t) {
    const Affine a = random_affine(rng);
    std::array<Vec3, 8> p;
    for (int i = 0; i < 8; ++i) p[i] = a(cube[i]);
    set_points(*cell, p);
    EXPECT_TRUE(close(hex_metrics(p).volume, vtkMeshQuality::HexVolume(cell)));
  }
}

}  // namespace
}  // namespace octomesh
