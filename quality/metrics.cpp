#include "quality/metrics.h"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "common/tolerances.h"
#include "quality/predicates.h"
#include "quality/validate.h"

namespace octomesh {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegrees = 180.0 / kPi;
constexpr double kTiny = tol::kMetricDegenerate;

double sqrt3() { return std::sqrt(3.0); }

// Angle between u and v in degrees, robust near 0 and 180.
double angle_deg(const Vec3& u, const Vec3& v) {
  return std::atan2(u.cross(v).norm(), u.dot(v)) * kDegrees;
}

double safe_ratio(double num, double den) {
  if (!(std::fabs(den) >= kTiny) || !(std::fabs(num) <= kMetricMax)) return kMetricMax;
  return num / den;
}

double clamp_metric(double v) {
  if (std::isnan(v)) return kMetricMax;
  return std::max(-kMetricMax, std::min(kMetricMax, v));
}

// Frobenius condition number / 3 of the matrix with columns a, b, c (Verdict's hex corner form).
double condition3(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double det = a.dot(b.cross(c));
  if (det <= kTiny) return kMetricMax;
  const double t1 = a.squaredNorm() + b.squaredNorm() + c.squaredNorm();
  const double t2 = a.cross(b).squaredNorm() + b.cross(c).squaredNorm() + c.cross(a).squaredNorm();
  return std::sqrt(t1 * t2) / det / 3.0;
}

// Oddy distortion of the matrix with columns a, b, c.
double oddy3(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double det = a.dot(b.cross(c));
  if (det <= kTiny) return kMetricMax;
  const double g11 = a.dot(a), g12 = a.dot(b), g13 = a.dot(c);
  const double g22 = b.dot(b), g23 = b.dot(c), g33 = c.dot(c);
  const double g_norm2 =
      g11 * g11 + g22 * g22 + g33 * g33 + 2.0 * (g12 * g12 + g13 * g13 + g23 * g23);
  const double a_norm2 = g11 + g22 + g33;
  return (g_norm2 - a_norm2 * a_norm2 / 3.0) / std::pow(det, 4.0 / 3.0);
}

struct HexFrames {
  std::array<std::array<Vec3, 3>, 9> columns;  // 8 corners, then the centre (principal axes)
};

HexFrames hex_frames(const std::array<Vec3, 8>& p) {
  HexFrames f;
  for (int i = 0; i < 8; ++i) {
    const auto& t = kHexCornerTets[i];
    f.columns[i] = {p[t[1]] - p[t[0]], p[t[2]] - p[t[0]], p[t[3]] - p[t[0]]};
  }
  f.columns[8] = {(p[1] - p[0]) + (p[2] - p[3]) + (p[5] - p[4]) + (p[6] - p[7]),
                  (p[3] - p[0]) + (p[2] - p[1]) + (p[7] - p[4]) + (p[6] - p[5]),
                  (p[4] - p[0]) + (p[5] - p[1]) + (p[6] - p[2]) + (p[7] - p[3])};
  return f;
}

}  // namespace

TriangleMetrics triangle_metrics(const Vec3& a, const Vec3& b, const Vec3& c) {
  TriangleMetrics m;
  const Vec3 e0 = b - a, e1 = c - b, e2 = a - c;
  const double l0 = e0.norm(), l1 = e1.norm(), l2 = e2.norm();
  const double lmax = std::max({l0, l1, l2}), lmin = std::min({l0, l1, l2});
  const double twice_area = e0.cross(c - a).norm();
  m.area = 0.5 * twice_area;
  const double perimeter = l0 + l1 + l2;
  m.aspect_ratio = clamp_metric(safe_ratio(lmax * perimeter, 2.0 * sqrt3() * twice_area));
  m.radius_ratio =
      clamp_metric(safe_ratio(l0 * l1 * l2 * perimeter, 4.0 * twice_area * twice_area));
  m.edge_ratio = clamp_metric(safe_ratio(lmax, lmin));
  const double angles[3] = {angle_deg(e0, -e2), angle_deg(e1, -e0), angle_deg(e2, -e1)};
  m.min_angle = std::min({angles[0], angles[1], angles[2]});
  m.max_angle = std::max({angles[0], angles[1], angles[2]});
  const double max_product = std::max({l0 * l1, l1 * l2, l2 * l0});
  m.scaled_jacobian = max_product < kTiny ? 0.0 : twice_area / max_product * 2.0 / sqrt3();
  m.condition = clamp_metric(safe_ratio(l0 * l0 + l1 * l1 + l2 * l2, 2.0 * sqrt3() * twice_area));
  return m;
}

QuadMetrics quad_metrics(const std::array<Vec3, 4>& p) {
  QuadMetrics m;
  Vec3 edge[4];
  double len[4];
  for (int k = 0; k < 4; ++k) {
    edge[k] = p[(k + 1) % 4] - p[k];
    len[k] = edge[k].norm();
  }
  Vec3 normal = (p[2] - p[0]).cross(p[3] - p[1]);
  const double normal_len = normal.norm();
  if (normal_len > 0) normal /= normal_len;
  double corner_area[4];
  double sj = kMetricMax, cond = 0.0;
  bool short_edge = false, flat_corner = false;
  m.min_angle = 360.0;
  m.max_angle = 0.0;
  for (int k = 0; k < 4; ++k) {
    const Vec3& u = edge[k];
    const Vec3 v = -edge[(k + 3) % 4];
    const double lu = len[k], lv = len[(k + 3) % 4];
    corner_area[k] = normal.dot(u.cross(v));
    if (lu < kTiny || lv < kTiny) short_edge = true;
    if (corner_area[k] <= kTiny) flat_corner = true;
    if (!short_edge) sj = std::min(sj, corner_area[k] / (lu * lv));
    if (!flat_corner) cond = std::max(cond, (lu * lu + lv * lv) / (2.0 * corner_area[k]));
    double angle = angle_deg(u, v);
    if (corner_area[k] < 0) angle = 360.0 - angle;
    m.min_angle = std::min(m.min_angle, angle);
    m.max_angle = std::max(m.max_angle, angle);
  }
  m.area = 0.25 * (corner_area[0] + corner_area[1] + corner_area[2] + corner_area[3]);
  const double lmax = std::max({len[0], len[1], len[2], len[3]});
  const double lmin = std::min({len[0], len[1], len[2], len[3]});
  const double perimeter = len[0] + len[1] + len[2] + len[3];
  m.aspect_ratio = clamp_metric(safe_ratio(
      0.5 * lmax * perimeter, edge[0].cross(edge[1]).norm() + edge[2].cross(edge[3]).norm()));
  m.edge_ratio = clamp_metric(safe_ratio(lmax, lmin));
  m.scaled_jacobian = short_edge ? 0.0 : clamp_metric(sj);
  m.condition = flat_corner ? kMetricMax : clamp_metric(cond);
  return m;
}

double tet_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return (b - a).cross(c - a).dot(d - a) / 6.0;
}

namespace {

// Six times the signed volume of tet p, as tet_metrics computes it (its volume is this / 6, bit
// for bit, so compute_mesh_metrics can find the volume range without the other metrics).
double tet_det(const std::array<Vec3, 4>& p) {
  const Vec3 u = p[1] - p[0], v = p[2] - p[0], w = p[3] - p[0];
  return u.dot(v.cross(w));
}

}  // namespace

TetMetrics tet_metrics(const std::array<Vec3, 4>& p) {
  TetMetrics m;
  const Vec3 u = p[1] - p[0], v = p[2] - p[0], w = p[3] - p[0];
  const Vec3 e12 = p[2] - p[1], e13 = p[3] - p[1], e23 = p[3] - p[2];
  const double det = tet_det(p);
  m.volume = det / 6.0;
  const double l01 = u.norm(), l02 = v.norm(), l03 = w.norm();
  const double l12 = e12.norm(), l13 = e13.norm(), l23 = e23.norm();
  const double lmax = std::max({l01, l02, l03, l12, l13, l23});
  const double lmin = std::min({l01, l02, l03, l12, l13, l23});
  // Twice the face areas; the faces opposite vertices 3, 2, 1, 0.
  const double face2[4] = {u.cross(v).norm(), u.cross(w).norm(), v.cross(w).norm(),
                           e12.cross(e13).norm()};
  const double face_sum2 = face2[0] + face2[1] + face2[2] + face2[3];  // 2 x total area
  m.edge_ratio = clamp_metric(safe_ratio(lmax, lmin));
  if (std::fabs(det) < kTiny) {
    m.aspect_ratio = kMetricMax;
    m.radius_ratio = kMetricMax;
  } else {
    // inradius r = 3 V / S = |det| / face_sum2, so Lmax / (2 sqrt(6) r):
    m.aspect_ratio = clamp_metric(lmax * face_sum2 / (2.0 * std::sqrt(6.0) * std::fabs(det)));
    const Vec3 circ =
        u.squaredNorm() * v.cross(w) + v.squaredNorm() * w.cross(u) + w.squaredNorm() * u.cross(v);
    const double circumradius = circ.norm() / (2.0 * std::fabs(det));
    const double inradius = std::fabs(det) / face_sum2;
    m.radius_ratio = clamp_metric(circumradius / (3.0 * inradius));
  }
  const double corner_products[4] = {l01 * l02 * l03, l01 * l12 * l13, l02 * l12 * l23,
                                     l03 * l13 * l23};
  double max_product = std::max({corner_products[0], corner_products[1], corner_products[2],
                                 corner_products[3], std::fabs(det)});
  m.scaled_jacobian = max_product < kTiny ? kMetricMax : std::sqrt(2.0) * det / max_product;
  if (det <= kTiny) {
    m.condition = kMetricMax;
  } else {
    const Vec3 c1 = u, c2 = (2.0 * v - u) / sqrt3(), c3 = (3.0 * w - u - v) / std::sqrt(6.0);
    const double t1 = c1.squaredNorm() + c2.squaredNorm() + c3.squaredNorm();
    const double t2 =
        c1.cross(c2).squaredNorm() + c2.cross(c3).squaredNorm() + c3.cross(c1).squaredNorm();
    m.condition = clamp_metric(std::sqrt(t1 * t2) / c1.dot(c2.cross(c3)) / 3.0);
  }
  // Outward area normals of the faces opposite each vertex; the dihedral angle at the edge shared
  // by the faces opposite k and l is pi minus the angle between their outward normals.
  Vec3 normal[4];
  for (int k = 0; k < 4; ++k) {
    const Vec3& a = p[(k + 1) % 4];
    const Vec3& b = p[(k + 2) % 4];
    const Vec3& c = p[(k + 3) % 4];
    normal[k] = (b - a).cross(c - a);
    if (normal[k].dot(p[k] - a) > 0) normal[k] = -normal[k];
  }
  m.min_dihedral = 180.0;
  m.max_dihedral = 0.0;
  for (int k = 0; k < 4; ++k) {
    for (int l = k + 1; l < 4; ++l) {
      const double angle =
          std::atan2(normal[k].cross(normal[l]).norm(), -normal[k].dot(normal[l])) * kDegrees;
      m.min_dihedral = std::min(m.min_dihedral, angle);
      m.max_dihedral = std::max(m.max_dihedral, angle);
    }
  }
  const double sum_sq = l01 * l01 + l02 * l02 + l03 * l03 + l12 * l12 + l13 * l13 + l23 * l23;
  if (sum_sq < kTiny) {
    m.mean_ratio = 0.0;
  } else {
    const double r = 12.0 * std::pow(3.0 * std::fabs(m.volume), 2.0 / 3.0) / sum_sq;
    m.mean_ratio = m.volume < 0 ? -r : r;
  }
  return m;
}

double hex_volume(const std::array<Vec3, 8>& p) {
  Vec3 centre = Vec3::Zero();
  for (const Vec3& q : p) centre += q;
  centre /= 8.0;
  // Divergence theorem over the 6 bilinear faces; the cone over a bilinear patch is the mean of
  // the cones over its two diagonal splits.
  double sum = 0.0;
  for (const auto& f : kHexFaces) {
    const Vec3 q0 = p[f[0]] - centre, q1 = p[f[1]] - centre;
    const Vec3 q2 = p[f[2]] - centre, q3 = p[f[3]] - centre;
    sum +=
        q0.dot(q1.cross(q2)) + q0.dot(q2.cross(q3)) + q0.dot(q1.cross(q3)) + q1.dot(q2.cross(q3));
  }
  return sum / 12.0;
}

HexMetrics hex_metrics(const std::array<Vec3, 8>& p) {
  HexMetrics m;
  m.volume = hex_volume(p);
  const HexFrames f = hex_frames(p);
  double jac = kMetricMax, sj = kMetricMax, cond = 0.0, oddy = 0.0, shape = 1.0;
  bool short_column = false, flat_corner = false;
  for (int i = 0; i < 9; ++i) {
    const Vec3& a = f.columns[i][0];
    const Vec3& b = f.columns[i][1];
    const Vec3& c = f.columns[i][2];
    const double det = a.dot(b.cross(c));
    jac = std::min(jac, i == 8 ? det / 64.0 : det);
    const double la = a.squaredNorm(), lb = b.squaredNorm(), lc = c.squaredNorm();
    if (la <= kTiny || lb <= kTiny || lc <= kTiny) short_column = true;
    if (!short_column) sj = std::min(sj, det / std::sqrt(la * lb * lc));
    oddy = std::max(oddy, oddy3(a, b, c));
    if (i < 8) {
      cond = std::max(cond, condition3(a, b, c));
      if (det <= kTiny) {
        flat_corner = true;
      } else {
        shape = std::min(shape, 3.0 * std::pow(det, 2.0 / 3.0) / (la + lb + lc));
      }
    }
  }
  m.jacobian = clamp_metric(jac);
  m.scaled_jacobian = short_column ? kMetricMax : clamp_metric(sj);
  m.condition = clamp_metric(cond);
  m.oddy = clamp_metric(oddy);
  m.shape = flat_corner ? 0.0 : shape;
  // Edge ratio over the 12 edges.
  constexpr int kEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                 {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  double lmin = std::numeric_limits<double>::infinity(), lmax = 0.0;
  for (const auto& e : kEdges) {
    const double l = (p[e[1]] - p[e[0]]).norm();
    lmin = std::min(lmin, l);
    lmax = std::max(lmax, l);
  }
  m.edge_ratio = clamp_metric(safe_ratio(lmax, lmin));
  // Skew: the principal axes, normalised.
  Vec3 axis[3];
  bool degenerate_axis = false;
  for (int k = 0; k < 3; ++k) {
    const double l = f.columns[8][k].norm();
    if (l <= kTiny) degenerate_axis = true;
    axis[k] = degenerate_axis ? Vec3::Zero() : Vec3(f.columns[8][k] / l);
  }
  m.skew = degenerate_axis
               ? kMetricMax
               : std::max({std::fabs(axis[0].dot(axis[1])), std::fabs(axis[0].dot(axis[2])),
                           std::fabs(axis[1].dot(axis[2]))});
  return m;
}

namespace {

// The statistics of one metric, value by value in cell order (summarize_metric's, and
// compute_mesh_metrics' over blocks of cells: the same sums in the same order).
class MetricAccumulator {
 public:
  MetricAccumulator(const std::string& name, double lo, double hi, int bins) {
    s_.name = name;
    s_.histogram.lo = lo;
    s_.histogram.hi = hi;
    s_.histogram.counts.assign(static_cast<size_t>(std::max(bins, 1)), 0);
    s_.min = std::numeric_limits<double>::infinity();
    s_.max = -std::numeric_limits<double>::infinity();
    width_ = (hi - lo) / static_cast<double>(s_.histogram.counts.size());
  }
  void add(double v) {
    ++s_.count;
    sum_ += v;
    s_.min = std::min(s_.min, v);
    s_.max = std::max(s_.max, v);
    Histogram& h = s_.histogram;
    if (!(v >= h.lo)) {
      if (std::isnan(v)) {
        ++h.above;
      } else {
        ++h.below;
      }
    } else if (v > h.hi) {
      ++h.above;
    } else {
      auto bin = static_cast<size_t>((v - h.lo) / width_);
      bin = std::min(bin, h.counts.size() - 1);
      ++h.counts[bin];
    }
  }
  MetricStats finish() const {
    MetricStats s = s_;
    if (s.count == 0) {
      s.min = s.max = 0;
    } else {
      s.mean = sum_ / static_cast<double>(s.count);
    }
    return s;
  }

 private:
  MetricStats s_;
  double sum_ = 0.0;
  double width_ = 1.0;
};

}  // namespace

MetricStats summarize_metric(const std::string& name, const std::vector<double>& values, double lo,
                             double hi, int bins) {
  MetricAccumulator a(name, lo, hi, bins);
  for (const double v : values) a.add(v);
  return a.finish();
}

namespace {

// One metric of a cell type: its name, how to read it from the per-cell struct, and its bins.
// bins_lo == bins_hi means "20 bins over the data's own range" (sizes).
template <typename M>
struct MetricSpec {
  const char* name;
  double M::*field;
  double lo, hi;
  int bins;
};

// Cells per block of compute_mesh_metrics: the metrics of one block are computed in parallel,
// then added to the statistics in cell order, so memory does not grow with the mesh.
constexpr size_t kMetricBlock = size_t{1} << 16;

// The metrics of the cells of `block`: `metric` maps the corner points to the per-cell struct,
// `range_metric` fills at least the fields of the specs with a data range (sizes) with the
// same values (it may leave the others out). A first pass over blocks accumulates the fixed-bin
// metrics and the sizes' [min, max]; a second pass (only with size specs) bins the sizes.
template <typename M, int N, typename F, typename R>
std::vector<MetricStats> summarize_cells(const Mesh& mesh, const CellBlock<N>& block, F metric,
                                         R range_metric, const std::vector<MetricSpec<M>>& specs) {
  std::vector<MetricStats> out;
  const size_t n = block.size();
  if (n == 0) return out;
  std::vector<M> buffer(std::min(n, kMetricBlock));
  auto for_blocks = [&](auto&& cell_metric, auto&& fold) {
    for (size_t b0 = 0; b0 < n; b0 += kMetricBlock) {
      const size_t b1 = std::min(n, b0 + kMetricBlock);
      tbb::parallel_for(b0, b1, [&](size_t i) {
        std::array<Vec3, N> p;
        for (int k = 0; k < N; ++k) p[k] = mesh.points[static_cast<size_t>(block.cells[i][k])];
        buffer[i - b0] = cell_metric(p);
      });
      for (size_t i = b0; i < b1; ++i) fold(buffer[i - b0]);
    }
  };
  std::vector<MetricAccumulator> fixed;
  std::vector<size_t> fixed_spec, range_spec;
  for (size_t k = 0; k < specs.size(); ++k) {
    if (specs[k].lo == specs[k].hi) {
      range_spec.push_back(k);
    } else {
      fixed_spec.push_back(k);
      fixed.emplace_back(specs[k].name, specs[k].lo, specs[k].hi, specs[k].bins);
    }
  }
  // The sizes' range, as std::minmax_element finds it (the first smallest, the last largest).
  std::vector<double> mn(range_spec.size()), mx(range_spec.size());
  bool first = true;
  for_blocks(metric, [&](const M& m) {
    for (size_t k = 0; k < fixed.size(); ++k) fixed[k].add(m.*(specs[fixed_spec[k]].field));
    for (size_t k = 0; k < range_spec.size(); ++k) {
      const double v = m.*(specs[range_spec[k]].field);
      if (first || v < mn[k]) mn[k] = v;
      if (first || !(v < mx[k])) mx[k] = v;
    }
    first = false;
  });
  std::vector<MetricAccumulator> ranged;
  for (size_t k = 0; k < range_spec.size(); ++k) {
    const double lo = std::max(mn[k], -kMetricMax);
    double hi = std::min(mx[k], kMetricMax);
    if (!(hi > lo)) hi = lo + std::max(1.0, std::fabs(lo));
    ranged.emplace_back(specs[range_spec[k]].name, lo, hi, specs[range_spec[k]].bins);
  }
  if (!ranged.empty()) {
    for_blocks(range_metric, [&](const M& m) {
      for (size_t k = 0; k < ranged.size(); ++k) ranged[k].add(m.*(specs[range_spec[k]].field));
    });
  }
  out.resize(specs.size());
  for (size_t k = 0; k < fixed.size(); ++k) out[fixed_spec[k]] = fixed[k].finish();
  for (size_t k = 0; k < ranged.size(); ++k) out[range_spec[k]] = ranged[k].finish();
  return out;
}

}  // namespace

MeshMetrics compute_mesh_metrics(const Mesh& mesh) {
  check_vertex_ids(mesh);
  MeshMetrics out;
  using T = TriangleMetrics;
  using Q = QuadMetrics;
  using K = TetMetrics;
  using H = HexMetrics;
  const auto tri_metric = [](const std::array<Vec3, 3>& p) {
    return triangle_metrics(p[0], p[1], p[2]);
  };
  out.triangles =
      summarize_cells<T>(mesh, mesh.tris, tri_metric, tri_metric,
                         {{"area", &T::area, 0, 0, 20},
                          {"aspect_ratio", &T::aspect_ratio, 1, 10, 18},
                          {"radius_ratio", &T::radius_ratio, 1, 10, 18},
                          {"min_angle", &T::min_angle, 0, 180, 18},
                          {"max_angle", &T::max_angle, 0, 180, 18},
                          {"edge_ratio", &T::edge_ratio, 1, 10, 18},
                          {"scaled_jacobian", &T::scaled_jacobian, -1, 1, 20},
                          {"condition", &T::condition, 1, 10, 18}});
  out.quads = summarize_cells<Q>(mesh, mesh.quads, quad_metrics, quad_metrics,
                                 {{"area", &Q::area, 0, 0, 20},
                                  {"aspect_ratio", &Q::aspect_ratio, 1, 10, 18},
                                  {"edge_ratio", &Q::edge_ratio, 1, 10, 18},
                                  {"scaled_jacobian", &Q::scaled_jacobian, -1, 1, 20},
                                  {"condition", &Q::condition, 1, 10, 18},
                                  {"min_angle", &Q::min_angle, 0, 180, 18},
                                  {"max_angle", &Q::max_angle, 0, 180, 18}});
  // The tets' size pass needs their volume only.
  const auto tet_volume_only = [](const std::array<Vec3, 4>& p) {
    K m;
    m.volume = tet_det(p) / 6.0;
    return m;
  };
  out.tets = summarize_cells<K>(mesh, mesh.tets, tet_metrics, tet_volume_only,
                                {{"volume", &K::volume, 0, 0, 20},
                                 {"aspect_ratio", &K::aspect_ratio, 1, 10, 18},
                                 {"radius_ratio", &K::radius_ratio, 1, 10, 18},
                                 {"edge_ratio", &K::edge_ratio, 1, 10, 18},
                                 {"scaled_jacobian", &K::scaled_jacobian, -1, 1, 20},
                                 {"condition", &K::condition, 1, 10, 18},
                                 {"min_dihedral", &K::min_dihedral, 0, 180, 36},
                                 {"max_dihedral", &K::max_dihedral, 0, 180, 36},
                                 {"mean_ratio", &K::mean_ratio, -1, 1, 20}});
  out.hexes = summarize_cells<H>(mesh, mesh.hexes, hex_metrics, hex_metrics,
                                 {{"volume", &H::volume, 0, 0, 20},
                                  {"jacobian", &H::jacobian, 0, 0, 20},
                                  {"scaled_jacobian", &H::scaled_jacobian, -1, 1, 20},
                                  {"condition", &H::condition, 1, 10, 18},
                                  {"oddy", &H::oddy, 0, 20, 20},
                                  {"edge_ratio", &H::edge_ratio, 1, 10, 18},
                                  {"shape", &H::shape, 0, 1, 20},
                                  {"skew", &H::skew, 0, 1, 20}});
  return out;
}

}  // namespace octomesh
