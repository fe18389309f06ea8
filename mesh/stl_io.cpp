#include "mesh/stl_io.h"

#include <Eigen/Geometry>
#include <array>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <unordered_map>

#include "mesh/format_util.h"
#include "mesh/mesh_utils.h"

namespace octomesh {
namespace {

constexpr size_t kHeaderBytes = 80;
constexpr size_t kTriangleBytes = 50;  // normal, 3 corners (12 floats), uint16 attribute

using FloatKey = std::array<std::uint32_t, 3>;

struct FloatKeyHash {
  size_t operator()(const FloatKey& k) const {
    std::uint64_t h = 1469598103934665603ull;
    for (std::uint32_t v : k) h = (h ^ v) * 1099511628211ull;
    return static_cast<size_t>(h ^ (h >> 29));
  }
};

/// Merges corners by exact float equality (+0 == -0, as float comparison says).
class CornerMerger {
 public:
  explicit CornerMerger(Mesh& mesh) : mesh_(mesh) {}
  std::int32_t index(const std::array<float, 3>& p) {
    FloatKey key;
    for (int k = 0; k < 3; ++k) {
      const float v = p[static_cast<size_t>(k)] == 0.0f ? 0.0f : p[static_cast<size_t>(k)];
      std::memcpy(&key[static_cast<size_t>(k)], &v, sizeof(float));
    }
    const auto inserted = map_.emplace(key, static_cast<std::int32_t>(mesh_.points.size()));
    if (inserted.second) mesh_.points.emplace_back(p[0], p[1], p[2]);
    return inserted.first->second;
  }

 private:
  Mesh& mesh_;
  std::unordered_map<FloatKey, std::int32_t, FloatKeyHash> map_;
};

void put_triangle(std::string& out, const Mesh& mesh, std::int32_t a, std::int32_t b,
                  std::int32_t c) {
  const Vec3& pa = mesh.points[static_cast<size_t>(a)];
  const Vec3& pb = mesh.points[static_cast<size_t>(b)];
  const Vec3& pc = mesh.points[static_cast<size_t>(c)];
  Vec3 n = (pb - pa).cross(pc - pa);
  const double len = n.norm();
  n = len > 0 ? Vec3(n / len) : Vec3::Zero();
  float values[12];
  for (int k = 0; k < 3; ++k) {
    values[k] = static_cast<float>(n[k]);
    values[3 + k] = static_cast<float>(pa[k]);
    values[6 + k] = static_cast<float>(pb[k]);
    values[9 + k] = static_cast<float>(pc[k]);
  }
  out.append(reinterpret_cast<const char*>(values), sizeof(values));
  out.append(2, '\0');
}

Mesh read_binary(const std::string& path, const std::string& data, std::uint32_t count) {
  Mesh mesh;
  CornerMerger merger(mesh);
  mesh.tris.cells.reserve(count);
  const char* p = data.data() + kHeaderBytes + 4;
  for (std::uint32_t t = 0; t < count; ++t, p += kTriangleBytes) {
    float v[12];
    std::memcpy(v, p, sizeof(v));
    std::array<std::int32_t, 3> tri;
    for (int c = 0; c < 3; ++c) {
      tri[static_cast<size_t>(c)] = merger.index({v[3 + 3 * c], v[4 + 3 * c], v[5 + 3 * c]});
    }
    mesh.tris.add(tri);
  }
  return mesh;
}

float need_float(io::TextCursor& in, const char* what) {
  const std::string_view token = in.need(what);
  float value = 0;
  const auto result = std::from_chars(token.data(), token.data() + token.size(), value);
  if (result.ec != std::errc() || result.ptr != token.data() + token.size()) {
    value = static_cast<float>(in.to_double(token, what));
  }
  return value;
}

void expect(io::TextCursor& in, std::string_view want) {
  const std::string_view got = in.need(std::string(want).c_str());
  if (got != want) {
    in.fail("found '" + std::string(got) + "', expected '" + std::string(want) + "'");
  }
}

Mesh read_ascii(const std::string& path, const std::string& data) {
  Mesh mesh;
  CornerMerger merger(mesh);
  io::TextCursor in(path, data);
  std::string_view token;
  bool in_solid = false;
  while (in.next(token)) {
    if (token == "solid") {
      if (in_solid) in.fail("'solid' inside a solid (expected 'endsolid')");
      in.rest_of_line();
      in_solid = true;
    } else if (token == "endsolid") {
      if (!in_solid) in.fail("'endsolid' without 'solid'");
      in.rest_of_line();
      in_solid = false;
    } else if (token == "facet") {
      if (!in_solid) in.fail("'facet' outside a solid");
      expect(in, "normal");
      for (int k = 0; k < 3; ++k) need_float(in, "a normal component");
      expect(in, "outer");
      expect(in, "loop");
      std::array<std::int32_t, 3> tri;
      for (int c = 0; c < 3; ++c) {
        expect(in, "vertex");
        std::array<float, 3> p;
        for (float& v : p) v = need_float(in, "a vertex coordinate");
        tri[static_cast<size_t>(c)] = merger.index(p);
      }
      const std::string_view end = in.need("'endloop'");
      if (end == "vertex") in.fail("a facet with more than 3 vertices (STL holds triangles)");
      if (end != "endloop") in.fail("found '" + std::string(end) + "', expected 'endloop'");
      expect(in, "endfacet");
      mesh.tris.add(tri);
    } else {
      in.fail("found '" + std::string(token) + "', expected 'facet' or 'endsolid'");
    }
  }
  if (in_solid) in.fail("unexpected end of file: no 'endsolid' (truncated file?)");
  return mesh;
}

}  // namespace

void write_stl(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  write_surface(mesh, "STL", path, write_stl_surface);
}

void write_stl_surface(const Mesh& mesh, const std::string& path) {
  const std::uint64_t count = mesh.tris.size() + 2 * mesh.quads.size();
  if (count > 0xffffffffull) {
    throw InputError("'" + path + "': " + std::to_string(count) +
                     " triangles do not fit in binary STL (at most 4294967295)");
  }
  io::OutputFile file(path);
  std::string out(kHeaderBytes, ' ');
  const std::string title = "octomesh binary STL";
  out.replace(0, title.size(), title);
  const std::uint32_t n = static_cast<std::uint32_t>(count);
  out.append(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : mesh.tris.cells) {
    put_triangle(out, mesh, t[0], t[1], t[2]);
    io::flush_when_full(out, file);
  }
  for (const auto& q : mesh.quads.cells) {
    put_triangle(out, mesh, q[0], q[1], q[2]);
    put_triangle(out, mesh, q[0], q[2], q[3]);
    io::flush_when_full(out, file);
  }
  file.write(out);
  file.close();
}

Mesh read_stl(const std::string& path) {
  const std::string data = io::read_file(path);
  if (data.size() >= kHeaderBytes + 4) {
    std::uint32_t count = 0;
    std::memcpy(&count, data.data() + kHeaderBytes, 4);
    if (data.size() == kHeaderBytes + 4 + kTriangleBytes * static_cast<std::uint64_t>(count)) {
      return read_binary(path, data, count);
    }
  }
  if (data.compare(0, 5, "solid") == 0) {
    size_t pos = 5;
    while (pos < data.size() && data[pos] != '\n') ++pos;
    // A binary file whose header starts with "solid" but whose size is wrong is truncated.
    if (data.find("facet", pos) != std::string::npos ||
        data.find("endsolid") != std::string::npos) {
      return read_ascii(path, data);
    }
  }
  if (data.size() < kHeaderBytes + 4) {
    throw InputError("'" + path + "': truncated STL: " + std::to_string(data.size()) +
                     " bytes, less than the 84-byte binary header, and not ASCII STL");
  }
  std::uint32_t count = 0;
  std::memcpy(&count, data.data() + kHeaderBytes, 4);
  throw InputError("'" + path + "': truncated or corrupt binary STL: the header announces " +
                   std::to_string(count) + " triangles (" +
                   std::to_string(kHeaderBytes + 4 + kTriangleBytes * std::uint64_t{count}) +
                   " bytes) but the file has " + std::to_string(data.size()) + " bytes");
}

}  // namespace octomesh
