// Implicit shapes: exact values at hand-picked points, gradients against finite differences,
// closed-form volumes against fine voxel counts, CSG signs, parse_implicit, grid_for, sampling.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "common/errors.h"
#include "volumes/implicit.h"

namespace octomesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Exact in double up to rounding of a few operations.
constexpr double kExact = 1e-12;

TEST(VolumesImplicit, SphereValues) {
  const auto s = make_sphere(Vec3(1, 2, 3), 5.0);
  EXPECT_NEAR(s->value(Vec3(1, 2, 3)), 5.0, kExact);
  EXPECT_NEAR(s->value(Vec3(4, 6, 3)), 0.0, kExact);    // |(3,4,0)| = 5
  EXPECT_NEAR(s->value(Vec3(7, 10, 3)), -5.0, kExact);  // |(6,8,0)| = 10
  EXPECT_NEAR(s->exact_volume(), 4.0 / 3.0 * kPi * 125.0, kExact);
  const auto [lo, hi] = s->bounds();
  EXPECT_EQ(lo, Vec3(-4, -3, -2));
  EXPECT_EQ(hi, Vec3(6, 7, 8));
}

TEST(VolumesImplicit, BoxIsExactSignedDistance) {
  const auto b = make_box(Vec3::Zero(), Vec3(10, 10, 10));
  EXPECT_NEAR(b->value(Vec3(1, 2, 3)), 7.0, kExact);  // nearest face z = 10
  EXPECT_NEAR(b->value(Vec3(0, 0, 0)), 10.0, kExact);
  EXPECT_NEAR(b->value(Vec3(12, 0, 0)), -2.0, kExact);     // face region
  EXPECT_NEAR(b->value(Vec3(13, 0, -14)), -5.0, kExact);   // edge region: |(3, 4)|
  EXPECT_NEAR(b->value(Vec3(-12, 12, 11)), -3.0, kExact);  // corner region: |(2, 2, 1)|
  EXPECT_NEAR(b->value(Vec3(10, 3, 10)), 0.0, kExact);     // on an edge
  EXPECT_EQ(b->gradient(Vec3(1, 2, 3)), Vec3(0, 0, -1));
  EXPECT_EQ(b->gradient(Vec3(12, 0, 0)), Vec3(-1, 0, 0));
  EXPECT_NEAR((b->gradient(Vec3(13, 0, -14)) - Vec3(-0.6, 0, 0.8)).norm(), 0.0, kExact);
  const auto b2 = make_box(Vec3(1, 1, 1), Vec3(1, 2, 3));
  EXPECT_NEAR(b2->exact_volume(), 48.0, kExact);
}

TEST(VolumesImplicit, CylinderIsExactSignedDistance) {
  const auto c = make_cylinder(Vec3::Zero(), 5.0, 10.0);
  EXPECT_NEAR(c->value(Vec3(0, 0, 0)), 5.0, kExact);
  EXPECT_NEAR(c->value(Vec3(3, 0, 9)), 1.0, kExact);        // cap nearer than the side
  EXPECT_NEAR(c->value(Vec3(0, 7, 0)), -2.0, kExact);       // side region
  EXPECT_NEAR(c->value(Vec3(0, 0, -13)), -3.0, kExact);     // cap region
  EXPECT_NEAR(c->value(Vec3(6.4, 4.8, 14)), -5.0, kExact);  // rim region: rho 8 -> |(3, 4)|
  EXPECT_NEAR(c->exact_volume(), 2.0 * kPi * 25.0 * 10.0, kExact);
  EXPECT_EQ(c->gradient(Vec3(3, 0, 9)), Vec3(0, 0, -1));
}

TEST(VolumesImplicit, TorusAndShellValues) {
  const auto t = make_torus(Vec3::Zero(), 20.0, 8.0);
  EXPECT_NEAR(t->value(Vec3(20, 0, 0)), 8.0, kExact);
  EXPECT_NEAR(t->value(Vec3(0, 0, 0)), -12.0, kExact);
  EXPECT_NEAR(t->value(Vec3(0, -23, 4)), 3.0, kExact);
  EXPECT_NEAR(t->exact_volume(), 2.0 * kPi * kPi * 20.0 * 64.0, 1e-9);
  // On the z axis: f = 8 - sqrt(400 + z^2), d/dz = -z / sqrt(400 + z^2).
  EXPECT_NEAR((t->gradient(Vec3(0, 0, 15)) - Vec3(0, 0, -15.0 / 25.0)).norm(), 0.0, kExact);
  EXPECT_EQ(t->gradient(Vec3(20, 0, 0)), Vec3::Zero());  // the core circle
  const auto s = make_shell(Vec3::Zero(), 10.0, 20.0);
  EXPECT_NEAR(s->value(Vec3(15, 0, 0)), 5.0, kExact);
  EXPECT_NEAR(s->value(Vec3(0, 0, 0)), -10.0, kExact);
  EXPECT_NEAR(s->value(Vec3(0, 25, 0)), -5.0, kExact);
  EXPECT_NEAR(s->value(Vec3(0, 0, 12)), 2.0, kExact);
  EXPECT_NEAR(s->exact_volume(), 4.0 / 3.0 * kPi * 7000.0, 1e-9);
}

TEST(VolumesImplicit, GyroidValues) {
  const double period = 16.0, k = 2.0 * kPi / period;
  const auto g = make_gyroid(Vec3::Zero(), Vec3(24, 24, 24), period, 0.0);
  EXPECT_NEAR(g->value(Vec3::Zero()), 0.0, kExact);
  // X = pi/2, Y = Z = 0: sin X cos Y = 1, the other terms vanish; f = 1 / k mm.
  EXPECT_NEAR(g->value(Vec3(period / 4, 0, 0)), 1.0 / k, kExact);
  // Outside the clip box the box distance wins.
  EXPECT_NEAR(g->value(Vec3(30, 0, 0)), -6.0, kExact);
  EXPECT_NEAR(g->exact_volume(), 4.0 * 24 * 24 * 24, kExact);
  EXPECT_LT(make_gyroid(Vec3::Zero(), Vec3(24, 24, 24), period, 0.3)->exact_volume(), 0.0);
}

TEST(VolumesImplicit, DoubleTorusSigns) {
  const auto d = make_double_torus(Vec3::Zero(), 12.0, 5.0);
  EXPECT_GT(d->value(Vec3(0, 0, 0)), 0.0);             // the fused middle
  EXPECT_LT(d->value(Vec3(12, 0, 0)), 0.0);            // hole of the right torus
  EXPECT_LT(d->value(Vec3(-12, 0, 0)), 0.0);           // hole of the left torus
  EXPECT_NEAR(d->value(Vec3(24, 0, 0)), 5.0, kExact);  // tube centre of the right torus
  EXPECT_LT(d->value(Vec3(0, 0, 6)), 0.0);
  const auto [lo, hi] = d->bounds();
  EXPECT_NEAR((lo - Vec3(-29, -17, -5)).norm(), 0.0, kExact);
  EXPECT_NEAR((hi - Vec3(29, 17, 5)).norm(), 0.0, kExact);
}

TEST(VolumesImplicit, CsgSigns) {
  const auto a = make_sphere(Vec3(-5, 0, 0), 10.0);
  const auto b = make_sphere(Vec3(5, 0, 0), 10.0);
  const auto u = make_union(a, b), i = make_intersection(a, b), d = make_difference(a, b);
  const Vec3 only_a(-12, 0, 0), both(0, 0, 0), only_b(12, 0, 0), none(0, 20, 0);
  EXPECT_GT(u->value(only_a), 0.0);
  EXPECT_GT(u->value(only_b), 0.0);
  EXPECT_GT(u->value(both), 0.0);
  EXPECT_LT(u->value(none), 0.0);
  EXPECT_LT(i->value(only_a), 0.0);
  EXPECT_LT(i->value(only_b), 0.0);
  EXPECT_GT(i->value(both), 0.0);
  EXPECT_GT(d->value(only_a), 0.0);
  EXPECT_LT(d->value(both), 0.0);
  EXPECT_LT(d->value(only_b), 0.0);
  EXPECT_LT(d->value(none), 0.0);
  EXPECT_NEAR(i->value(both), 5.0, kExact);  // min(10 - 5, 10 - 5)
  EXPECT_NEAR(d->value(both), -5.0, kExact);
  EXPECT_NEAR(d->value(Vec3(-12, 0, 0)), 3.0, kExact);  // min(10 - 7, 17 - 10)
  // Gradients follow the active operand.
  EXPECT_NEAR((d->gradient(Vec3(-12, 0, 0)) - Vec3(1, 0, 0)).norm(), 0.0, kExact);
  EXPECT_NEAR((d->gradient(Vec3(-1, 0, 0)) - Vec3(-1, 0, 0)).norm(), 0.0, kExact);
  const auto bu = u->bounds(), bi = i->bounds();
  EXPECT_EQ(bu.first, Vec3(-15, -10, -10));
  EXPECT_EQ(bu.second, Vec3(15, 10, 10));
  EXPECT_EQ(bi.first, Vec3(-5, -10, -10));
  EXPECT_EQ(bi.second, Vec3(5, 10, 10));
  EXPECT_LT(u->exact_volume(), 0.0);
}

// Finite differences of the value at steps 1e-4 and 1e-5 mm; where they disagree the point is
// within reach of a kink (box edges, CSG creases) and is skipped. At least 95 % must be checked.
void check_gradient_against_differences(const ImplicitFunction& f, bool unit_gradient) {
  std::mt19937 rng(12345);
  const auto [lo, hi] = f.bounds();
  std::uniform_real_distribution<double> unit(-0.2, 1.2);
  int checked = 0;
  const int n = 2000;
  for (int s = 0; s < n; ++s) {
    Vec3 x;
    for (int a = 0; a < 3; ++a) x[a] = lo[a] + unit(rng) * (hi[a] - lo[a]);
    Vec3 fd[2];
    const double steps[2] = {1e-4, 1e-5};
    for (int t = 0; t < 2; ++t) {
      for (int a = 0; a < 3; ++a) {
        Vec3 p = x, m = x;
        p[a] += steps[t];
        m[a] -= steps[t];
        fd[t][a] = (f.value(p) - f.value(m)) / (2 * steps[t]);
      }
    }
    if ((fd[0] - fd[1]).norm() > 1e-6) continue;
    ++checked;
    const Vec3 g = f.gradient(x);
    ASSERT_NEAR((g - fd[1]).norm(), 0.0, 1e-6) << "at " << x.transpose();
    if (unit_gradient) {
      ASSERT_NEAR(g.norm(), 1.0, 1e-12) << "at " << x.transpose();
    }
  }
  EXPECT_GE(checked, n * 95 / 100);
}

TEST(VolumesImplicit, GradientsMatchFiniteDifferences) {
  check_gradient_against_differences(*make_sphere(Vec3(1, 2, 3), 10.0), true);
  check_gradient_against_differences(*make_box(Vec3(1, -2, 0.5), Vec3(5, 7, 9)), true);
  check_gradient_against_differences(*make_cylinder(Vec3(0, 1, 0), 6.0, 9.0), true);
  check_gradient_against_differences(*make_torus(Vec3(0, 0, 2), 20.0, 8.0), true);
  check_gradient_against_differences(*make_shell(Vec3::Zero(), 10.0, 20.0), true);
  check_gradient_against_differences(*make_gyroid(Vec3::Zero(), Vec3(20, 20, 20), 16, 0.2), false);
  check_gradient_against_differences(*make_double_torus(Vec3::Zero(), 12, 5), true);
  check_gradient_against_differences(*parse_implicit("csg"), true);
}

// Cell-centred samples at spacing h over the bounds plus one voxel: the count of f >= 0 times
// h^3. With h = 0.25 mm on shapes of radius 8-24 mm the midpoint count is within 0.1 %
// (measured: torus 7e-4, cylinder 9e-5, sphere 5e-5; the box faces fall on cell faces and the
// gyroid is odd about the centre, so those two come out exact).
double voxel_volume(const ImplicitFunction& f, double h) {
  const auto [lo, hi] = f.bounds();
  GridGeometry g;
  g.spacing = Vec3::Constant(h);
  for (int a = 0; a < 3; ++a) {
    const auto cells = static_cast<std::int64_t>(std::ceil((hi[a] - lo[a]) / h)) + 2;
    g.dims[static_cast<size_t>(a)] = cells;
    g.origin[a] = lo[a] - h + 0.5 * h;
  }
  const Volume v = sample_implicit(f, g);
  std::int64_t inside = 0;
  for (float s : v.values) inside += s >= 0.0f ? 1 : 0;
  return static_cast<double>(inside) * h * h * h;
}

TEST(VolumesImplicit, ExactVolumesMatchVoxelCounts) {
  for (const char* spec : {"sphere", "torus", "box", "cylinder", "shell", "gyroid"}) {
    const auto f = parse_implicit(spec);
    const double exact = f->exact_volume();
    ASSERT_GT(exact, 0.0) << spec;
    const double counted = voxel_volume(*f, 0.25);
    EXPECT_NEAR(counted / exact, 1.0, 1e-3)
        << spec << ": exact " << exact << ", voxels " << counted;
  }
}

TEST(VolumesImplicit, ParseDefaultsFitThe64mmBox) {
  for (const auto& name : implicit_names()) {
    const auto f = parse_implicit(name);
    const auto [lo, hi] = f->bounds();
    EXPECT_GE(lo.minCoeff(), -32.0) << name;
    EXPECT_LE(hi.maxCoeff(), 32.0) << name;
  }
  // The centre is inside the solid shapes and in the hole of the torus and the shell.
  for (const char* name : {"sphere", "box", "cylinder", "double-torus"})
    EXPECT_GT(parse_implicit(name)->value(Vec3::Zero()), 0.0) << name;
  for (const char* name : {"torus", "shell", "csg"})
    EXPECT_LT(parse_implicit(name)->value(Vec3::Zero()), 0.0) << name;
  EXPECT_EQ(implicit_names().size(), 8u);
  EXPECT_NEAR(parse_implicit("sphere")->value(Vec3::Zero()), 24.0, kExact);
  EXPECT_NEAR(parse_implicit("torus")->exact_volume(), 2 * kPi * kPi * 20 * 64, 1e-9);
  EXPECT_NEAR(parse_implicit("sphere:r=20,cx=5")->value(Vec3(5, 0, 0)), 20.0, kExact);
  EXPECT_NEAR(parse_implicit("torus:R=20,r=8")->value(Vec3(20, 0, 0)), 8.0, kExact);
  EXPECT_NEAR(parse_implicit("box:hx=10,hy=10,hz=10")->exact_volume(), 8000.0, kExact);
  EXPECT_NEAR(parse_implicit("shell:ri=10,ro=20")->value(Vec3(15, 0, 0)), 5.0, kExact);
  EXPECT_NEAR(parse_implicit("cylinder:r=3,hz=4")->exact_volume(), 2 * kPi * 9 * 4, 1e-12);
}

std::string error_of(const std::string& spec) {
  try {
    parse_implicit(spec);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(VolumesImplicit, ParseErrors) {
  EXPECT_EQ(error_of("sphre"),
            "implicit 'sphre': unknown shape 'sphre'; known shapes: sphere, torus, box, cylinder, "
            "gyroid, shell, double-torus, csg");
  EXPECT_EQ(error_of("sphere:radius=3"),
            "implicit 'sphere:radius=3': 'radius=3' is not a parameter of sphere; accepted (with "
            "defaults): cx=0, cy=0, cz=0, r=24");
  EXPECT_EQ(error_of("sphere:r=abc"),
            "implicit 'sphere:r=abc': parameter r = 'abc' is not a finite number");
  EXPECT_EQ(error_of("sphere:r=3mm"),
            "implicit 'sphere:r=3mm': parameter r = '3mm' is not a finite number");
  EXPECT_EQ(error_of("sphere:r=-1"),
            "sphere: r = -1 is not accepted; it must be a positive number");
  EXPECT_EQ(error_of("torus:R=5,r=8"), "torus: r = 8 must be smaller than R = 5 (a ring torus)");
  EXPECT_EQ(error_of("shell:ri=20,ro=10"), "shell: ri = 20 must be smaller than ro = 10");
}

TEST(VolumesImplicit, GridForCoversTheBounds) {
  const auto t = make_torus(Vec3(1, 2, 3), 20.0, 8.0);  // bounds 56 x 56 x 16 mm
  const GridGeometry g = grid_for(*t, 117, 2);          // 112 cells over 56 mm: h = 0.5
  EXPECT_EQ(g.dims, (Index3{117, 117, 37}));            // 16 mm = 32 cells, + 1 + 4
  EXPECT_NEAR((g.spacing - Vec3::Constant(0.5)).norm(), 0.0, kExact);
  const auto [lo, hi] = t->bounds();
  EXPECT_NEAR((g.to_physical(Vec3(2, 2, 2)) - lo).norm(), 0.0, 1e-12);
  EXPECT_NEAR((g.to_physical(Vec3(114, 114, 34)) - hi).norm(), 0.0, 1e-12);
  EXPECT_THROW(grid_for(*t, 5, 2), InputError);
  EXPECT_THROW(grid_for(*t, 64, -1), InputError);
}

TEST(VolumesImplicit, SampleImplicitMatchesPointwiseValues) {
  const auto f = parse_implicit("csg");
  GridGeometry g = grid_for(*f, 41, 1);
  const Volume v = sample_implicit(*f, g);
  ASSERT_EQ(v.values.size(), static_cast<size_t>(g.sample_count()));
  EXPECT_EQ(v.pixel_type, "implicit");
  std::int64_t mismatches = 0;
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i) {
        const float want =
            static_cast<float>(f->value(g.to_physical(Vec3(double(i), double(j), double(k)))));
        mismatches += v.at(i, j, k) != want ? 1 : 0;
      }
  EXPECT_EQ(mismatches, 0);
}

}  // namespace
}  // namespace octomesh
