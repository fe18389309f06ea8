#include "volumes/implicit.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

#include "common/errors.h"
#include "common/tolerances.h"

namespace octomesh {

Vec3 ImplicitFunction::gradient(const Vec3& x) const {
  constexpr double kStep = 1e-6;  // mm, as documented in implicit.h
  Vec3 g;
  for (int a = 0; a < 3; ++a) {
    Vec3 lo = x, hi = x;
    lo[a] -= kStep;
    hi[a] += kStep;
    g[a] = (value(hi) - value(lo)) / (2.0 * kStep);
  }
  return g;
}

void ImplicitFunction::sample_box(const GridGeometry& grid, const Index3& lo, const Index3& n,
                                  float* out) const {
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i)
        *out++ = static_cast<float>(value(grid.to_physical(
            Vec3(static_cast<double>(lo[0] + i), static_cast<double>(lo[1] + j),
                 static_cast<double>(lo[2] + k)))));
}

namespace {

constexpr double kPi = 3.14159265358979323846;

double sign_of(double v) { return v < 0.0 ? -1.0 : 1.0; }

void require_positive(const char* shape, const char* what, double v) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    std::ostringstream msg;
    msg << shape << ": " << what << " = " << v << " is not accepted; it must be a positive number";
    throw InputError(msg.str());
  }
}

std::pair<Vec3, Vec3> box_around(const Vec3& centre, const Vec3& half) {
  return {centre - half, centre + half};
}

// ---- shapes -----------------------------------------------------------------------------------

// f = r - |x - c|: the exact signed distance.
class Sphere final : public ImplicitFunction {
 public:
  Sphere(const Vec3& c, double r) : c_(c), r_(r) {}
  double value(const Vec3& x) const override { return r_ - (x - c_).norm(); }
  Vec3 gradient(const Vec3& x) const override {
    const Vec3 p = x - c_;
    const double n = p.norm();
    return n > 0.0 ? Vec3(-p / n) : Vec3::Zero();
  }
  double exact_volume() const override { return 4.0 / 3.0 * kPi * r_ * r_ * r_; }
  std::pair<Vec3, Vec3> bounds() const override { return box_around(c_, Vec3::Constant(r_)); }

 private:
  Vec3 c_;
  double r_;
};

// Exact signed distance to an axis-aligned box: outside, the distance to the nearest point of the
// box; inside, the distance to the nearest face. q = |p| - h per axis.
class Box final : public ImplicitFunction {
 public:
  Box(const Vec3& c, const Vec3& h) : c_(c), h_(h) {}
  double value(const Vec3& x) const override {
    const Vec3 q = (x - c_).cwiseAbs() - h_;
    const double outside = q.cwiseMax(0.0).norm();
    const double inside = std::min(q.maxCoeff(), 0.0);
    return -(outside + inside);
  }
  Vec3 gradient(const Vec3& x) const override {
    const Vec3 p = x - c_;
    const Vec3 q = p.cwiseAbs() - h_;
    const Vec3 qp = q.cwiseMax(0.0);
    const double outside = qp.norm();
    Vec3 g = Vec3::Zero();
    if (outside > 0.0) {
      for (int a = 0; a < 3; ++a) g[a] = -sign_of(p[a]) * qp[a] / outside;
      return g;
    }
    int m = 0;
    q.maxCoeff(&m);
    g[m] = -sign_of(p[m]);
    return g;
  }
  double exact_volume() const override { return 8.0 * h_.prod(); }
  std::pair<Vec3, Vec3> bounds() const override { return box_around(c_, h_); }

 private:
  Vec3 c_, h_;
};

// Exact signed distance to a finite cylinder along z: the 2-D box distance in (rho, z).
class Cylinder final : public ImplicitFunction {
 public:
  Cylinder(const Vec3& c, double r, double h) : c_(c), r_(r), h_(h) {}
  double value(const Vec3& x) const override {
    const Vec3 p = x - c_;
    const double q0 = std::hypot(p.x(), p.y()) - r_;
    const double q1 = std::abs(p.z()) - h_;
    const double outside = std::hypot(std::max(q0, 0.0), std::max(q1, 0.0));
    const double inside = std::min(std::max(q0, q1), 0.0);
    return -(outside + inside);
  }
  Vec3 gradient(const Vec3& x) const override {
    const Vec3 p = x - c_;
    const double rho = std::hypot(p.x(), p.y());
    const double q0 = rho - r_;
    const double q1 = std::abs(p.z()) - h_;
    // Unit derivatives of q0 and q1 with respect to x (radial direction undefined on the axis).
    const Vec3 dq0 = rho > 0.0 ? Vec3(p.x() / rho, p.y() / rho, 0.0) : Vec3::Zero();
    const Vec3 dq1(0.0, 0.0, sign_of(p.z()));
    const double a0 = std::max(q0, 0.0), a1 = std::max(q1, 0.0);
    const double outside = std::hypot(a0, a1);
    if (outside > 0.0) return -(a0 * dq0 + a1 * dq1) / outside;
    return q0 >= q1 ? Vec3(-dq0) : Vec3(-dq1);
  }
  double exact_volume() const override { return 2.0 * kPi * r_ * r_ * h_; }
  std::pair<Vec3, Vec3> bounds() const override { return box_around(c_, Vec3(r_, r_, h_)); }

 private:
  Vec3 c_;
  double r_, h_;
};

// f = r - |(rho - R, z)|: the exact signed distance to a ring torus.
class Torus final : public ImplicitFunction {
 public:
  Torus(const Vec3& c, double major, double minor) : c_(c), major_(major), minor_(minor) {}
  double value(const Vec3& x) const override {
    const Vec3 p = x - c_;
    return minor_ - std::hypot(std::hypot(p.x(), p.y()) - major_, p.z());
  }
  Vec3 gradient(const Vec3& x) const override {
    const Vec3 p = x - c_;
    const double rho = std::hypot(p.x(), p.y());
    const double q0 = rho - major_;
    const double n = std::hypot(q0, p.z());
    if (n == 0.0) return Vec3::Zero();  // on the core circle
    // On the z axis f has a kink in x and y (it depends on rho = |(x, y)|): zero is the symmetric
    // choice there, while z keeps its exact derivative.
    const double ux = rho > 0.0 ? p.x() / rho : 0.0, uy = rho > 0.0 ? p.y() / rho : 0.0;
    return -Vec3(q0 * ux, q0 * uy, p.z()) / n;
  }
  double exact_volume() const override { return 2.0 * kPi * kPi * major_ * minor_ * minor_; }
  std::pair<Vec3, Vec3> bounds() const override {
    return box_around(c_, Vec3(major_ + minor_, major_ + minor_, minor_));
  }

 private:
  Vec3 c_;
  double major_, minor_;
};

// f = min(ro - |p|, |p| - ri): the exact signed distance to the shell.
class Shell final : public ImplicitFunction {
 public:
  Shell(const Vec3& c, double ri, double ro) : c_(c), ri_(ri), ro_(ro) {}
  double value(const Vec3& x) const override {
    const double n = (x - c_).norm();
    return std::min(ro_ - n, n - ri_);
  }
  Vec3 gradient(const Vec3& x) const override {
    const Vec3 p = x - c_;
    const double n = p.norm();
    if (n == 0.0) return Vec3::Zero();
    const Vec3 out = p / n;
    return ro_ - n <= n - ri_ ? Vec3(-out) : out;
  }
  double exact_volume() const override {
    return 4.0 / 3.0 * kPi * (ro_ * ro_ * ro_ - ri_ * ri_ * ri_);
  }
  std::pair<Vec3, Vec3> bounds() const override { return box_around(c_, Vec3::Constant(ro_)); }

 private:
  Vec3 c_;
  double ri_, ro_;
};

// Solid gyroid network g(k (x - c)) >= -t, k = 2 pi / period, with g scaled by 1/k so that f is
// in mm, intersected with a box (min with the box's exact distance).
class Gyroid final : public ImplicitFunction {
 public:
  Gyroid(const Vec3& c, const Vec3& h, double period, double t)
      : c_(c), k_(2.0 * kPi / period), t_(t), box_(c, h), h_(h) {}
  double value(const Vec3& x) const override { return std::min(gyroid(x), box_.value(x)); }
  Vec3 gradient(const Vec3& x) const override {
    if (box_.value(x) < gyroid(x)) return box_.gradient(x);
    const Vec3 s = (k_ * (x - c_)).array().sin();
    const Vec3 co = (k_ * (x - c_)).array().cos();
    // d/dX (sX cY + sY cZ + sZ cX), and likewise for Y, Z; the 1/k scale cancels the chain rule.
    return Vec3(co.x() * co.y() - s.z() * s.x(), co.y() * co.z() - s.x() * s.y(),
                co.z() * co.x() - s.y() * s.z());
  }
  // g is odd about c (g(c + d) = -g(c - d)) and the box is symmetric about c, so for t = 0 the
  // solid fills exactly half of the box.
  double exact_volume() const override { return t_ == 0.0 ? 4.0 * h_.prod() : -1.0; }
  std::pair<Vec3, Vec3> bounds() const override { return box_.bounds(); }
  // Separable: with a diagonal direction matrix, coordinate a of grid.to_physical(index) depends
  // on index a only (the products with the zero entries add zeros), so the physical coordinates
  // and the sines and cosines along each axis are tabled once per call, and a sample is three
  // products, three sums and the box's distance: the same operations on the same values as
  // value(), so the same bits.
  void sample_box(const GridGeometry& grid, const Index3& lo, const Index3& n,
                  float* out) const override {
    const Mat3& d = grid.direction;
    const bool diagonal = d(0, 1) == 0.0 && d(0, 2) == 0.0 && d(1, 0) == 0.0 &&
                          d(1, 2) == 0.0 && d(2, 0) == 0.0 && d(2, 1) == 0.0;
    if (!diagonal || n[0] <= 0 || n[1] <= 0 || n[2] <= 0) {
      ImplicitFunction::sample_box(grid, lo, n, out);
      return;
    }
    std::vector<double> coord[3], sine[3], cosine[3];
    for (int a = 0; a < 3; ++a) {
      const size_t len = static_cast<size_t>(n[static_cast<size_t>(a)]);
      coord[a].resize(len);
      sine[a].resize(len);
      cosine[a].resize(len);
      for (size_t i = 0; i < len; ++i) {
        Vec3 index = Vec3::Zero();
        index[a] = static_cast<double>(lo[static_cast<size_t>(a)] + static_cast<std::int64_t>(i));
        const double x = grid.to_physical(index)[a];
        const double u = k_ * (x - c_[a]);
        coord[a][i] = x;
        sine[a][i] = std::sin(u);
        cosine[a][i] = std::cos(u);
      }
    }
    for (std::int64_t k = 0; k < n[2]; ++k) {
      const double sz = sine[2][static_cast<size_t>(k)], cz = cosine[2][static_cast<size_t>(k)];
      for (std::int64_t j = 0; j < n[1]; ++j) {
        const double sy = sine[1][static_cast<size_t>(j)], cy = cosine[1][static_cast<size_t>(j)];
        const double sycz = sy * cz;
        for (std::int64_t i = 0; i < n[0]; ++i) {
          const size_t ii = static_cast<size_t>(i);
          const double g = (sine[0][ii] * cy + sycz + sz * cosine[0][ii] + t_) / k_;
          const Vec3 x(coord[0][ii], coord[1][static_cast<size_t>(j)],
                       coord[2][static_cast<size_t>(k)]);
          *out++ = static_cast<float>(std::min(g, box_.value(x)));
        }
      }
    }
  }

 private:
  double gyroid(const Vec3& x) const {
    const Vec3 s = (k_ * (x - c_)).array().sin();
    const Vec3 co = (k_ * (x - c_)).array().cos();
    return (s.x() * co.y() + s.y() * co.z() + s.z() * co.x() + t_) / k_;
  }
  Vec3 c_;
  double k_, t_;
  Box box_;
  Vec3 h_;
};

// ---- CSG --------------------------------------------------------------------------------------

enum class CsgOp { kUnion, kIntersection, kDifference };

class Csg final : public ImplicitFunction {
 public:
  Csg(CsgOp op, ImplicitPtr a, ImplicitPtr b) : op_(op), a_(std::move(a)), b_(std::move(b)) {
    if (!a_ || !b_) throw InputError("CSG: both operands must be non-null implicit functions");
  }
  double value(const Vec3& x) const override {
    const double fa = a_->value(x), fb = b_->value(x);
    switch (op_) {
      case CsgOp::kUnion:
        return std::max(fa, fb);
      case CsgOp::kIntersection:
        return std::min(fa, fb);
      case CsgOp::kDifference:
        break;
    }
    return std::min(fa, -fb);
  }
  Vec3 gradient(const Vec3& x) const override {
    const double fa = a_->value(x), fb = b_->value(x);
    switch (op_) {
      case CsgOp::kUnion:
        return fa >= fb ? a_->gradient(x) : b_->gradient(x);
      case CsgOp::kIntersection:
        return fa <= fb ? a_->gradient(x) : b_->gradient(x);
      case CsgOp::kDifference:
        break;
    }
    return fa <= -fb ? a_->gradient(x) : Vec3(-b_->gradient(x));
  }
  std::pair<Vec3, Vec3> bounds() const override {
    const auto ba = a_->bounds();
    const auto bb = b_->bounds();
    switch (op_) {
      case CsgOp::kUnion:
        return {ba.first.cwiseMin(bb.first), ba.second.cwiseMax(bb.second)};
      case CsgOp::kIntersection: {
        const Vec3 lo = ba.first.cwiseMax(bb.first);
        // An empty intersection keeps a degenerate box at the lower corner.
        return {lo, ba.second.cwiseMin(bb.second).cwiseMax(lo)};
      }
      case CsgOp::kDifference:
        break;
    }
    return ba;
  }

 private:
  CsgOp op_;
  ImplicitPtr a_, b_;
};

// ---- parse_implicit ---------------------------------------------------------------------------

using Params = std::map<std::string, double>;

struct ShapeSpec {
  const char* name;
  Params defaults;  // every accepted parameter with its default
  ImplicitPtr (*build)(const Params&);
};

Vec3 centre_of(const Params& p) { return Vec3(p.at("cx"), p.at("cy"), p.at("cz")); }

Params with_centre(Params p) {
  p.emplace("cx", 0.0);
  p.emplace("cy", 0.0);
  p.emplace("cz", 0.0);
  return p;
}

const std::vector<ShapeSpec>& shape_specs() {
  // Defaults fit a 64 mm box centred at the origin (all |coordinates| <= 32 mm).
  static const std::vector<ShapeSpec> specs = {
      {"sphere", with_centre({{"r", 24.0}}),
       [](const Params& p) { return make_sphere(centre_of(p), p.at("r")); }},
      {"torus", with_centre({{"R", 20.0}, {"r", 8.0}}),
       [](const Params& p) { return make_torus(centre_of(p), p.at("R"), p.at("r")); }},
      {"box", with_centre({{"hx", 20.0}, {"hy", 20.0}, {"hz", 20.0}}),
       [](const Params& p) {
         return make_box(centre_of(p), Vec3(p.at("hx"), p.at("hy"), p.at("hz")));
       }},
      {"cylinder", with_centre({{"r", 20.0}, {"hz", 24.0}}),
       [](const Params& p) { return make_cylinder(centre_of(p), p.at("r"), p.at("hz")); }},
      {"gyroid",
       with_centre({{"hx", 24.0}, {"hy", 24.0}, {"hz", 24.0}, {"period", 16.0}, {"t", 0.0}}),
       [](const Params& p) {
         return make_gyroid(centre_of(p), Vec3(p.at("hx"), p.at("hy"), p.at("hz")), p.at("period"),
                            p.at("t"));
       }},
      {"shell", with_centre({{"ri", 12.0}, {"ro", 24.0}}),
       [](const Params& p) { return make_shell(centre_of(p), p.at("ri"), p.at("ro")); }},
      {"double-torus", with_centre({{"R", 12.0}, {"r", 5.0}}),
       [](const Params& p) { return make_double_torus(centre_of(p), p.at("R"), p.at("r")); }},
      // A CSG part with sharp edges and corners: (box h & sphere rs) minus a cylinder rc along z.
      {"csg", with_centre({{"h", 20.0}, {"rs", 26.0}, {"rc", 8.0}}),
       [](const Params& p) {
         const Vec3 c = centre_of(p);
         const double h = p.at("h");
         return make_difference(
             make_intersection(make_box(c, Vec3::Constant(h)), make_sphere(c, p.at("rs"))),
             make_cylinder(c, p.at("rc"), 2.0 * h));
       }},
  };
  return specs;
}

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::string param_list(const Params& p) {
  std::string out;
  for (const auto& [k, v] : p) {
    std::ostringstream s;
    s << k << "=" << v;
    out += (out.empty() ? "" : ", ") + s.str();
  }
  return out;
}

double parse_number(const std::string& spec, const std::string& key, const std::string& text) {
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(v)) {
    throw InputError("implicit '" + spec + "': parameter " + key + " = '" + text +
                     "' is not a finite number");
  }
  return v;
}

}  // namespace

// ---- public factories -------------------------------------------------------------------------

ImplicitPtr make_sphere(const Vec3& centre, double radius) {
  require_positive("sphere", "r", radius);
  return std::make_shared<Sphere>(centre, radius);
}

ImplicitPtr make_torus(const Vec3& centre, double major_radius, double minor_radius) {
  require_positive("torus", "R", major_radius);
  require_positive("torus", "r", minor_radius);
  if (minor_radius >= major_radius) {
    std::ostringstream msg;
    msg << "torus: r = " << minor_radius << " must be smaller than R = " << major_radius
        << " (a ring torus)";
    throw InputError(msg.str());
  }
  return std::make_shared<Torus>(centre, major_radius, minor_radius);
}

ImplicitPtr make_box(const Vec3& centre, const Vec3& half_extent) {
  require_positive("box", "hx", half_extent.x());
  require_positive("box", "hy", half_extent.y());
  require_positive("box", "hz", half_extent.z());
  return std::make_shared<Box>(centre, half_extent);
}

ImplicitPtr make_cylinder(const Vec3& centre, double radius, double half_height) {
  require_positive("cylinder", "r", radius);
  require_positive("cylinder", "hz", half_height);
  return std::make_shared<Cylinder>(centre, radius, half_height);
}

ImplicitPtr make_gyroid(const Vec3& centre, const Vec3& half_extent, double period,
                        double thickness) {
  require_positive("gyroid", "hx", half_extent.x());
  require_positive("gyroid", "hy", half_extent.y());
  require_positive("gyroid", "hz", half_extent.z());
  require_positive("gyroid", "period", period);
  // |g| <= 1.5 everywhere, so |t| >= 1.5 would make the solid empty or the whole box.
  if (!(std::abs(thickness) < 1.5)) {
    std::ostringstream msg;
    msg << "gyroid: t = " << thickness << " is not accepted; it must lie in (-1.5, 1.5)";
    throw InputError(msg.str());
  }
  return std::make_shared<Gyroid>(centre, half_extent, period, thickness);
}

ImplicitPtr make_shell(const Vec3& centre, double inner_radius, double outer_radius) {
  require_positive("shell", "ri", inner_radius);
  require_positive("shell", "ro", outer_radius);
  if (inner_radius >= outer_radius) {
    std::ostringstream msg;
    msg << "shell: ri = " << inner_radius << " must be smaller than ro = " << outer_radius;
    throw InputError(msg.str());
  }
  return std::make_shared<Shell>(centre, inner_radius, outer_radius);
}

ImplicitPtr make_double_torus(const Vec3& centre, double major_radius, double minor_radius) {
  // Tube circles centred at c -/+ R e_x touch at c; the tubes fuse there while each hole (radius
  // R - r around its own centre) stays open, since it lies >= R + r from the other centre.
  const Vec3 shift(major_radius, 0.0, 0.0);
  return make_union(make_torus(centre - shift, major_radius, minor_radius),
                    make_torus(centre + shift, major_radius, minor_radius));
}

ImplicitPtr make_union(ImplicitPtr a, ImplicitPtr b) {
  return std::make_shared<Csg>(CsgOp::kUnion, std::move(a), std::move(b));
}
ImplicitPtr make_intersection(ImplicitPtr a, ImplicitPtr b) {
  return std::make_shared<Csg>(CsgOp::kIntersection, std::move(a), std::move(b));
}
ImplicitPtr make_difference(ImplicitPtr a, ImplicitPtr b) {
  return std::make_shared<Csg>(CsgOp::kDifference, std::move(a), std::move(b));
}

std::vector<std::string> implicit_names() {
  std::vector<std::string> names;
  for (const auto& s : shape_specs()) names.emplace_back(s.name);
  return names;
}

ImplicitPtr parse_implicit(const std::string& spec) {
  const size_t colon = spec.find(':');
  const std::string name = spec.substr(0, colon);
  const ShapeSpec* shape = nullptr;
  for (const auto& s : shape_specs()) {
    if (name == s.name) shape = &s;
  }
  if (shape == nullptr) {
    throw InputError("implicit '" + spec + "': unknown shape '" + name +
                     "'; known shapes: " + join_names(implicit_names()));
  }
  Params params = shape->defaults;
  if (colon != std::string::npos) {
    std::istringstream items(spec.substr(colon + 1));
    std::string item;
    while (std::getline(items, item, ',')) {
      const size_t eq = item.find('=');
      const std::string key = item.substr(0, eq);
      if (eq == std::string::npos || params.count(key) == 0) {
        throw InputError("implicit '" + spec + "': '" + item + "' is not a parameter of " + name +
                         "; accepted (with defaults): " + param_list(shape->defaults));
      }
      params[key] = parse_number(spec, key, item.substr(eq + 1));
    }
  }
  return shape->build(params);
}

GridGeometry grid_for(const ImplicitFunction& f, int resolution, int margin_voxels) {
  if (margin_voxels < 0) {
    throw InputError("grid: margin = " + std::to_string(margin_voxels) +
                     " voxels is not accepted; it must be >= 0");
  }
  if (resolution < 2 * margin_voxels + 2) {
    throw InputError("grid: resolution = " + std::to_string(resolution) +
                     " is not accepted; with a margin of " + std::to_string(margin_voxels) +
                     " voxels it must be >= " + std::to_string(2 * margin_voxels + 2));
  }
  const auto [lo, hi] = f.bounds();
  const Vec3 extent = hi - lo;
  const double longest = extent.maxCoeff();
  if (!(longest > 0.0) || !std::isfinite(longest)) {
    throw InputError("grid: the implicit function's bounds are empty or infinite");
  }
  const double h = longest / static_cast<double>(resolution - 1 - 2 * margin_voxels);
  GridGeometry g;
  g.spacing = Vec3::Constant(h);
  const Vec3 mid = 0.5 * (lo + hi);
  const std::int64_t longest_cells = resolution - 1 - 2 * margin_voxels;
  for (int a = 0; a < 3; ++a) {
    // Cells spanning the bounds (the longest axis exactly, the others rounded up), plus margins.
    const std::int64_t cells =
        extent[a] == longest
            ? longest_cells
            : static_cast<std::int64_t>(std::ceil(extent[a] / h - tol::kGridCellRounding));
    const std::int64_t n = cells + 1 + 2 * margin_voxels;
    g.dims[static_cast<size_t>(a)] = n;
    g.origin[a] = mid[a] - 0.5 * h * static_cast<double>(n - 1);
  }
  return g;
}

Volume sample_implicit(const ImplicitFunction& f, const GridGeometry& grid) {
  Volume v;
  v.geometry = grid;
  v.pixel_type = "implicit";
  v.values.resize(static_cast<size_t>(grid.sample_count()));
  const auto& d = grid.dims;
  tbb::parallel_for(
      tbb::blocked_range<std::int64_t>(0, d[2]), [&](const tbb::blocked_range<std::int64_t>& r) {
        f.sample_box(grid, Index3{0, 0, r.begin()}, Index3{d[0], d[1], r.end() - r.begin()},
                     v.values.data() + grid.flat_index(0, 0, r.begin()));
      });
  return v;
}

}  // namespace octomesh
