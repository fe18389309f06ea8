// The five canonical 3-refinement templates and their images under the 48 cube symmetries.
#include "hexmesh/hex_templates.h"

#include <Eigen/Dense>

namespace octomesh {

namespace {

using P = std::array<int, 3>;
using H = std::array<P, 8>;  // corners in VTK order (000, 100, 110, 010, 001, 101, 111, 011)

H box(const P& lo, const P& hi) {
  return {P{lo[0], lo[1], lo[2]}, P{hi[0], lo[1], lo[2]}, P{hi[0], hi[1], lo[2]},
          P{lo[0], hi[1], lo[2]}, P{lo[0], lo[1], hi[2]}, P{hi[0], lo[1], hi[2]},
          P{hi[0], hi[1], hi[2]}, P{lo[0], hi[1], hi[2]}};
}

std::vector<H> full_template() {
  std::vector<H> out;
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) out.push_back(box({2 * i, 2 * j, 2 * k}, {2 * i + 2, 2 * j + 2, 2 * k + 2}));
  return out;
}

std::vector<H> corner_template() {
  return {
      box({0, 0, 0}, {2, 2, 2}),
      {P{2, 0, 0}, P{6, 0, 0}, P{6, 6, 0}, P{2, 2, 0}, P{2, 0, 2}, P{6, 0, 6}, P{6, 6, 6}, P{2, 2, 2}},
      {P{0, 2, 0}, P{2, 2, 0}, P{6, 6, 0}, P{0, 6, 0}, P{0, 2, 2}, P{2, 2, 2}, P{6, 6, 6}, P{0, 6, 6}},
      {P{0, 0, 2}, P{2, 0, 2}, P{2, 2, 2}, P{0, 2, 2}, P{0, 0, 6}, P{6, 0, 6}, P{6, 6, 6}, P{0, 6, 6}},
  };
}

// The edge-to-edge transition in (u, s): the edge s = 0 split at u = 2, 4 (sixths), the edge
// s = 1 whole, two inner points at s = 1/2. Quads as (u, s-step) with s-step 0, 1, 2 for s = 0,
// 1/2, 1.
constexpr int kTransition[4][4][2] = {{{0, 0}, {2, 0}, {2, 1}, {0, 2}},
                                      {{2, 0}, {4, 0}, {4, 1}, {2, 1}},
                                      {{4, 0}, {6, 0}, {6, 2}, {4, 1}},
                                      {{2, 1}, {4, 1}, {6, 2}, {0, 2}}};

std::vector<H> edge_template() {
  std::vector<H> out;
  for (int i = 0; i < 3; ++i) out.push_back(box({2 * i, 0, 0}, {2 * i + 2, 2, 2}));
  // Over the bar's side y = 2 (z in [0, 2]) to the far face y = 6 (z in [0, 6]), and over its
  // side z = 2 (y in [0, 2]) to the far face z = 6; both meet on the diagonal plane y = z.
  // (y, z) at (s-step, t): s-step 0: (2, 2t), 1: (4, 4t), 2: (6, 6t) for the first; mirrored.
  const auto q1 = [](int u, int s, int t) {
    const int y = 2 + 2 * s, z = t * (2 + 2 * s);
    return P{u, y, z};
  };
  const auto q2 = [](int u, int s, int t) {
    const int z = 2 + 2 * s, y = t * (2 + 2 * s);
    return P{u, y, z};
  };
  for (const auto& q : kTransition) {
    H a, b;
    for (int c = 0; c < 4; ++c) {
      a[c] = q1(q[c][0], q[c][1], 0);
      a[c + 4] = q1(q[c][0], q[c][1], 1);
      b[c] = q2(q[c][0], q[c][1], 0);
      b[c + 4] = q2(q[c][0], q[c][1], 1);
    }
    out.push_back(a);
    out.push_back(b);
  }
  return out;
}

std::vector<H> face_template() {
  std::vector<H> out;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) out.push_back(box({2 * i, 2 * j, 0}, {2 * i + 2, 2 * j + 2, 2}));
  // The 3 x 3 -> 1 block over z in [2, 6]. U(i, j): the tops of the nine hexes over the slab:
  // the cube's top corners, side points at height 4 (the transition of the side faces), inner
  // points at height 3.
  const auto u = [](int i, int j) {
    const bool ei = i == 0 || i == 3, ej = j == 0 || j == 3;
    const int z = ei && ej ? 6 : (ei || ej ? 4 : 3);
    return P{2 * i, 2 * j, z};
  };
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i)
      out.push_back({P{2 * i, 2 * j, 2}, P{2 * i + 2, 2 * j, 2}, P{2 * i + 2, 2 * j + 2, 2},
                     P{2 * i, 2 * j + 2, 2}, u(i, j), u(i + 1, j), u(i + 1, j + 1), u(i, j + 1)});
  out.push_back({u(1, 0), u(2, 0), u(2, 1), u(1, 1), u(0, 0), u(3, 0), u(3, 1), u(0, 1)});
  out.push_back({u(1, 2), u(2, 2), u(2, 3), u(1, 3), u(0, 2), u(3, 2), u(3, 3), u(0, 3)});
  out.push_back({u(1, 1), u(2, 1), u(2, 2), u(1, 2), u(0, 1), u(3, 1), u(3, 2), u(0, 2)});
  out.push_back({u(0, 1), u(3, 1), u(3, 2), u(0, 2), u(0, 0), u(3, 0), u(3, 3), u(0, 3)});
  return out;
}

struct Symmetry {
  std::array<int, 3> perm;  // output axis a takes input axis perm[a]
  std::array<bool, 3> flip;
  P apply(const P& p) const {
    P q;
    for (int a = 0; a < 3; ++a) q[a] = flip[a] ? 6 - p[perm[a]] : p[perm[a]];
    return q;
  }
  int corner(int c) const {
    const P p{(c & 1) * 6, (c >> 1 & 1) * 6, (c >> 2 & 1) * 6};
    const P q = apply(p);
    return (q[0] / 6) | (q[1] / 6) << 1 | (q[2] / 6) << 2;
  }
};

std::vector<Symmetry> symmetries() {
  std::vector<Symmetry> out;
  const std::array<std::array<int, 3>, 6> perms = {
      {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (const auto& p : perms)
    for (int f = 0; f < 8; ++f) out.push_back({p, {(f & 1) != 0, (f & 2) != 0, (f & 4) != 0}});
  return out;
}

// Signed trilinear Jacobian of a hex at its centre (orientation).
double centre_jacobian(const std::array<P, 8>& h) {
  Eigen::Vector3d d[3] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  static constexpr int kCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                        {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d p(h[c][0], h[c][1], h[c][2]);
    for (int a = 0; a < 3; ++a) d[a] += (kCorner[c][a] ? 0.25 : -0.25) * p;
  }
  return d[0].dot(d[1].cross(d[2]));
}

HexTemplate build(HexTemplateKind kind, const std::vector<H>& hexes, const Symmetry& s) {
  HexTemplate t;
  t.kind = kind;
  for (const H& h : hexes) {
    std::array<P, 8> q;
    for (int c = 0; c < 8; ++c) q[c] = s.apply(h[c]);
    if (centre_jacobian(q) < 0) q = {q[0], q[3], q[2], q[1], q[4], q[7], q[6], q[5]};
    std::array<int, 8> ids;
    for (int c = 0; c < 8; ++c) {
      int id = -1;
      for (size_t p = 0; p < t.points.size(); ++p)
        if (t.points[p] == q[c]) id = static_cast<int>(p);
      if (id < 0) {
        id = static_cast<int>(t.points.size());
        t.points.push_back(q[c]);
      }
      ids[c] = id;
    }
    t.hexes.push_back(ids);
  }
  return t;
}

std::array<HexTemplate, 256> build_table() {
  std::array<HexTemplate, 256> table;
  struct Canonical {
    HexTemplateKind kind;
    int marks;
    std::vector<H> hexes;
  };
  const Canonical canon[] = {{HexTemplateKind::kNone, 0, {box({0, 0, 0}, {6, 6, 6})}},
                             {HexTemplateKind::kCorner, 0x01, corner_template()},
                             {HexTemplateKind::kEdge, 0x03, edge_template()},
                             {HexTemplateKind::kFace, 0x0f, face_template()},
                             {HexTemplateKind::kFull, 0xff, full_template()}};
  for (const Symmetry& s : symmetries()) {
    for (const Canonical& c : canon) {
      int marks = 0;
      for (int k = 0; k < 8; ++k)
        if (c.marks >> k & 1) marks |= 1 << s.corner(k);
      if (table[static_cast<size_t>(marks)].kind == HexTemplateKind::kInvalid)
        table[static_cast<size_t>(marks)] = build(c.kind, c.hexes, s);
    }
  }
  return table;
}

}  // namespace

const std::vector<std::array<std::array<double, 3>, 8>>& transition_block() {
  static const std::vector<std::array<std::array<double, 3>, 8>> block = [] {
    std::vector<std::array<std::array<double, 3>, 8>> out;
    const std::vector<H> face = face_template();
    for (size_t h = 9; h < face.size(); ++h) {
      std::array<std::array<double, 3>, 8> q;
      for (int c = 0; c < 8; ++c)
        q[c] = {face[h][c][0] / 6.0, face[h][c][1] / 6.0, (face[h][c][2] - 2) / 4.0};
      out.push_back(q);
    }
    return out;
  }();
  return block;
}

const HexTemplate& hex_template(std::uint8_t marks) {
  static const std::array<HexTemplate, 256> table = build_table();
  return table[marks];
}

const QuadTemplate& quad_template(std::uint8_t marks) {
  static const std::array<QuadTemplate, 16> table = [] {
    std::array<QuadTemplate, 16> out;
    static constexpr int kFaces[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                         {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
    for (int m = 0; m < 16; ++m) {
      const HexTemplate& t = hex_template(static_cast<std::uint8_t>(m));
      QuadTemplate& q = out[static_cast<size_t>(m)];
      q.kind = t.kind;
      for (const auto& h : t.hexes) {
        for (const auto& f : kFaces) {
          std::array<std::array<int, 2>, 4> quad;
          bool on_face = true;
          for (int c = 0; c < 4; ++c) {
            const P& p = t.points[static_cast<size_t>(h[static_cast<size_t>(f[c])])];
            on_face = on_face && p[2] == 0;
            quad[static_cast<size_t>(c)] = {p[0] / 2, p[1] / 2};
          }
          if (!on_face) continue;
          int area2 = 0;  // twice the signed area
          for (int c = 0; c < 4; ++c) {
            const auto& a = quad[static_cast<size_t>(c)];
            const auto& b = quad[static_cast<size_t>((c + 1) % 4)];
            area2 += a[0] * b[1] - a[1] * b[0];
          }
          if (area2 < 0) std::swap(quad[1], quad[3]);
          q.quads.push_back(quad);
        }
      }
    }
    return out;
  }();
  return table[marks & 15u];
}

}  // namespace octomesh
