// Medit .sol / .solb metric files: round trips (ASCII and binary, tensor and isotropic), mmg's
// tensor order, and bad input.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <string>

#include "common/errors.h"
#include "quality/adapt/sol_io.h"

namespace octomesh {
namespace {

const std::string kTmp = OCTOMESH_TEST_TMP;

MetricField sample_field() {
  MetricField f;
  for (int i = 0; i < 5; ++i) {
    Mat3 m;
    m << 4 + i, 0.5, 0.25 * i, 0.5, 9, -1, 0.25 * i, -1, 16 + 3 * i;
    f.push_back(m);
  }
  return f;
}

TEST(AdaptSolIo, TensorRoundTripAsciiAndBinary) {
  const MetricField f = sample_field();
  for (const char* ext : {".sol", ".solb"}) {
    const std::string path = kTmp + "/adapt_tensor" + ext;
    write_metric_sol(path, f);
    const MetricField g = read_metric_sol(path, f.size());
    ASSERT_EQ(g.size(), f.size());
    for (size_t i = 0; i < f.size(); ++i) EXPECT_EQ(g[i], f[i]) << ext << " vertex " << i;
  }
}

TEST(AdaptSolIo, IsotropicSizes) {
  MetricField f = {isotropic_metric(0.5), isotropic_metric(0.1), isotropic_metric(2.0)};
  for (const char* ext : {".sol", ".solb"}) {
    const std::string path = kTmp + "/adapt_iso" + ext;
    write_metric_sol(path, f, true);
    const MetricField g = read_metric_sol(path);
    ASSERT_EQ(g.size(), 3u);
    EXPECT_NEAR(g[1](0, 0), 100.0, 1e-12);
    EXPECT_NEAR(g[2](2, 2), 0.25, 1e-15);
    EXPECT_EQ(g[0](0, 1), 0.0);
  }
  EXPECT_THROW(write_metric_sol(kTmp + "/adapt_bad.sol", sample_field(), true), InputError);
}

TEST(AdaptSolIo, ReadsMmgTensorOrder) {
  // m11 m12 m22 m13 m23 m33 = 1 2 10 3 4 20.
  const std::string path = kTmp + "/adapt_order.sol";
  {
    std::ofstream out(path);
    out << "MeshVersionFormatted 2\nDimension 3\n# a comment\nSolAtVertices\n1\n1 3\n"
           "1 0.2 10 0.3 0.4 20\nEnd\n";
  }
  const MetricField g = read_metric_sol(path, 1);
  EXPECT_EQ(g[0](0, 0), 1);
  EXPECT_EQ(g[0](0, 1), 0.2);
  EXPECT_EQ(g[0](1, 0), 0.2);
  EXPECT_EQ(g[0](1, 1), 10);
  EXPECT_EQ(g[0](0, 2), 0.3);
  EXPECT_EQ(g[0](1, 2), 0.4);
  EXPECT_EQ(g[0](2, 2), 20);
}

TEST(AdaptSolIo, BadInput) {
  EXPECT_THROW(read_metric_sol(kTmp + "/does_not_exist.sol"), InputError);
  EXPECT_THROW(read_metric_sol(kTmp + "/x.txt"), InputError);
  const std::string path = kTmp + "/adapt_count.sol";
  write_metric_sol(path, sample_field());
  EXPECT_THROW(read_metric_sol(path, 4), InputError);  // 5 in the file
  const std::string neg = kTmp + "/adapt_neg.sol";
  {
    std::ofstream out(neg);
    out << "MeshVersionFormatted 2\nDimension 3\nSolAtVertices\n2\n1 1\n0.5\n-1\nEnd\n";
  }
  EXPECT_THROW(read_metric_sol(neg, 2), InputError);
  const std::string cut = kTmp + "/adapt_cut.sol";
  {
    std::ofstream out(cut);
    out << "MeshVersionFormatted 2\nDimension 3\nSolAtVertices\n3\n1 3\n1 0 1 0 0 1\n";
  }
  EXPECT_THROW(read_metric_sol(cut, 3), InputError);
  // A binary file cut in the middle of its values.
  const std::string bin = kTmp + "/adapt_cut.solb";
  write_metric_sol(bin, sample_field());
  {
    std::ifstream in(bin, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream out(bin, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  EXPECT_THROW(read_metric_sol(bin, 5), InputError);
}

}  // namespace
}  // namespace octomesh
