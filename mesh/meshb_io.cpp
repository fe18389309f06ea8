#include "mesh/meshb_io.h"

#include <array>
#include <cstdint>
#include <limits>

#include "mesh/format_util.h"
#include "mesh/mesh_utils.h"

namespace octomesh {
namespace {

// libMeshb keyword codes (GmfKwdCod).
constexpr std::int32_t kKwdDimension = 3;
constexpr std::int32_t kKwdVertices = 4;
constexpr std::int32_t kKwdTriangles = 6;
constexpr std::int32_t kKwdQuadrilaterals = 7;
constexpr std::int32_t kKwdTetrahedra = 8;
constexpr std::int32_t kKwdPrisms = 9;
constexpr std::int32_t kKwdHexahedra = 10;
constexpr std::int32_t kKwdPyramids = 49;
constexpr std::int32_t kKwdEnd = 54;

/// Sequential writer of keywords whose sizes are known in advance, so each keyword's
/// next-keyword offset is written with it.
class MeshbWriter {
 public:
  MeshbWriter(const std::string& path, int version) : file_(path), version_(version) {
    put<std::int32_t>(1);
    put<std::int32_t>(version);
  }

  /// Bytes of a keyword's code and next-keyword offset.
  static std::uint64_t header_bytes(int version) { return 4 + (version >= 3 ? 8 : 4); }

  /// Starts a keyword whose code, offset and data take `bytes` bytes in all (0 for End).
  void begin_keyword(std::int32_t code, std::uint64_t bytes) {
    const std::uint64_t next = code == kKwdEnd ? 0 : written() + bytes;
    put<std::int32_t>(code);
    if (version_ >= 3) {
      put<std::int64_t>(static_cast<std::int64_t>(next));
    } else {
      put<std::int32_t>(static_cast<std::int32_t>(next));
    }
  }

  template <typename T>
  void put(T value) {
    const char* bytes = reinterpret_cast<const char*>(&value);
    buffer_.append(bytes, sizeof(T));
    if (buffer_.size() > (1 << 20)) flush();
  }

  void finish() {
    flush();
    file_.close();
  }

 private:
  std::uint64_t written() const { return file_.position() + buffer_.size(); }
  void flush() {
    file_.write(buffer_);
    buffer_.clear();
  }

  io::OutputFile file_;
  std::string buffer_;
  int version_;
};

template <int N>
std::uint64_t block_bytes(const CellBlock<N>& block, int version) {
  return block.empty() ? 0 : MeshbWriter::header_bytes(version) + 4 + block.size() * 4ull * (N + 1);
}

template <int N>
void write_block(MeshbWriter& w, const CellBlock<N>& block, std::int32_t code, int version) {
  if (block.empty()) return;
  w.begin_keyword(code, block_bytes(block, version));
  w.put<std::int32_t>(static_cast<std::int32_t>(block.size()));
  for (size_t i = 0; i < block.size(); ++i) {
    for (std::int32_t v : block.cells[i]) w.put<std::int32_t>(v + 1);
    w.put<std::int32_t>(block.material_of(i));
  }
}

struct MeshbReader {
  io::ByteCursor& in;
  int version;

  std::uint64_t offset() {
    return version >= 3 ? static_cast<std::uint64_t>(in.get<std::int64_t>("a keyword offset"))
                        : static_cast<std::uint32_t>(in.get<std::int32_t>("a keyword offset"));
  }
  long long count(const char* what) {
    const long long n = version >= 4 ? in.get<std::int64_t>(what) : in.get<std::int32_t>(what);
    if (n < 0 || n > std::numeric_limits<std::int32_t>::max()) {
      in.fail("bad " + std::string(what) + " " + std::to_string(n) + " at byte " +
              std::to_string(in.pos()));
    }
    return n;
  }
  long long index(const char* what) {
    return version >= 4 ? in.get<std::int64_t>(what) : in.get<std::int32_t>(what);
  }
  double real() {
    return version == 1 ? static_cast<double>(in.get<float>("a vertex coordinate"))
                        : in.get<double>("a vertex coordinate");
  }
};

template <int N>
void read_block(MeshbReader& r, const char* name, CellBlock<N>& block, size_t point_count) {
  const long long n = r.count("an element count");
  const size_t per_entry = static_cast<size_t>(N + 1) * (r.version >= 4 ? 8 : 4);
  r.in.require(static_cast<size_t>(n) * per_entry, name);
  block.cells.reserve(static_cast<size_t>(n));
  for (long long i = 0; i < n; ++i) {
    std::array<std::int32_t, N> cell;
    for (int k = 0; k < N; ++k) {
      const long long v = r.index("a vertex index");
      if (v < 1 || static_cast<size_t>(v) > point_count) {
        r.in.fail(std::string(name) + " " + std::to_string(i + 1) + " references vertex " +
                  std::to_string(v) + " (expected 1 to " + std::to_string(point_count) + ")");
      }
      cell[static_cast<size_t>(k)] = static_cast<std::int32_t>(v - 1);
    }
    block.add(cell, static_cast<std::int32_t>(r.index("an element reference")));
  }
}

}  // namespace

void write_meshb(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  auto vertex_bytes = [&](int version) {
    return MeshbWriter::header_bytes(version) + 4 + mesh.points.size() * 28ull;
  };
  auto file_bytes = [&](int version) {
    return 8 + MeshbWriter::header_bytes(version) + 4 + vertex_bytes(version) +
           block_bytes(mesh.tris, version) + block_bytes(mesh.quads, version) +
           block_bytes(mesh.tets, version) + block_bytes(mesh.hexes, version) +
           MeshbWriter::header_bytes(version);
  };
  const int version = file_bytes(2) < (1ull << 31) ? 2 : 3;
  MeshbWriter w(path, version);
  w.begin_keyword(kKwdDimension, MeshbWriter::header_bytes(version) + 4);
  w.put<std::int32_t>(3);
  w.begin_keyword(kKwdVertices, vertex_bytes(version));
  w.put<std::int32_t>(static_cast<std::int32_t>(mesh.points.size()));
  for (const Vec3& p : mesh.points) {
    w.put<double>(p.x());
    w.put<double>(p.y());
    w.put<double>(p.z());
    w.put<std::int32_t>(0);
  }
  write_block(w, mesh.tris, kKwdTriangles, version);
  write_block(w, mesh.quads, kKwdQuadrilaterals, version);
  write_block(w, mesh.tets, kKwdTetrahedra, version);
  write_block(w, mesh.hexes, kKwdHexahedra, version);
  w.begin_keyword(kKwdEnd, 0);
  w.finish();
}

Mesh read_meshb(const std::string& path) {
  const std::string data = io::read_file(path);
  io::ByteCursor in(path, data);
  const std::int32_t probe = in.get<std::int32_t>("the byte-order code");
  if (probe != 1) {
    if (probe == 16777216) {
      in.set_swap(true);
    } else {
      in.fail("not a binary .meshb file: the first int32 is " + std::to_string(probe) +
              " (expected 1)");
    }
  }
  MeshbReader r{in, in.get<std::int32_t>("the format version")};
  if (r.version < 1 || r.version > 4) {
    in.fail("GmfVersion " + std::to_string(r.version) + " is not supported (1 to 4)");
  }
  Mesh mesh;
  int dim = 3;
  bool ended = false;
  while (!ended) {
    if (in.at_end()) in.fail("truncated: the file ends before the End keyword");
    const std::int32_t code = in.get<std::int32_t>("a keyword code");
    if (code == kKwdEnd) {
      ended = true;
      continue;
    }
    const std::uint64_t next = r.offset();
    switch (code) {
      case kKwdDimension:
        dim = in.get<std::int32_t>("the dimension");
        if (dim != 2 && dim != 3) {
          in.fail("Dimension " + std::to_string(dim) + " is not supported (2 or 3)");
        }
        break;
      case kKwdVertices: {
        const long long n = r.count("the vertex count");
        const size_t per =
            static_cast<size_t>(dim) * (r.version == 1 ? 4 : 8) + (r.version >= 4 ? 8 : 4);
        in.require(static_cast<size_t>(n) * per, "the vertices");
        mesh.points.assign(static_cast<size_t>(n), Vec3::Zero());
        for (Vec3& p : mesh.points) {
          for (int k = 0; k < dim; ++k) p[k] = r.real();
          r.index("a vertex reference");
        }
        break;
      }
      case kKwdTriangles:
        read_block(r, "triangle", mesh.tris, mesh.points.size());
        break;
      case kKwdQuadrilaterals:
        read_block(r, "quadrilateral", mesh.quads, mesh.points.size());
        break;
      case kKwdTetrahedra:
        read_block(r, "tetrahedron", mesh.tets, mesh.points.size());
        break;
      case kKwdHexahedra:
        read_block(r, "hexahedron", mesh.hexes, mesh.points.size());
        break;
      case kKwdPrisms:
      case kKwdPyramids:
        in.fail(std::string(code == kKwdPrisms ? "Prisms" : "Pyramids") +
                " are not supported (octomesh reads Triangles, Quadrilaterals, Tetrahedra and "
                "Hexahedra)");
      default:
        if (next == 0 || next <= in.pos()) {
          in.fail("keyword " + std::to_string(code) + " has a bad next-keyword offset " +
                  std::to_string(next));
        }
        in.seek(static_cast<size_t>(next), "the next keyword");
    }
  }
  return mesh;
}

}  // namespace octomesh
