// trilinear / trilinear_gradient (volumes/volume.cpp) and the GridFields the octree reads, in
// index space against physical space through an oblique, anisotropic geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/errors.h"
#include "volumes/grid_field.h"
#include "volumes/implicit.h"
#include "volumes/volume.h"

namespace octomesh {
namespace {

// Rotation about (2, -1, 2) / 3 by 50 degrees.
Mat3 oblique() {
  const Vec3 a = Vec3(2, -1, 2) / 3.0;
  const double t = 50.0 * 3.14159265358979323846 / 180.0;
  Mat3 k;
  k << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return Mat3::Identity() + std::sin(t) * k + (1 - std::cos(t)) * k * k;
}

GridGeometry oblique_grid() {
  GridGeometry g;
  g.dims = {9, 7, 6};
  g.spacing = Vec3(0.75, 1.5, 2.25);
  g.origin = Vec3(-4, 3, 11);
  g.direction = oblique();
  return g;
}

// Samples of f(i, j, k) at the grid vertices (values exact in float for the f used here).
template <typename F>
Volume sampled(const GridGeometry& g, F f) {
  Volume v;
  v.geometry = g;
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i)
        v.values.push_back(static_cast<float>(f(double(i), double(j), double(k))));
  return v;
}

Vec3 random_index_point(std::mt19937& rng, const GridGeometry& g, double overshoot) {
  Vec3 p;
  for (int a = 0; a < 3; ++a) {
    std::uniform_real_distribution<double> u(-overshoot, double(g.dims[size_t(a)] - 1) + overshoot);
    p[a] = u(rng);
  }
  return p;
}

TEST(VolumesField, TrilinearIsExactOnLinearAndTrilinearFunctions) {
  const GridGeometry g = oblique_grid();
  const Volume lin =
      sampled(g, [](double i, double j, double k) { return 1 + 2 * i - 3 * j + 0.5 * k; });
  const Volume tri = sampled(g, [](double i, double j, double k) { return i * j * k - 2 * i * k; });
  std::mt19937 rng(11);
  for (int s = 0; s < 500; ++s) {
    const Vec3 p = random_index_point(rng, g, 0.0);
    EXPECT_NEAR(trilinear(lin, p), 1 + 2 * p.x() - 3 * p.y() + 0.5 * p.z(), 1e-12);
    EXPECT_NEAR((trilinear_gradient(lin, p) - Vec3(2, -3, 0.5)).norm(), 0.0, 1e-12);
    // i j k - 2 i k is trilinear in every cell, so the interpolant reproduces it.
    EXPECT_NEAR(trilinear(tri, p), p.x() * p.y() * p.z() - 2 * p.x() * p.z(), 1e-11);
    const Vec3 grad(p.y() * p.z() - 2 * p.z(), p.x() * p.z(), p.x() * p.y() - 2 * p.x());
    EXPECT_NEAR((trilinear_gradient(tri, p) - grad).norm(), 0.0, 1e-11);
  }
  // At the vertices the samples themselves.
  EXPECT_EQ(trilinear(tri, Vec3(8, 6, 5)), tri.at(8, 6, 5));
  EXPECT_EQ(trilinear(tri, Vec3(3, 0, 2)), tri.at(3, 0, 2));
}

TEST(VolumesField, TrilinearClampsAtTheBorder) {
  const GridGeometry g = oblique_grid();
  const Volume lin =
      sampled(g, [](double i, double j, double k) { return 1 + 2 * i - 3 * j + 0.5 * k; });
  const Vec3 hi(8, 6, 5);
  std::mt19937 rng(5);
  for (int s = 0; s < 200; ++s) {
    const Vec3 p = random_index_point(rng, g, 4.0);
    const Vec3 c = p.cwiseMax(Vec3::Zero()).cwiseMin(hi);
    EXPECT_EQ(trilinear(lin, p), trilinear(lin, c));
    EXPECT_EQ(trilinear_gradient(lin, p), trilinear_gradient(lin, c));
  }
  EXPECT_NEAR(trilinear(lin, Vec3(-3, 2.5, 1.25)), 1 - 7.5 + 0.625, 1e-12);
  EXPECT_NEAR(trilinear(lin, Vec3(20, 20, 20)), 1 + 16 - 18 + 2.5, 1e-12);
  // One sample along an axis: the value is constant along it.
  Volume thin;
  thin.geometry.dims = {3, 1, 2};
  thin.values = {0, 1, 2, 10, 11, 12};
  EXPECT_NEAR(trilinear(thin, Vec3(1.5, 0.7, 0.5)), 6.5, 1e-12);
  EXPECT_NEAR((trilinear_gradient(thin, Vec3(1.5, 0.7, 0.5)) - Vec3(1, 0, 10)).norm(), 0, 1e-12);
}

TEST(VolumesField, PhysicalTrilinearThroughObliqueGeometry) {
  const GridGeometry g = oblique_grid();
  const Volume lin =
      sampled(g, [](double i, double j, double k) { return 1 + 2 * i - 3 * j + 0.5 * k; });
  // F(x) = 1 + w . (x - origin) with w = D S^-1 (2, -3, 0.5): D is a rotation, so D^-T = D.
  const Vec3 w = g.direction * Vec3(2, -3, 0.5).cwiseQuotient(g.spacing);
  std::mt19937 rng(2);
  for (int s = 0; s < 200; ++s) {
    const Vec3 p = random_index_point(rng, g, 0.0);
    const Vec3 x = g.origin + g.direction * g.spacing.cwiseProduct(p);  // by hand
    EXPECT_NEAR((g.to_physical(p) - x).norm(), 0.0, 1e-12);
    EXPECT_NEAR((g.to_index(x) - p).norm(), 0.0, 1e-12);
    EXPECT_NEAR(trilinear_physical(lin, x), 1 + w.dot(x - g.origin), 1e-11);
    EXPECT_NEAR((trilinear_gradient_physical(lin, x) - w).norm(), 0.0, 1e-12);
  }
}

TEST(VolumesField, VolumeFieldIsTheTrilinearInterpolant) {
  const GridGeometry g = oblique_grid();
  const Volume v = sampled(g, [](double i, double j, double k) { return i * j - k * k; });
  const VolumeField field(v);
  EXPECT_EQ(field.dense(), v.values.data());
  EXPECT_EQ(field.sample(4, 5, 3), 20.0f - 9.0f);
  std::mt19937 rng(8);
  for (int s = 0; s < 100; ++s) {
    const Vec3 p = random_index_point(rng, g, 0.0);
    EXPECT_EQ(field.value(p), trilinear(v, p));
    EXPECT_EQ(field.gradient(p), trilinear_gradient(v, p));
  }
  std::vector<float> block(3 * 2 * 4);
  field.sample_block({2, 4, 1}, {3, 2, 4}, block.data());
  size_t at = 0;
  for (int k = 1; k < 5; ++k)
    for (int j = 4; j < 6; ++j)
      for (int i = 2; i < 5; ++i) EXPECT_EQ(block[at++], float(i * j - k * k));
  Volume labels;
  labels.geometry.dims = {2, 2, 2};
  labels.labels.assign(8, 1);
  try {
    VolumeField bad(labels);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "a scalar field needs float samples; this volume holds labels");
  }
}

TEST(VolumesField, ImplicitFieldInIndexSpace) {
  const GridGeometry g = oblique_grid();
  const auto sphere = make_sphere(g.to_physical(Vec3(4, 3, 2.5)), 5.0);
  const ImplicitField field(sphere, g);
  EXPECT_EQ(field.dense(), nullptr);
  EXPECT_EQ(&field.function(), sphere.get());
  std::mt19937 rng(4);
  for (int s = 0; s < 300; ++s) {
    const Vec3 p = random_index_point(rng, g, 0.0);
    const Vec3 x = g.to_physical(p);
    EXPECT_EQ(field.value(p), sphere->value(x));
    // The index-space gradient against central differences taken in index space...
    const double h = 1e-5;
    Vec3 fd;
    for (int a = 0; a < 3; ++a) {
      Vec3 up = p, down = p;
      up[a] += h;
      down[a] -= h;
      fd[a] = (field.value(up) - field.value(down)) / (2 * h);
    }
    const Vec3 gi = field.gradient(p);
    EXPECT_NEAR((gi - fd).norm(), 0.0, 1e-6);
    // ...and mapped back, the physical gradient (unit length for the exact distance).
    EXPECT_NEAR((g.gradient_to_physical(gi) - sphere->gradient(x)).norm(), 0.0, 1e-12);
    EXPECT_NEAR(g.gradient_to_physical(gi).norm(), 1.0, 1e-12);
  }
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i)
        ASSERT_EQ(field.sample(i, j, k), static_cast<float>(sphere->value(g.to_physical(
                                             Vec3(double(i), double(j), double(k))))));
  const Volume dense = sample_implicit(*sphere, g);
  std::vector<float> all(static_cast<size_t>(g.sample_count()));
  field.sample_block({0, 0, 0}, g.dims, all.data());
  EXPECT_EQ(all, dense.values);
}

}  // namespace
}  // namespace octomesh
