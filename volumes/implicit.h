// Implicit volumes evaluated exactly: f(x) in physical coordinates (mm). The solid is where
// f(x) >= iso (octomesh's sign convention: "inside" means value >= isovalue, as for images where
// the bright tissue is meshed). The built-in shapes are signed so that f > 0 inside, f = 0 on the
// surface, and |grad f| = 1 near the surface where possible (distance-like), with iso = 0.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "volumes/volume.h"

namespace octomesh {

class ImplicitFunction {
 public:
  virtual ~ImplicitFunction() = default;
  /// Value at a physical point.
  virtual double value(const Vec3& x) const = 0;
  /// Gradient at a physical point; the default is a central difference with step 1e-6 mm.
  virtual Vec3 gradient(const Vec3& x) const;
  /// Exact enclosed volume of {f >= 0} in mm^3 where known in closed form, else a negative number.
  virtual double exact_volume() const { return -1.0; }
  /// Axis-aligned box (min, max) that contains the solid, in mm.
  virtual std::pair<Vec3, Vec3> bounds() const = 0;
  /// The samples of the grid vertices of the box [lo, lo + n) of `grid` (index coordinates) into
  /// out, i fastest (n[0] n[1] n[2] floats): float(value(grid.to_physical(index))), the values
  /// point-by-point sampling gives (tests compare them exactly; a coordinate may differ in the
  /// sign of a zero). The default samples point by point; the gyroid evaluates its sines and
  /// cosines once per grid line (1-D tables along each axis) when the grid's direction matrix is
  /// diagonal. \pre n >= 0 on every axis.
  virtual void sample_box(const GridGeometry& grid, const Index3& lo, const Index3& n,
                          float* out) const;
};

using ImplicitPtr = std::shared_ptr<const ImplicitFunction>;

/// Built-in shapes. All take physical sizes in mm; centre defaults to the origin.
/// Sphere, box, cylinder, torus and shell are exact signed distances (|grad f| = 1 wherever f is
/// differentiable; the box's and cylinder's edges and corners are exact too). gradient() is exact;
/// at a point where f has no gradient and no preferred direction (a sphere's centre, a torus'
/// core circle) it returns zero; on a ridge it returns the gradient of one active side.
/// Every factory throws InputError on a size that is not positive and finite (and: torus r >= R,
/// shell ri >= ro, gyroid |t| >= 1.5).
ImplicitPtr make_sphere(const Vec3& centre, double radius);
/// Torus around the z axis: major radius R (centre to tube centre), minor radius r.
ImplicitPtr make_torus(const Vec3& centre, double major_radius, double minor_radius);
/// Axis-aligned box with the given half-extents.
ImplicitPtr make_box(const Vec3& centre, const Vec3& half_extent);
/// Finite cylinder along z: radius and half-height.
ImplicitPtr make_cylinder(const Vec3& centre, double radius, double half_height);
/// Gyroid sin x cos y + sin y cos z + sin z cos x >= -thickness ... clipped to a box; `period`
/// in mm is the length of one cell of the triply periodic surface. f = min((g + t) / k, box
/// distance) with k = 2 pi / period, so f is in mm (|grad| <= 1.5). exact_volume() is half the
/// box when thickness = 0 (g is odd about the centre), else unknown.
ImplicitPtr make_gyroid(const Vec3& centre, const Vec3& half_extent, double period,
                        double thickness);
/// Two nested spheres: the shell between radii inner < outer. For interval-volume meshing the
/// shell is also the region between the isosurfaces of |x - c| at the two radii.
ImplicitPtr make_shell(const Vec3& centre, double inner_radius, double outer_radius);
/// A double torus (genus 2): two tori side by side along x, fused: centres c -/+ R e_x, so the
/// tube circles touch at c. Bounds x in c.x +- (2R + r). No closed-form volume.
ImplicitPtr make_double_torus(const Vec3& centre, double major_radius, double minor_radius);

/// CSG on the {f >= 0} solids (min / max of the functions, which keeps them exact in sign).
/// union = max(a, b), intersection = min(a, b), difference = min(a, -b); bounds: hull, overlap,
/// a's bounds. Throws InputError on a null operand.
ImplicitPtr make_union(ImplicitPtr a, ImplicitPtr b);
ImplicitPtr make_intersection(ImplicitPtr a, ImplicitPtr b);
ImplicitPtr make_difference(ImplicitPtr a, ImplicitPtr b);

/// Parses a shape name with optional parameters, e.g. "sphere", "sphere:r=20", "torus:R=20,r=8",
/// "box:hx=10,hy=10,hz=10", "gyroid", "shell:ri=10,ro=20", "double-torus". Default sizes fit in
/// a 64 mm box centred at the origin. Throws InputError listing the known names on a bad spec.
/// Shapes and defaults (mm; every shape also takes cx, cy, cz = 0):
///   sphere r=24 | torus R=20 r=8 | box hx=hy=hz=20 | cylinder r=20 hz=24 (half height) |
///   gyroid hx=hy=hz=24 period=16 t=0 | shell ri=12 ro=24 | double-torus R=12 r=5 |
///   csg h=20 rs=26 rc=8: (box of half-size h & sphere rs) minus a z cylinder of radius rc.
/// An unknown parameter or a value that is not a number is an InputError naming the accepted
/// parameters with their defaults.
ImplicitPtr parse_implicit(const std::string& spec);
/// The names parse_implicit knows.
std::vector<std::string> implicit_names();

/// A grid covering `f.bounds()` grown by `margin_voxels` on every side with `resolution` samples
/// along the longest axis (isotropic spacing).
/// The `resolution` samples include the margins: spacing = longest extent / (resolution - 1 -
/// 2 margin); the other axes get enough cells to cover their extent (rounded up), centred on the
/// bounds. Direction is the identity. Throws InputError when margin < 0 or resolution <
/// 2 margin + 2.
GridGeometry grid_for(const ImplicitFunction& f, int resolution, int margin_voxels = 2);

/// Samples f at every grid vertex into a dense float Volume (pixel_type "implicit"); TBB parallel
/// over z slices (f.sample_box per slice), the same result for any thread count.
Volume sample_implicit(const ImplicitFunction& f, const GridGeometry& grid);

}  // namespace octomesh
