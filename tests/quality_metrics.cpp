// Verdict metrics against values worked out by hand from the Verdict definitions (SAND2007-1751)
// on elements whose geometry makes them exact: the regular and the right-corner tetrahedron, the
// equilateral and right isosceles triangle, square / rectangle / rhombus quads, the unit cube,
// box and sheared hexahedra; and the per-mesh statistics with their fixed bins.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "common/errors.h"
#include "quality/metrics.h"

namespace octomesh {
namespace {

constexpr double kTight = 1e-12;
const double kRegularDihedral = std::acos(1.0 / 3.0) * 180.0 / 3.14159265358979323846;

std::array<Vec3, 8> box_hex(double sx, double sy, double sz, double shear_x = 0.0) {
  std::array<Vec3, 8> p;
  const double dx[8] = {0, 1, 1, 0, 0, 1, 1, 0}, dy[8] = {0, 0, 1, 1, 0, 0, 1, 1};
  for (int c = 0; c < 8; ++c) {
    const bool top = c >= 4;
    p[c] = Vec3(dx[c] * sx + (top ? shear_x : 0.0), dy[c] * sy, top ? sz : 0.0);
  }
  return p;
}

TEST(QualityMetrics, RegularTetIsPerfect) {
  // Alternate cube corners: edge 2 sqrt(2), volume 8/3.
  const std::array<Vec3, 4> p = {Vec3(1, 1, 1), Vec3(-1, 1, -1), Vec3(1, -1, -1), Vec3(-1, -1, 1)};
  const TetMetrics m = tet_metrics(p);
  EXPECT_NEAR(m.volume, 8.0 / 3.0, kTight);
  EXPECT_NEAR(m.scaled_jacobian, 1.0, kTight);
  EXPECT_NEAR(m.aspect_ratio, 1.0, kTight);
  EXPECT_NEAR(m.radius_ratio, 1.0, kTight);
  EXPECT_NEAR(m.edge_ratio, 1.0, kTight);
  EXPECT_NEAR(m.condition, 1.0, kTight);
  EXPECT_NEAR(m.mean_ratio, 1.0, kTight);
  EXPECT_NEAR(m.min_dihedral, kRegularDihedral, 1e-10);
  EXPECT_NEAR(m.max_dihedral, kRegularDihedral, 1e-10);
  EXPECT_NEAR(kRegularDihedral, 70.5288, 1e-4);
}

TEST(QualityMetrics, RightCornerTetHandValues) {
  const std::array<Vec3, 4> p = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  const TetMetrics m = tet_metrics(p);
  const double s3 = std::sqrt(3.0);
  EXPECT_NEAR(m.volume, 1.0 / 6.0, kTight);
  EXPECT_NEAR(m.edge_ratio, std::sqrt(2.0), kTight);
  // det 1; largest corner product of edge lengths 1 * sqrt2 * sqrt2 = 2.
  EXPECT_NEAR(m.scaled_jacobian, std::sqrt(2.0) / 2.0, kTight);
  // Lmax sqrt2, total area (3 + sqrt3) / 2, inradius = 3V / area = 1 / (3 + sqrt3).
  EXPECT_NEAR(m.aspect_ratio, (3.0 + s3) / (2.0 * s3), kTight);
  // Circumradius sqrt3 / 2: R / (3 r) = (1 + sqrt3) / 2.
  EXPECT_NEAR(m.radius_ratio, (1.0 + s3) / 2.0, kTight);
  // A = I, so the condition is |W|_F |W^-1|_F / 3 = sqrt(3 * 4.5) / 3.
  EXPECT_NEAR(m.condition, std::sqrt(1.5), kTight);
  EXPECT_NEAR(m.mean_ratio, 12.0 * std::pow(0.5, 2.0 / 3.0) / 9.0, kTight);
  EXPECT_NEAR(m.min_dihedral, std::acos(1.0 / s3) * 180.0 / M_PI, 1e-10);  // 54.7356
  EXPECT_NEAR(m.max_dihedral, 90.0, 1e-10);
}

// The dihedral angle at edge (i, j) is the angle between the other two vertices projected onto
// the plane normal to the edge: an independent definition, checked on random tets of both signs.
TEST(QualityMetrics, DihedralAnglesMatchEdgeProjectionDefinition) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  for (int trial = 0; trial < 500; ++trial) {
    std::array<Vec3, 4> p = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    for (Vec3& q : p) q += Vec3(u(rng), u(rng), u(rng));
    double lo = 180.0, hi = 0.0;
    for (int i = 0; i < 4; ++i) {
      for (int j = i + 1; j < 4; ++j) {
        int k = -1, l = -1;
        for (int x = 0; x < 4; ++x) {
          if (x == i || x == j) continue;
          (k < 0 ? k : l) = x;
        }
        const Vec3 e = (p[j] - p[i]).normalized();
        Vec3 a = p[k] - p[i], b = p[l] - p[i];
        a -= a.dot(e) * e;
        b -= b.dot(e) * e;
        const double angle = std::acos(a.dot(b) / (a.norm() * b.norm())) * 180.0 / M_PI;
        lo = std::min(lo, angle);
        hi = std::max(hi, angle);
      }
    }
    const TetMetrics m = tet_metrics(p);
    EXPECT_NEAR(m.min_dihedral, lo, 1e-9);
    EXPECT_NEAR(m.max_dihedral, hi, 1e-9);
  }
}

TEST(QualityMetrics, InvertedAndFlatTets) {
  const std::array<Vec3, 4> inv = {Vec3(0, 0, 0), Vec3(0, 1, 0), Vec3(1, 0, 0), Vec3(0, 0, 1)};
  const TetMetrics m = tet_metrics(inv);
  EXPECT_NEAR(m.volume, -1.0 / 6.0, kTight);
  EXPECT_NEAR(m.scaled_jacobian, -std::sqrt(2.0) / 2.0, kTight);
  EXPECT_EQ(m.condition, kMetricMax);
  EXPECT_LT(m.mean_ratio, 0.0);
  const std::array<Vec3, 4> flat = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)};
  const TetMetrics f = tet_metrics(flat);
  EXPECT_EQ(f.aspect_ratio, kMetricMax);
  EXPECT_EQ(f.radius_ratio, kMetricMax);
  EXPECT_EQ(f.scaled_jacobian, 0.0);
  EXPECT_NEAR(f.min_dihedral, 0.0, 1e-12);
}

TEST(QualityMetrics, EquilateralAndRightIsoscelesTriangles) {
  const TriangleMetrics e =
      triangle_metrics(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, std::sqrt(3.0) / 2.0, 0));
  EXPECT_NEAR(e.area, std::sqrt(3.0) / 4.0, kTight);
  EXPECT_NEAR(e.aspect_ratio, 1.0, kTight);
  EXPECT_NEAR(e.radius_ratio, 1.0, kTight);
  EXPECT_NEAR(e.edge_ratio, 1.0, kTight);
  EXPECT_NEAR(e.scaled_jacobian, 1.0, kTight);
  EXPECT_NEAR(e.condition, 1.0, kTight);
  EXPECT_NEAR(e.min_angle, 60.0, 1e-10);
  EXPECT_NEAR(e.max_angle, 60.0, 1e-10);

  const TriangleMetrics r = triangle_metrics(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0));
  const double s2 = std::sqrt(2.0), s3 = std::sqrt(3.0);
  EXPECT_NEAR(r.area, 0.5, kTight);
  EXPECT_NEAR(r.aspect_ratio, (1.0 + s2) / s3, kTight);   // Lmax P / (4 sqrt3 A)
  EXPECT_NEAR(r.radius_ratio, (1.0 + s2) / 2.0, kTight);  // R / (2 r)
  EXPECT_NEAR(r.edge_ratio, s2, kTight);
  EXPECT_NEAR(r.scaled_jacobian, std::sqrt(2.0 / 3.0), kTight);  // sin 45 * 2 / sqrt3
  EXPECT_NEAR(r.condition, 2.0 / s3, kTight);                    // (1 + 1 + 2) / (4 sqrt3 / 2)
  EXPECT_NEAR(r.min_angle, 45.0, 1e-10);
  EXPECT_NEAR(r.max_angle, 90.0, 1e-10);

  const TriangleMetrics d = triangle_metrics(Vec3(0, 0, 0), Vec3(1, 1, 1), Vec3(2, 2, 2));
  EXPECT_EQ(d.area, 0.0);
  EXPECT_EQ(d.aspect_ratio, kMetricMax);
  EXPECT_EQ(d.condition, kMetricMax);
  EXPECT_NEAR(d.max_angle, 180.0, 1e-10);
}

TEST(QualityMetrics, QuadsByHand) {
  const QuadMetrics sq = quad_metrics({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)});
  EXPECT_NEAR(sq.area, 1.0, kTight);
  EXPECT_NEAR(sq.aspect_ratio, 1.0, kTight);
  EXPECT_NEAR(sq.edge_ratio, 1.0, kTight);
  EXPECT_NEAR(sq.scaled_jacobian, 1.0, kTight);
  EXPECT_NEAR(sq.condition, 1.0, kTight);
  EXPECT_NEAR(sq.min_angle, 90.0, 1e-10);
  EXPECT_NEAR(sq.max_angle, 90.0, 1e-10);

  const QuadMetrics rect =
      quad_metrics({Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(2, 1, 0), Vec3(0, 1, 0)});
  EXPECT_NEAR(rect.area, 2.0, kTight);
  EXPECT_NEAR(rect.aspect_ratio, 1.5, kTight);  // 2 * 6 / (4 * 2)
  EXPECT_NEAR(rect.edge_ratio, 2.0, kTight);
  EXPECT_NEAR(rect.scaled_jacobian, 1.0, kTight);
  EXPECT_NEAR(rect.condition, 1.25, kTight);  // (4 + 1) / (2 * 2)

  const double h = std::sqrt(3.0) / 2.0;
  const QuadMetrics rh =
      quad_metrics({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1.5, h, 0), Vec3(0.5, h, 0)});
  EXPECT_NEAR(rh.area, h, kTight);
  EXPECT_NEAR(rh.scaled_jacobian, h, kTight);  // sin 60
  EXPECT_NEAR(rh.condition, 1.0 / h, kTight);  // (1 + 1) / (2 sin 60)
  EXPECT_NEAR(rh.aspect_ratio, 1.0 / h, kTight);
  EXPECT_NEAR(rh.min_angle, 60.0, 1e-10);
  EXPECT_NEAR(rh.max_angle, 120.0, 1e-10);

  // A dart: the corner at (1, 0.5) is reflex (360 - 126.87 degrees) and has negative area.
  const QuadMetrics dart =
      quad_metrics({Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(1, 0.5, 0), Vec3(0, 2, 0)});
  EXPECT_LT(dart.scaled_jacobian, 0.0);
  EXPECT_EQ(dart.condition, kMetricMax);
  const Vec3 u(1, -0.5, 0), v(-1, 1.5, 0);  // edges from the reflex corner
  const double interior = std::acos(u.dot(v) / (u.norm() * v.norm())) * 180.0 / M_PI;
  EXPECT_NEAR(dart.max_angle, 360.0 - interior, 1e-10);
}

TEST(QualityMetrics, UnitCubeHex) {
  const HexMetrics m = hex_metrics(box_hex(1, 1, 1));
  EXPECT_NEAR(m.volume, 1.0, kTight);
  EXPECT_NEAR(m.jacobian, 1.0, kTight);
  EXPECT_NEAR(m.scaled_jacobian, 1.0, kTight);
  EXPECT_NEAR(m.condition, 1.0, kTight);
  EXPECT_NEAR(m.oddy, 0.0, kTight);
  EXPECT_NEAR(m.edge_ratio, 1.0, kTight);
  EXPECT_NEAR(m.shape, 1.0, kTight);
  EXPECT_NEAR(m.skew, 0.0, kTight);
}

TEST(QualityMetrics, BoxHexHandValues) {
  // A = diag(2, 1, 1) at every corner: |A|_F |A^-1|_F / 3 = sqrt6 * 1.5 / 3;
  // Oddy = (|A^T A|^2 - |A|^4 / 3) / det^(4/3) = (18 - 12) / 2^(4/3); shape = 3 * 2^(2/3) / 6.
  const HexMetrics m = hex_metrics(box_hex(2, 1, 1));
  EXPECT_NEAR(m.volume, 2.0, kTight);
  EXPECT_NEAR(m.jacobian, 2.0, kTight);
  EXPECT_NEAR(m.scaled_jacobian, 1.0, kTight);
  EXPECT_NEAR(m.condition, std::sqrt(6.0) / 2.0, kTight);
  EXPECT_NEAR(m.oddy, 6.0 / std::pow(2.0, 4.0 / 3.0), kTight);
  EXPECT_NEAR(m.edge_ratio, 2.0, kTight);
  EXPECT_NEAR(m.shape, 0.5 * std::pow(2.0, 2.0 / 3.0), kTight);
  EXPECT_NEAR(m.skew, 0.0, kTight);
}

TEST(QualityMetrics, ShearedHexHandValues) {
  // Top face shifted by s = 1 along x: every corner matrix is A = [e1, e2, (1, 0, 1)] up to
  // sign-preserving reordering, and the centre axes are 4 times those columns.
  const HexMetrics m = hex_metrics(box_hex(1, 1, 1, 1.0));
  EXPECT_NEAR(m.volume, 1.0, kTight);
  EXPECT_NEAR(m.jacobian, 1.0, kTight);
  EXPECT_NEAR(m.scaled_jacobian, 1.0 / std::sqrt(2.0), kTight);
  EXPECT_NEAR(m.condition, 4.0 / 3.0, kTight);    // |A|_F^2 = |A^-1|_F^2 = 4
  EXPECT_NEAR(m.oddy, 8.0 - 16.0 / 3.0, kTight);  // |G|^2 = 8, |A|^4 = 16, det = 1
  EXPECT_NEAR(m.edge_ratio, std::sqrt(2.0), kTight);
  EXPECT_NEAR(m.shape, 0.75, kTight);                 // 3 / 4
  EXPECT_NEAR(m.skew, 1.0 / std::sqrt(2.0), kTight);  // |cos 45| between X1 and X3
}

TEST(QualityMetrics, HexVolumeIsTrilinearAndScaledJacobianIncludesCentre) {
  // Random-looking but valid hex: the volume equals the 2x2x2 Gauss quadrature of det J (exact
  // for the trilinear map, whose det J has degree 2 in each variable).
  std::array<Vec3, 8> p = box_hex(1, 1, 1);
  p[6] += Vec3(0.3, 0.2, 0.4);
  p[1] += Vec3(0.1, -0.1, 0.05);
  p[7] += Vec3(-0.2, 0.1, 0.15);
  double quad = 0.0;
  const double g = 1.0 / std::sqrt(3.0);
  for (double r : {-g, g}) {
    for (double s : {-g, g}) {
      for (double t : {-g, g}) {
        Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
        const double xi[8] = {-1, 1, 1, -1, -1, 1, 1, -1}, et[8] = {-1, -1, 1, 1, -1, -1, 1, 1},
                     ze[8] = {-1, -1, -1, -1, 1, 1, 1, 1};
        for (int c = 0; c < 8; ++c) {
          j.col(0) += p[c] * xi[c] * (1 + s * et[c]) * (1 + t * ze[c]) / 8.0;
          j.col(1) += p[c] * et[c] * (1 + r * xi[c]) * (1 + t * ze[c]) / 8.0;
          j.col(2) += p[c] * ze[c] * (1 + r * xi[c]) * (1 + s * et[c]) / 8.0;
        }
        quad += j.determinant();  // weights 1 in [-1, 1]^3
      }
    }
  }
  EXPECT_NEAR(hex_volume(p), quad, 1e-13);
  EXPECT_NEAR(hex_metrics(p).volume, quad, 1e-13);

  // Scaled Jacobian = min over the corner frames and the centre frame, each normalised.
  const HexMetrics m = hex_metrics(p);
  double expected = 1e30;
  const int corners[8][4] = {{0, 1, 3, 4}, {1, 2, 0, 5}, {2, 3, 1, 6}, {3, 0, 2, 7},
                             {4, 7, 5, 0}, {5, 4, 6, 1}, {6, 5, 7, 2}, {7, 6, 4, 3}};
  for (const auto& c : corners) {
    const Vec3 a = p[c[1]] - p[c[0]], b = p[c[2]] - p[c[0]], d = p[c[3]] - p[c[0]];
    expected = std::min(expected, a.dot(b.cross(d)) / (a.norm() * b.norm() * d.norm()));
  }
  const Vec3 x1 = p[1] + p[2] + p[5] + p[6] - p[0] - p[3] - p[4] - p[7];
  const Vec3 x2 = p[2] + p[3] + p[6] + p[7] - p[0] - p[1] - p[4] - p[5];
  const Vec3 x3 = p[4] + p[5] + p[6] + p[7] - p[0] - p[1] - p[2] - p[3];
  expected = std::min(expected, x1.dot(x2.cross(x3)) / (x1.norm() * x2.norm() * x3.norm()));
  EXPECT_NEAR(m.scaled_jacobian, expected, kTight);
  EXPECT_GT(m.scaled_jacobian, 0.0);
  EXPECT_LT(m.scaled_jacobian, 1.0);
}

TEST(QualityMetrics, ConcaveHexHasNegativeScaledJacobian) {
  std::array<Vec3, 8> p = box_hex(1, 1, 1);
  p[6] = Vec3(0.6, 0.6, 0.6);
  const HexMetrics m = hex_metrics(p);
  // Corner 6: columns (p5, p7, p2) - p6 = (0.4,-0.6,0.4), (-0.6,0.4,0.4), (0.4,0.4,-0.6):
  // det = -0.2, lengths sqrt(0.68) each.
  EXPECT_NEAR(m.scaled_jacobian, -0.2 / std::pow(0.68, 1.5), kTight);
  EXPECT_NEAR(m.jacobian, -0.2, kTight);
  EXPECT_EQ(m.condition, kMetricMax);
  EXPECT_EQ(m.shape, 0.0);
}

TEST(QualityMetrics, SummaryBinsAndMeshStatistics) {
  const MetricStats s = summarize_metric("x", {0.0, 0.5, 1.0, 2.0, -1.0}, 0.0, 1.0, 2);
  EXPECT_EQ(s.count, 5);
  EXPECT_DOUBLE_EQ(s.min, -1.0);
  EXPECT_DOUBLE_EQ(s.max, 2.0);
  EXPECT_DOUBLE_EQ(s.mean, 0.5);
  ASSERT_EQ(s.histogram.counts.size(), 2u);
  EXPECT_EQ(s.histogram.counts[0], 1);
  EXPECT_EQ(s.histogram.counts[1], 2);  // 0.5 and the closed upper end 1.0
  EXPECT_EQ(s.histogram.below, 1);
  EXPECT_EQ(s.histogram.above, 1);

  // One Kuhn cube: 6 congruent path tets (0, e_i, e_i + e_j, 1 1 1): volume 1/6, dihedral angles
  // 45, 60 and 90 degrees, so min 45 and max 90; and a 2 x 1 x 1 box hex.
  Mesh m;
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 2; ++i) m.points.emplace_back(i, j, k);
    }
  }
  auto id = [](int i, int j, int k) { return static_cast<std::int32_t>(k * 4 + j * 2 + i); };
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int q = 0; q < 6; ++q) {
    int c[3] = {0, 0, 0};
    std::int32_t t[4] = {id(0, 0, 0), 0, 0, 0};
    for (int s2 = 0; s2 < 3; ++s2) {
      ++c[perms[q][s2]];
      t[s2 + 1] = id(c[0], c[1], c[2]);
    }
    if (q == 1 || q == 2 || q == 5) std::swap(t[1], t[2]);
    m.tets.add({t[0], t[1], t[2], t[3]});
  }
  const auto hex = box_hex(2, 1, 1);
  for (const Vec3& p : hex) m.points.push_back(p + Vec3(5, 0, 0));
  m.hexes.add({8, 9, 10, 11, 12, 13, 14, 15});

  const MeshMetrics mm = compute_mesh_metrics(m);
  EXPECT_TRUE(mm.triangles.empty());
  EXPECT_TRUE(mm.quads.empty());
  ASSERT_EQ(mm.tets.size(), 9u);
  ASSERT_EQ(mm.hexes.size(), 8u);
  auto find = [](const std::vector<MetricStats>& v, const std::string& name) {
    for (const auto& s3 : v) {
      if (s3.name == name) return s3;
    }
    ADD_FAILURE() << "no metric " << name;
    return MetricStats{};
  };
  const MetricStats vol = find(mm.tets, "volume");
  EXPECT_EQ(vol.count, 6);
  EXPECT_NEAR(vol.min, 1.0 / 6.0, kTight);
  EXPECT_NEAR(vol.max, 1.0 / 6.0, kTight);
  const MetricStats dmin = find(mm.tets, "min_dihedral");
  EXPECT_NEAR(dmin.min, 45.0, 1e-10);
  EXPECT_NEAR(dmin.max, 45.0, 1e-10);
  ASSERT_EQ(dmin.histogram.counts.size(), 36u);
  EXPECT_EQ(dmin.histogram.counts[9], 6);  // [45, 50)
  const MetricStats dmax = find(mm.tets, "max_dihedral");
  EXPECT_NEAR(dmax.max, 90.0, 1e-10);
  const MetricStats hsj = find(mm.hexes, "scaled_jacobian");
  EXPECT_EQ(hsj.count, 1);
  EXPECT_NEAR(hsj.min, 1.0, kTight);
  EXPECT_EQ(hsj.histogram.counts.back(), 1);
  const MetricStats hcond = find(mm.hexes, "condition");
  EXPECT_NEAR(hcond.max, std::sqrt(6.0) / 2.0, kTight);

  m.tets.cells[0][0] = 99;
  EXPECT_THROW(compute_mesh_metrics(m), InputError);
}

}  // namespace
}  // namespace octomesh
