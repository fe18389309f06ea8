// Medit .sol / .solb per-vertex solutions: exact round trips, files as mmg writes them, failures.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/errors.h"
#include "mesh/medit_sol.h"

namespace octomesh {
namespace {

namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) {
  const fs::path dir = fs::path(OCTOMESH_TEST_TMP) / "mesh_medit_sol";
  fs::create_directories(dir);
  return (dir / name).string();
}

VertexSolution metric_and_scalar(size_t vertices) {
  VertexSolution s;
  s.fields = {VertexSolution::kSymmetricMatrix, VertexSolution::kScalar};
  for (size_t i = 0; i < vertices * 7; ++i) s.values.push_back(1.0 / 3.0 + i * 0.1);
  return s;
}

TEST(MeditSol, RoundTripsExactlyInAsciiAndBinary) {
  const VertexSolution s = metric_and_scalar(5);
  ASSERT_EQ(s.stride(), 7u);
  ASSERT_EQ(s.vertex_count(), 5u);
  for (const char* ext : {".sol", ".solb"}) {
    SCOPED_TRACE(ext);
    const std::string path = tmp_path(std::string("metric") + ext);
    write_medit_sol(s, path);
    const VertexSolution back = read_medit_sol(path);
    EXPECT_EQ(back.dimension, 3);
    EXPECT_EQ(back.fields, s.fields);
    EXPECT_EQ(back.values, s.values);  // bit for bit
  }
}

TEST(MeditSol, ReadsAnMmgStyleMetricFile) {
  const std::string path = tmp_path("mmg.sol");
  std::ofstream(path) << "MeshVersionFormatted 2\n\nDimension 3\n\nSolAtVertices\n2\n1 3\n"
                         "100 0 100 0 0 1e4\n4 0.5 4 0 0 1\n\nEnd\n";
  const VertexSolution s = read_medit_sol(path);
  ASSERT_EQ(s.vertex_count(), 2u);
  ASSERT_EQ(s.fields.size(), 1u);
  EXPECT_EQ(s.fields[0], VertexSolution::kSymmetricMatrix);
  EXPECT_EQ(s.values[5], 1e4);
  EXPECT_EQ(s.values[7], 0.5);
  // 2D: a symmetric matrix has 3 values.
  std::ofstream(path) << "MeshVersionFormatted 2\nDimension 2\nSolAtVertices\n1\n2 3 2\n"
                         "1 2 3 4 5\nEnd\n";
  const VertexSolution s2 = read_medit_sol(path);
  EXPECT_EQ(s2.stride(), 5u);
  EXPECT_EQ(s2.vertex_count(), 1u);
}

TEST(MeditSol, TruncatedAndBadInputsAreInputErrors) {
  const VertexSolution s = metric_and_scalar(40);
  for (const char* ext : {".sol", ".solb"}) {
    const std::string path = tmp_path(std::string("cut") + ext);
    write_medit_sol(s, path);
    fs::resize_file(path, fs::file_size(path) / 2);
    try {
      read_medit_sol(path);
      ADD_FAILURE() << ext << ": no InputError";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
  VertexSolution ragged = s;
  ragged.values.pop_back();
  EXPECT_THROW(write_medit_sol(ragged, tmp_path("ragged.sol")), InputError);
  EXPECT_FALSE(fs::exists(tmp_path("ragged.sol")));
  EXPECT_THROW(write_medit_sol(s, tmp_path("metric.txt")), InputError);
  EXPECT_THROW(read_medit_sol(tmp_path("absent.solb")), InputError);
}

}  // namespace
}  // namespace octomesh
