#include "mesh/obj_io.h"

#include <array>
#include <cstdint>
#include <limits>

#include "mesh/format_util.h"
#include "mesh/mesh_utils.h"

namespace octomesh {
namespace {

template <int N>
void append_faces(std::string& out, io::OutputFile& file, const CellBlock<N>& block,
                  bool with_materials, std::int32_t& current, bool& started) {
  for (size_t i = 0; i < block.size(); ++i) {
    const std::int32_t m = block.material_of(i);
    if (with_materials && (!started || m != current)) {
      out += "usemtl material_";
      io::append_int(out, m);
      out += '\n';
      current = m;
      started = true;
    }
    out += 'f';
    for (std::int32_t v : block.cells[i]) {
      out += ' ';
      io::append_int(out, v + 1);
    }
    out += '\n';
    io::flush_when_full(out, file);
  }
}

/// Material of a usemtl name: the id in "material_<id>", else 0.
std::int32_t material_of_name(std::string_view name) {
  const std::string_view prefix = "material_";
  if (name.size() <= prefix.size() || name.substr(0, prefix.size()) != prefix) return 0;
  const std::string digits(name.substr(prefix.size()));
  try {
    size_t used = 0;
    const long long m = std::stoll(digits, &used);
    if (used != digits.size() || m < std::numeric_limits<std::int32_t>::min() ||
        m > std::numeric_limits<std::int32_t>::max()) {
      return 0;
    }
    return static_cast<std::int32_t>(m);
  } catch (const std::exception&) {
    return 0;
  }
}

/// OBJ statements that carry nothing octomesh reads (texture and normal data, groups, free-form
/// geometry, display attributes); anything else is not OBJ.
bool is_ignored_statement(std::string_view key) {
  static const char* const kIgnored[] = {
      "vt",       "vn",       "vp",     "l",          "p",         "g",     "o",     "s",
      "mg",       "mtllib",   "usemap", "maplib",     "cstype",    "deg",   "bmat",  "step",
      "curv",     "curv2",    "surf",   "parm",       "trim",      "hole",  "scrv",  "sp",
      "end",      "con",      "lod",    "shadow_obj", "trace_obj", "ctech", "stech", "bevel",
      "c_interp", "d_interp", "call",   "csh"};
  for (const char* k : kIgnored) {
    if (key == k) return true;
  }
  return false;
}

}  // namespace

void write_obj(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  write_surface(mesh, "OBJ", path, write_obj_surface);
}

void write_obj_surface(const Mesh& mesh, const std::string& path) {
  io::OutputFile file(path);
  std::string out = "# written by octomesh: " + std::to_string(mesh.points.size()) + " vertices, " +
                    std::to_string(mesh.tris.size()) + " triangles, " +
                    std::to_string(mesh.quads.size()) + " quads\n";
  for (const Vec3& p : mesh.points) {
    out += "v ";
    io::append_xyz(out, p.x(), p.y(), p.z());
    out += '\n';
    io::flush_when_full(out, file);
  }
  bool with_materials = false;
  for (size_t i = 0; i < mesh.tris.size() && !with_materials; ++i) {
    with_materials = mesh.tris.material_of(i) != 0;
  }
  for (size_t i = 0; i < mesh.quads.size() && !with_materials; ++i) {
    with_materials = mesh.quads.material_of(i) != 0;
  }
  std::int32_t current = 0;
  bool started = false;
  append_faces(out, file, mesh.tris, with_materials, current, started);
  append_faces(out, file, mesh.quads, with_materials, current, started);
  file.write(out);
  file.close();
}

Mesh read_obj(const std::string& path) {
  const std::string text = io::read_file(path);
  io::TextCursor in(path, text, '#');
  Mesh mesh;
  std::int32_t material = 0;
  std::string_view key;
  std::array<std::int32_t, 4> corners;
  while (in.next(key)) {
    if (key == "v") {
      Vec3 p;
      for (int k = 0; k < 3; ++k) p[k] = in.need_double_on_line("a vertex coordinate");
      mesh.points.push_back(p);
      in.rest_of_line();
    } else if (key == "f") {
      size_t n = 0;
      std::string_view corner;
      while (in.next_on_line(corner)) {
        const std::string_view index = corner.substr(0, corner.find('/'));
        long long v = in.to_int(index, "a vertex index");
        const long long count = static_cast<long long>(mesh.points.size());
        if (v < 0) v = count + v + 1;  // relative: -1 is the last vertex so far
        if (v < 1 || v > count) {
          in.fail("face corner " + std::string(corner) + " references vertex " + std::to_string(v) +
                  " (expected 1 to " + std::to_string(count) + ")");
        }
        if (n < 4) corners[n] = static_cast<std::int32_t>(v - 1);
        ++n;
      }
      if (n == 3) {
        mesh.tris.add({corners[0], corners[1], corners[2]}, material);
      } else if (n == 4) {
        mesh.quads.add(corners, material);
      } else {
        in.fail("a face of " + std::to_string(n) +
                " corners (octomesh reads faces of 3 or 4 corners)");
      }
    } else if (key == "usemtl") {
      material = material_of_name(in.rest_of_line());
    } else if (is_ignored_statement(key)) {
      in.rest_of_line();
    } else {
      in.fail("'" + std::string(key) + "' is not an OBJ statement (expected v, f, usemtl, ...)");
    }
  }
  return mesh;
}

}  // namespace octomesh
