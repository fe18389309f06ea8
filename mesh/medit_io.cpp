#include "mesh/medit_io.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <limits>
#include <map>
#include <string_view>

#include "mesh/format_util.h"
#include "mesh/mesh_utils.h"

namespace octomesh {
namespace {

template <int N>
void append_cells(std::string& out, io::OutputFile& file, const CellBlock<N>& block,
                  const char* keyword) {
  if (block.empty()) return;
  out += keyword;
  out += '\n';
  io::append_int(out, static_cast<long long>(block.size()));
  out += '\n';
  for (size_t i = 0; i < block.size(); ++i) {
    for (std::int32_t v : block.cells[i]) {
      io::append_int(out, v + 1);
      out += ' ';
    }
    io::append_int(out, block.material_of(i));
    out += '\n';
    io::flush_when_full(out, file);
  }
}

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

/// Numbers per entry of the keywords that are skipped (the dimension is added for Normals and
/// Tangents).
const std::map<std::string, int>& skipped_keywords() {
  static const std::map<std::string, int> kSkipped = {
      {"edges", 3},
      {"corners", 1},
      {"ridges", 1},
      {"requiredvertices", 1},
      {"requirededges", 1},
      {"requiredtriangles", 1},
      {"requiredquadrilaterals", 1},
      {"requiredtetrahedra", 1},
      {"requiredhexahedra", 1},
      {"normalatvertices", 2},
      {"normalattrianglevertices", 3},
      {"normalatquadrilateralvertices", 3},
      {"tangentatedgevertices", 3},
      {"tangentatvertices", 2},
  };
  return kSkipped;
}

long long need_count(io::TextCursor& in, const std::string& keyword) {
  const std::string what = "the number of " + keyword;
  const long long n = in.need_int(what.c_str());
  if (n < 0 || n > std::numeric_limits<std::int32_t>::max()) {
    in.fail("bad count " + std::to_string(n) + " for " + keyword);
  }
  return n;
}

template <int N>
void read_cells(io::TextCursor& in, const std::string& keyword, CellBlock<N>& block,
                size_t point_count) {
  const long long n = need_count(in, keyword);
  block.cells.reserve(block.cells.size() + static_cast<size_t>(n));
  for (long long i = 0; i < n; ++i) {
    std::array<std::int32_t, N> cell;
    for (int k = 0; k < N; ++k) {
      const long long v = in.need_int("a vertex index");
      if (v < 1 || static_cast<size_t>(v) > point_count) {
        in.fail(keyword + " " + std::to_string(i + 1) + " references vertex " + std::to_string(v) +
                " (expected 1 to " + std::to_string(point_count) + ")");
      }
      cell[static_cast<size_t>(k)] = static_cast<std::int32_t>(v - 1);
    }
    const long long ref = in.need_int("an element reference");
    block.add(cell, static_cast<std::int32_t>(ref));
  }
}

}  // namespace

void write_medit(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  io::OutputFile file(path);
  std::string out;
  out.reserve(1 << 20);
  out += "MeshVersionFormatted 2\n\nDimension 3\n\nVertices\n";
  io::append_int(out, static_cast<long long>(mesh.points.size()));
  out += '\n';
  for (const Vec3& p : mesh.points) {
    io::append_xyz(out, p.x(), p.y(), p.z());
    out += " 0\n";
    io::flush_when_full(out, file);
  }
  append_cells(out, file, mesh.tris, "\nTriangles");
  append_cells(out, file, mesh.quads, "\nQuadrilaterals");
  append_cells(out, file, mesh.tets, "\nTetrahedra");
  append_cells(out, file, mesh.hexes, "\nHexahedra");
  out += "\nEnd\n";
  file.write(out);
  file.close();
}

Mesh read_medit(const std::string& path) {
  const std::string text = io::read_file(path);
  io::TextCursor in(path, text, '#');
  Mesh mesh;
  std::string_view token;
  if (!in.next(token) || lower(token) != "meshversionformatted") {
    in.fail("not a Medit .mesh file: expected 'MeshVersionFormatted' at the start");
  }
  const long long version = in.need_int("the mesh version");
  if (version < 1 || version > 4) {
    in.fail("MeshVersionFormatted " + std::to_string(version) + " is not supported (1 to 4)");
  }
  int dim = 3;
  bool ended = false;
  bool have_vertices = false;
  while (!ended && in.next(token)) {
    const std::string key = lower(token);
    if (key == "end") {
      ended = true;
    } else if (key == "dimension") {
      dim = static_cast<int>(in.need_int("the dimension"));
      if (dim != 2 && dim != 3) {
        in.fail("Dimension " + std::to_string(dim) + " is not supported (2 or 3)");
      }
    } else if (key == "vertices") {
      if (have_vertices) in.fail("a second Vertices section");
      const long long n = need_count(in, "Vertices");
      mesh.points.resize(static_cast<size_t>(n), Vec3::Zero());
      for (Vec3& p : mesh.points) {
        for (int k = 0; k < dim; ++k) p[k] = in.need_double("a vertex coordinate");
        in.need_int("a vertex reference");
      }
      have_vertices = true;
    } else if (key == "triangles") {
      read_cells(in, "Triangles", mesh.tris, mesh.points.size());
    } else if (key == "quadrilaterals") {
      read_cells(in, "Quadrilaterals", mesh.quads, mesh.points.size());
    } else if (key == "tetrahedra") {
      read_cells(in, "Tetrahedra", mesh.tets, mesh.points.size());
    } else if (key == "hexahedra") {
      read_cells(in, "Hexahedra", mesh.hexes, mesh.points.size());
    } else if (skipped_keywords().count(key) > 0) {
      const long long n = need_count(in, std::string(token));
      const long long per = skipped_keywords().at(key);
      for (long long i = 0; i < n * per; ++i) in.need(("an entry of " + key).c_str());
    } else if (key == "normals" || key == "tangents") {
      const long long n = need_count(in, std::string(token));
      for (long long i = 0; i < n * dim; ++i) in.need_double("a vector component");
    } else if (key == "prisms" || key == "pyramids" || key.find("p2") != std::string::npos ||
               key.find("q2") != std::string::npos) {
      in.fail("keyword '" + std::string(token) +
              "' holds elements octomesh does not support (it reads Triangles, "
              "Quadrilaterals, Tetrahedra and Hexahedra)");
    } else {
      in.fail("unknown keyword '" + std::string(token) +
              "' (expected Dimension, Vertices, Triangles, Quadrilaterals, Tetrahedra, "
              "Hexahedra, Edges, Corners, Ridges, Required*, Normals, Tangents or End)");
    }
  }
  if (!ended) in.fail("unexpected end of file: no 'End' keyword (truncated file?)");
  return mesh;
}

}  // namespace octomesh
