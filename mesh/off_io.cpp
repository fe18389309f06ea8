#include "mesh/off_io.h"

#include <array>
#include <cstdint>
#include <limits>

#include "mesh/format_util.h"
#include "mesh/mesh_utils.h"

namespace octomesh {
namespace {

template <int N>
void append_faces(std::string& out, io::OutputFile& file, const CellBlock<N>& block) {
  for (const auto& cell : block.cells) {
    io::append_int(out, N);
    for (std::int32_t v : cell) {
      out += ' ';
      io::append_int(out, v);
    }
    out += '\n';
    io::flush_when_full(out, file);
  }
}

}  // namespace

void write_off(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  write_surface(mesh, "OFF", path, write_off_surface);
}

void write_off_surface(const Mesh& mesh, const std::string& path) {
  io::OutputFile file(path);
  std::string out = "OFF\n" + std::to_string(mesh.points.size()) + " " +
                    std::to_string(mesh.tris.size() + mesh.quads.size()) + " 0\n";
  for (const Vec3& p : mesh.points) {
    io::append_xyz(out, p.x(), p.y(), p.z());
    out += '\n';
    io::flush_when_full(out, file);
  }
  append_faces(out, file, mesh.tris);
  append_faces(out, file, mesh.quads);
  file.write(out);
  file.close();
}

Mesh read_off(const std::string& path) {
  const std::string text = io::read_file(path);
  io::TextCursor in(path, text, '#');
  std::string_view token;
  if (!in.next(token) || token != "OFF") {
    in.fail("not an OFF file: expected 'OFF' at the start (COFF, NOFF and 4OFF are not read)");
  }
  const long long nv = in.need_int("the number of vertices");
  const long long nf = in.need_int("the number of faces");
  in.need_int("the number of edges");
  if (nv < 0 || nf < 0 || nv > std::numeric_limits<std::int32_t>::max()) {
    in.fail("bad counts " + std::to_string(nv) + " vertices, " + std::to_string(nf) + " faces");
  }
  in.rest_of_line();
  Mesh mesh;
  mesh.points.resize(static_cast<size_t>(nv));
  for (Vec3& p : mesh.points) {
    p[0] = in.need_double("a vertex coordinate");
    p[1] = in.need_double_on_line("a vertex coordinate");
    p[2] = in.need_double_on_line("a vertex coordinate");
    in.rest_of_line();
  }
  for (long long f = 0; f < nf; ++f) {
    const long long n = in.need_int("a face's corner count");
    if (n != 3 && n != 4) {
      in.fail("face " + std::to_string(f) + " has " + std::to_string(n) +
              " corners (octomesh reads faces of 3 or 4 corners)");
    }
    std::array<std::int32_t, 4> c;
    for (long long k = 0; k < n; ++k) {
      const long long v = in.need_int_on_line("a vertex index");
      if (v < 0 || v >= nv) {
        in.fail("face " + std::to_string(f) + " references vertex " + std::to_string(v) +
                " (expected 0 to " + std::to_string(nv - 1) + ")");
      }
      c[static_cast<size_t>(k)] = static_cast<std::int32_t>(v);
    }
    in.rest_of_line();
    if (n == 3) {
      mesh.tris.add({c[0], c[1], c[2]});
    } else {
      mesh.quads.add(c);
    }
  }
  return mesh;
}

}  // namespace octomesh
