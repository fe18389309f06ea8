#include "mesh/ply_io.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <map>
#include <vector>

#include "mesh/format_util.h"
#include "mesh/mesh_utils.h"

namespace octomesh {
namespace {

enum class Scalar { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool parse_scalar(std::string_view name, Scalar& out) {
  static const std::map<std::string_view, Scalar> kNames = {
      {"char", Scalar::kInt8},       {"int8", Scalar::kInt8},       {"uchar", Scalar::kUint8},
      {"uint8", Scalar::kUint8},     {"short", Scalar::kInt16},     {"int16", Scalar::kInt16},
      {"ushort", Scalar::kUint16},   {"uint16", Scalar::kUint16},   {"int", Scalar::kInt32},
      {"int32", Scalar::kInt32},     {"uint", Scalar::kUint32},     {"uint32", Scalar::kUint32},
      {"float", Scalar::kFloat32},   {"float32", Scalar::kFloat32}, {"double", Scalar::kFloat64},
      {"float64", Scalar::kFloat64},
  };
  const auto it = kNames.find(name);
  if (it == kNames.end()) return false;
  out = it->second;
  return true;
}

struct Property {
  std::string name;
  bool is_list = false;
  Scalar count_type = Scalar::kUint8;
  Scalar type = Scalar::kFloat32;
};

struct Element {
  std::string name;
  long long count = 0;
  std::vector<Property> properties;
};

enum class Encoding { kAscii, kLittle, kBig };

/// Reads one value of the body, ASCII or binary, as a double (exact for every PLY integer type).
class BodyReader {
 public:
  BodyReader(const std::string& path, const std::string& data, size_t body, Encoding encoding)
      : encoding_(encoding),
        text_(path, std::string_view(data).substr(body), '\0', "",
              1 + static_cast<size_t>(std::count(data.begin(), data.begin() + body, '\n'))),
        bytes_(path, data, (encoding == Encoding::kBig) == io::host_is_little_endian()) {
    bytes_.seek(body, "the PLY body");
  }

  double value(Scalar type, const char* what) {
    if (encoding_ == Encoding::kAscii) return text_.need_double(what);
    switch (type) {
      case Scalar::kInt8:
        return bytes_.get<std::int8_t>(what);
      case Scalar::kUint8:
        return bytes_.get<std::uint8_t>(what);
      case Scalar::kInt16:
        return bytes_.get<std::int16_t>(what);
      case Scalar::kUint16:
        return bytes_.get<std::uint16_t>(what);
      case Scalar::kInt32:
        return bytes_.get<std::int32_t>(what);
      case Scalar::kUint32:
        return bytes_.get<std::uint32_t>(what);
      case Scalar::kFloat32:
        return bytes_.get<float>(what);
      case Scalar::kFloat64:
        return bytes_.get<double>(what);
    }
    return 0;
  }

  long long integer(Scalar type, const char* what) {
    if (encoding_ == Encoding::kAscii) return text_.need_int(what);
    return static_cast<long long>(value(type, what));
  }

  [[noreturn]] void fail(const std::string& what) {
    if (encoding_ == Encoding::kAscii) text_.fail(what);
    bytes_.fail(what + " (at byte " + std::to_string(bytes_.pos()) + ")");
  }

 private:
  Encoding encoding_;
  io::TextCursor text_;
  io::ByteCursor bytes_;
};

template <typename T>
void put(std::string& out, T value) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  if (!io::host_is_little_endian()) {
    for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  out.append(b, sizeof(T));
}

template <int N>
void put_faces(std::string& out, io::OutputFile& file, const CellBlock<N>& block) {
  for (size_t i = 0; i < block.size(); ++i) {
    put<std::uint8_t>(out, N);
    for (std::int32_t v : block.cells[i]) put<std::int32_t>(out, v);
    put<std::int32_t>(out, block.material_of(i));
    io::flush_when_full(out, file);
  }
}

}  // namespace

void write_ply(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  write_surface(mesh, "PLY", path, write_ply_surface);
}

void write_ply_surface(const Mesh& mesh, const std::string& path) {
  io::OutputFile file(path);
  std::string out;
  out += "ply\nformat binary_little_endian 1.0\ncomment written by octomesh\n";
  out += "element vertex " + std::to_string(mesh.points.size()) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  out += "element face " + std::to_string(mesh.tris.size() + mesh.quads.size()) + "\n";
  out += "property list uchar int vertex_indices\nproperty int material\nend_header\n";
  for (const Vec3& p : mesh.points) {
    put<double>(out, p.x());
    put<double>(out, p.y());
    put<double>(out, p.z());
    io::flush_when_full(out, file);
  }
  put_faces(out, file, mesh.tris);
  put_faces(out, file, mesh.quads);
  file.write(out);
  file.close();
}

Mesh read_ply(const std::string& path) {
  const std::string data = io::read_file(path);
  const size_t header_end = data.find("end_header");
  if (data.compare(0, 3, "ply") != 0) {
    throw InputError("'" + path + "': not a PLY file (expected 'ply' at the start)");
  }
  if (header_end == std::string::npos) {
    throw InputError("'" + path + "': truncated PLY: no 'end_header'");
  }
  size_t body = data.find('\n', header_end);
  body = body == std::string::npos ? data.size() : body + 1;

  // Header.
  io::TextCursor header(path, std::string_view(data).substr(0, header_end + 10));
  std::vector<Element> elements;
  Encoding encoding = Encoding::kAscii;
  bool have_format = false;
  std::string_view line;
  header.next_line(line);  // "ply"
  while (header.next_line(line)) {
    io::TextCursor words(path, line);
    std::string_view word;
    if (!words.next(word)) continue;
    if (word == "comment" || word == "obj_info" || word == "end_header") continue;
    if (word == "format") {
      std::string_view f;
      if (!words.next(f)) header.fail("'format' without an encoding");
      if (f == "ascii") {
        encoding = Encoding::kAscii;
      } else if (f == "binary_little_endian") {
        encoding = Encoding::kLittle;
      } else if (f == "binary_big_endian") {
        encoding = Encoding::kBig;
      } else {
        header.fail("format '" + std::string(f) +
                    "' (expected ascii, binary_little_endian or binary_big_endian)");
      }
      have_format = true;
    } else if (word == "element") {
      Element e;
      std::string_view name;
      std::string_view count;
      if (!words.next(name) || !words.next(count))
        header.fail("'element' needs a name and a count");
      e.name = std::string(name);
      e.count = header.to_int(count, "an element count");
      if (e.count < 0) header.fail("negative element count");
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) header.fail("'property' before any 'element'");
      Property p;
      std::string_view t;
      if (!words.next(t)) header.fail("'property' without a type");
      if (t == "list") {
        p.is_list = true;
        std::string_view ct;
        if (!words.next(ct) || !parse_scalar(ct, p.count_type) || !words.next(t)) {
          header.fail("bad list property (expected 'property list <count type> <type> <name>')");
        }
      }
      if (!parse_scalar(t, p.type)) header.fail("unknown property type '" + std::string(t) + "'");
      std::string_view name;
      if (!words.next(name)) header.fail("'property' without a name");
      p.name = std::string(name);
      elements.back().properties.push_back(p);
    } else {
      header.fail("unknown header line '" + std::string(line) + "'");
    }
  }
  if (!have_format) header.fail("no 'format' line");

  // Body.
  Mesh mesh;
  BodyReader in(path, data, body, encoding);
  std::vector<double> values;
  std::vector<long long> corners;
  for (const Element& e : elements) {
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    int xyz[3] = {-1, -1, -1};
    int list = -1;
    int material = -1;
    for (size_t k = 0; k < e.properties.size(); ++k) {
      const Property& p = e.properties[k];
      if (is_vertex && !p.is_list && (p.name == "x" || p.name == "y" || p.name == "z")) {
        xyz[p.name[0] - 'x'] = static_cast<int>(k);
      }
      if (is_face && p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
        list = static_cast<int>(k);
      }
      if (is_face && !p.is_list && p.name == "material") material = static_cast<int>(k);
    }
    if (is_vertex && (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0)) {
      throw InputError("'" + path + "': element vertex lacks property x, y or z");
    }
    if (is_face && list < 0) {
      throw InputError("'" + path + "': element face lacks the list property vertex_indices");
    }
    if (is_vertex) mesh.points.reserve(static_cast<size_t>(e.count));
    values.assign(e.properties.size(), 0.0);
    for (long long i = 0; i < e.count; ++i) {
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const Property& p = e.properties[k];
        if (!p.is_list) {
          values[k] = in.value(p.type, "a property value");
          continue;
        }
        const long long n = in.integer(p.count_type, "a list length");
        if (n < 0) in.fail("negative list length " + std::to_string(n));
        const bool keep = static_cast<int>(k) == list;
        if (keep) corners.clear();
        for (long long c = 0; c < n; ++c) {
          const long long v = in.integer(p.type, "a list entry");
          if (keep) corners.push_back(v);
        }
      }
      if (is_vertex) mesh.points.emplace_back(values[xyz[0]], values[xyz[1]], values[xyz[2]]);
      if (!is_face) continue;
      for (long long v : corners) {
        if (v < 0 || static_cast<size_t>(v) >= mesh.points.size()) {
          in.fail("face " + std::to_string(i) + " references vertex " + std::to_string(v) +
                  " (expected 0 to " + std::to_string(mesh.points.size()) + " - 1)");
        }
      }
      const std::int32_t m = material >= 0 ? static_cast<std::int32_t>(values[material]) : 0;
      if (corners.size() == 3) {
        mesh.tris.add({static_cast<std::int32_t>(corners[0]), static_cast<std::int32_t>(corners[1]),
                       static_cast<std::int32_t>(corners[2])},
                      m);
      } else if (corners.size() == 4) {
        mesh.quads.add(
            {static_cast<std::int32_t>(corners[0]), static_cast<std::int32_t>(corners[1]),
             static_cast<std::int32_t>(corners[2]), static_cast<std::int32_t>(corners[3])},
            m);
      } else {
        in.fail("face " + std::to_string(i) + " has " + std::to_string(corners.size()) +
                " corners (octomesh reads faces of 3 or 4 corners)");
      }
    }
  }
  return mesh;
}

}  // namespace octomesh
