// The quality report's bounded-memory paths give the old whole-mesh answers exactly:
// compute_mesh_metrics over blocks of cells against every cell's metric in one vector summarized
// at once (summarize_metric, sizes binned over std::minmax_element's range); match_faces in
// passes of a few faces against one pass (cell_faces); check_volume's boundary (a copy with its
// own points only) against check_surface of boundary_surface (every point copied).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "quality/metrics.h"
#include "quality/validate.h"
#include "tests/test_meshes.h"

namespace octomesh {
namespace {

// A Kuhn grid of n^3 cubes (6 n^3 tets, more than one block of compute_mesh_metrics for n >= 23)
// with every point moved by up to `jitter` per axis (some tets invert for jitter > 0.25), and
// its boundary triangles.
Mesh jittered_kuhn(int n, double jitter, unsigned seed) {
  Mesh m = test_meshes::kuhn_grid(n);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> d(-jitter, jitter);
  for (Vec3& p : m.points) p += Vec3(d(rng), d(rng), d(rng));
  return m;
}

// Every cell's metrics, in cell order.
template <typename M, int N, typename F>
std::vector<M> per_cell(const Mesh& mesh, const CellBlock<N>& block, F metric) {
  std::vector<M> out;
  for (const auto& c : block.cells) {
    std::array<Vec3, N> p;
    for (int k = 0; k < N; ++k) p[k] = mesh.points[static_cast<size_t>(c[k])];
    out.push_back(metric(p));
  }
  return out;
}

// The old compute_mesh_metrics: one metric of every cell in one vector, then summarize_metric;
// sizes (lo == hi) over the data's range.
template <typename M>
MetricStats whole_vector(const std::vector<M>& cells, double M::*field, const std::string& name,
                         double lo, double hi, int bins) {
  std::vector<double> values;
  for (const M& m : cells) values.push_back(m.*field);
  if (lo == hi) {
    const auto [mn, mx] = std::minmax_element(values.begin(), values.end());
    lo = std::max(*mn, -kMetricMax);
    hi = std::min(*mx, kMetricMax);
    if (!(hi > lo)) hi = lo + std::max(1.0, std::fabs(lo));
  }
  return summarize_metric(name, values, lo, hi, bins);
}

void expect_same(const MetricStats& a, const MetricStats& b) {
  SCOPED_TRACE(a.name);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.count, b.count);
  // Bit for bit: the same values summed in the same order.
  EXPECT_EQ(a.min, b.min);
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.max, b.max);
  EXPECT_EQ(a.histogram.lo, b.histogram.lo);
  EXPECT_EQ(a.histogram.hi, b.histogram.hi);
  EXPECT_EQ(a.histogram.counts, b.histogram.counts);
  EXPECT_EQ(a.histogram.below, b.histogram.below);
  EXPECT_EQ(a.histogram.above, b.histogram.above);
}

const MetricStats& find(const std::vector<MetricStats>& stats, const std::string& name) {
  for (const auto& s : stats)
    if (s.name == name) return s;
  ADD_FAILURE() << "no metric " << name;
  return stats.front();
}

TEST(QualityBoundedMemory, TetMetricsInBlocksEqualOneVector) {
  // 162,000 tets: three blocks of 65,536, the last one partial.
  const Mesh m = jittered_kuhn(30, 0.3, 7);
  const MeshMetrics got = compute_mesh_metrics(m);
  ASSERT_EQ(got.tets.size(), 9u);
  using K = TetMetrics;
  const std::pair<const char*, double K::*> fields[] = {
      {"aspect_ratio", &K::aspect_ratio}, {"radius_ratio", &K::radius_ratio},
      {"edge_ratio", &K::edge_ratio},     {"scaled_jacobian", &K::scaled_jacobian},
      {"condition", &K::condition},       {"min_dihedral", &K::min_dihedral},
      {"max_dihedral", &K::max_dihedral}, {"mean_ratio", &K::mean_ratio}};
  const std::vector<K> cells = per_cell<K>(m, m.tets, tet_metrics);
  // Fixed bins: the whole vector over the bins the report uses; sizes over the data's range.
  for (const auto& [name, field] : fields) {
    const Histogram& h = find(got.tets, name).histogram;
    expect_same(find(got.tets, name),
                whole_vector(cells, field, name, h.lo, h.hi, static_cast<int>(h.counts.size())));
  }
  expect_same(find(got.tets, "volume"), whole_vector(cells, &K::volume, "volume", 0, 0, 20));
  // The jitter inverts some tets: the volume histogram starts below zero.
  EXPECT_LT(find(got.tets, "volume").min, 0.0);
  EXPECT_GT(find(got.tets, "scaled_jacobian").histogram.counts[0] +
                find(got.tets, "scaled_jacobian").histogram.counts[9],
            0);
  EXPECT_EQ(find(got.tets, "volume").count, 162000);
}

TEST(QualityBoundedMemory, TriangleQuadAndHexMetricsInBlocksEqualOneVector) {
  // 70,000 triangles (two blocks), 70,000 quads and 68,921 hexes of a jittered hex grid.
  Mesh m = test_meshes::hex_grid(41);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> d(-0.2, 0.2);
  for (Vec3& p : m.points) p += Vec3(d(rng), d(rng), d(rng));
  for (size_t h = 0; h < 70000 && h < m.hexes.size(); ++h) {
    const auto& c = m.hexes.cells[h];
    m.tris.add({c[0], c[1], c[2]});
    m.quads.add({c[4], c[5], c[6], c[7]});
  }
  ASSERT_GT(m.tris.size(), 65536u);
  const MeshMetrics got = compute_mesh_metrics(m);
  const auto tri = [](const std::array<Vec3, 3>& p) { return triangle_metrics(p[0], p[1], p[2]); };
  using T = TriangleMetrics;
  using Q = QuadMetrics;
  using H = HexMetrics;
  const auto tris = per_cell<T>(m, m.tris, tri);
  const auto quads = per_cell<Q>(m, m.quads, quad_metrics);
  const auto hexes = per_cell<H>(m, m.hexes, hex_metrics);
  expect_same(find(got.triangles, "area"), whole_vector(tris, &T::area, "area", 0, 0, 20));
  expect_same(find(got.triangles, "min_angle"),
              whole_vector(tris, &T::min_angle, "min_angle", 0, 180, 18));
  expect_same(find(got.triangles, "condition"),
              whole_vector(tris, &T::condition, "condition", 1, 10, 18));
  expect_same(find(got.quads, "area"), whole_vector(quads, &Q::area, "area", 0, 0, 20));
  expect_same(find(got.quads, "scaled_jacobian"),
              whole_vector(quads, &Q::scaled_jacobian, "scaled_jacobian", -1, 1, 20));
  expect_same(find(got.hexes, "volume"), whole_vector(hexes, &H::volume, "volume", 0, 0, 20));
  expect_same(find(got.hexes, "jacobian"),
              whole_vector(hexes, &H::jacobian, "jacobian", 0, 0, 20));
  expect_same(find(got.hexes, "oddy"), whole_vector(hexes, &H::oddy, "oddy", 0, 20, 20));
  expect_same(find(got.hexes, "skew"), whole_vector(hexes, &H::skew, "skew", 0, 1, 20));
}

// The matching from one pass over every face (cell_faces), as match_faces made it before passes.
FaceMatching one_pass(const Mesh& mesh) {
  const std::vector<CellFace> faces = cell_faces(mesh);
  FaceMatching out;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i + 1;
    while (j < faces.size() && faces[j].same_face(faces[i])) ++j;
    if (j - i == 1) out.boundary.emplace_back(faces[i].cell(), faces[i].local());
    if (j - i == 2) {
      ++out.interior;
      if (faces[i].forward() == faces[i + 1].forward()) ++out.misoriented;
    }
    if (j - i > 2) ++out.overshared;
    i = j;
  }
  std::sort(out.boundary.begin(), out.boundary.end());
  return out;
}

void expect_same(const FaceMatching& a, const FaceMatching& b) {
  EXPECT_EQ(a.boundary, b.boundary);
  EXPECT_EQ(a.interior, b.interior);
  EXPECT_EQ(a.overshared, b.overshared);
  EXPECT_EQ(a.misoriented, b.misoriented);
}

// A Kuhn grid with hexes beside it, a tet repeated (overshared faces), a tet turned inside out
// (misoriented faces) and a hole (a removed tet: more boundary faces).
Mesh defective_mixed_mesh() {
  Mesh m = test_meshes::kuhn_grid(12);
  const auto nt = m.tets.size();
  const Mesh hexes = test_meshes::hex_grid(6);
  const auto base = static_cast<std::int32_t>(m.points.size());
  for (const Vec3& p : hexes.points) m.points.push_back(p + Vec3(20, 0, 0));
  for (auto c : hexes.hexes.cells) {
    for (auto& v : c) v += base;
    m.hexes.add(c);
  }
  m.tets.cells.push_back(m.tets.cells[100]);
  std::swap(m.tets.cells[500][1], m.tets.cells[500][2]);
  m.tets.cells.erase(m.tets.cells.begin() + static_cast<std::ptrdiff_t>(nt / 2));
  return m;
}

TEST(QualityBoundedMemory, MatchFacesInPassesEqualsOnePass) {
  const Mesh m = defective_mixed_mesh();
  const FaceMatching whole = one_pass(m);
  EXPECT_GT(whole.overshared, 0);
  EXPECT_GT(whole.misoriented, 0);
  // 12^3 Kuhn + 6^3 hexes: 41,472 + 1,296 faces; passes of 1 (one bucket each), 97, 5,000 faces,
  // and the default (one pass).
  for (const std::uint64_t per_pass : {std::uint64_t{1}, std::uint64_t{97}, std::uint64_t{5000}}) {
    SCOPED_TRACE(per_pass);
    expect_same(match_faces(m, per_pass), whole);
  }
  expect_same(match_faces(m), whole);
  // The Kuhn grid itself: 12 n^2 boundary faces, 12 n^3 - 6 n^2 interior, in passes of 1,000.
  const Mesh k = test_meshes::kuhn_grid(20);
  const FaceMatching passes = match_faces(k, 1000);
  EXPECT_EQ(passes.boundary.size(), 12u * 400);
  EXPECT_EQ(passes.interior, 12 * 8000 - 6 * 400);
  expect_same(passes, one_pass(k));
}

void expect_same(const SurfaceCheck& a, const SurfaceCheck& b) {
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.unreferenced_vertices, b.unreferenced_vertices);
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.quads, b.quads);
  EXPECT_EQ(a.edges, b.edges);
  EXPECT_EQ(a.boundary_edges, b.boundary_edges);
  EXPECT_EQ(a.nonmanifold_edges, b.nonmanifold_edges);
  EXPECT_EQ(a.nonmanifold_vertices, b.nonmanifold_vertices);
  EXPECT_EQ(a.misoriented_edges, b.misoriented_edges);
  EXPECT_EQ(a.degenerate_faces, b.degenerate_faces);
  EXPECT_EQ(a.components, b.components);
  EXPECT_EQ(a.euler_characteristic, b.euler_characteristic);
  EXPECT_EQ(a.genus, b.genus);
  EXPECT_EQ(a.area, b.area);
  EXPECT_EQ(a.enclosed_volume, b.enclosed_volume);
}

TEST(QualityBoundedMemory, CheckVolumeBoundaryEqualsTheFullCopy) {
  // Points used by no cell (appended) and interior points: the boundary check with its own
  // points only must still count every other point of the mesh as unreferenced.
  for (Mesh m : {jittered_kuhn(10, 0.1, 3), defective_mixed_mesh()}) {
    m.points.push_back(Vec3(-5, -5, -5));
    m.points.push_back(Vec3(-6, -5, -5));
    const VolumeCheck v = check_volume(m);
    const SurfaceCheck full = check_surface(boundary_surface(m));
    expect_same(v.boundary, full);
    EXPECT_EQ(v.boundary.unreferenced_vertices,
              static_cast<std::int64_t>(m.points.size()) - full.vertices);
    EXPECT_GT(v.boundary.unreferenced_vertices, 2);
  }
}

}  // namespace
}  // namespace octomesh
