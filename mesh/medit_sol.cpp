#include "mesh/medit_sol.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <limits>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "mesh/format_util.h"

namespace octomesh {
namespace {

constexpr std::int32_t kKwdDimension = 3;
constexpr std::int32_t kKwdEnd = 54;
constexpr std::int32_t kKwdSolAtVertices = 62;

void check_solution(const VertexSolution& s, const std::string& path) {
  if (s.dimension != 2 && s.dimension != 3) {
    throw InputError("'" + path + "': solution dimension " + std::to_string(s.dimension) +
                     " (expected 2 or 3)");
  }
  if (s.fields.empty()) throw InputError("'" + path + "': a solution needs at least one field");
  for (VertexSolution::Kind k : s.fields) {
    if (k < VertexSolution::kScalar || k > VertexSolution::kMatrix) {
      throw InputError("'" + path + "': field kind " + std::to_string(static_cast<int>(k)) +
                       " (expected 1 scalar, 2 vector, 3 symmetric matrix or 4 matrix)");
    }
  }
  if (s.values.size() % s.stride() != 0) {
    throw InputError("'" + path + "': " + std::to_string(s.values.size()) +
                     " values are not a whole number of vertices of " + std::to_string(s.stride()) +
                     " values");
  }
}

VertexSolution::Kind to_kind(long long k, const std::string& where) {
  if (k < 1 || k > 4) {
    throw InputError(where + ": field kind " + std::to_string(k) +
                     " (expected 1 scalar, 2 vector, 3 symmetric matrix or 4 matrix)");
  }
  return static_cast<VertexSolution::Kind>(k);
}

void write_ascii(const VertexSolution& s, const std::string& path) {
  io::OutputFile file(path);
  std::string out = "MeshVersionFormatted 2\n\nDimension " + std::to_string(s.dimension) +
                    "\n\nSolAtVertices\n" + std::to_string(s.vertex_count()) + "\n" +
                    std::to_string(s.fields.size());
  for (VertexSolution::Kind k : s.fields) out += " " + std::to_string(static_cast<int>(k));
  out += '\n';
  const size_t stride = s.stride();
  for (size_t i = 0; i < s.values.size(); ++i) {
    io::append_double(out, s.values[i]);
    out += (i + 1) % stride == 0 ? '\n' : ' ';
    io::flush_when_full(out, file);
  }
  out += "\nEnd\n";
  file.write(out);
  file.close();
}

template <typename T>
void put(std::string& out, T value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

void write_binary(const VertexSolution& s, const std::string& path) {
  io::OutputFile file(path);
  std::string out;
  const std::uint64_t header = 4 + 4;  // keyword code, next-keyword offset (version 2)
  const std::uint64_t dimension_end = 8 + header + 4;
  const std::uint64_t sol_end =
      dimension_end + header + 4 + 4 + 4 * s.fields.size() + 8 * s.values.size();
  if (sol_end >= (1ull << 31)) {
    throw InputError("'" + path + "': the solution exceeds the 2 GiB of a version 2 .solb");
  }
  put<std::int32_t>(out, 1);
  put<std::int32_t>(out, 2);
  put<std::int32_t>(out, kKwdDimension);
  put<std::int32_t>(out, static_cast<std::int32_t>(dimension_end));
  put<std::int32_t>(out, s.dimension);
  put<std::int32_t>(out, kKwdSolAtVertices);
  put<std::int32_t>(out, static_cast<std::int32_t>(sol_end));
  put<std::int32_t>(out, static_cast<std::int32_t>(s.vertex_count()));
  put<std::int32_t>(out, static_cast<std::int32_t>(s.fields.size()));
  for (VertexSolution::Kind k : s.fields) put<std::int32_t>(out, static_cast<std::int32_t>(k));
  for (double v : s.values) {
    put<double>(out, v);
    io::flush_when_full(out, file);
  }
  put<std::int32_t>(out, kKwdEnd);
  put<std::int32_t>(out, 0);
  file.write(out);
  file.close();
}

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

VertexSolution read_ascii(const std::string& path) {
  const std::string text = io::read_file(path);
  io::TextCursor in(path, text, '#');
  VertexSolution s;
  std::string_view token;
  if (!in.next(token) || lower(token) != "meshversionformatted") {
    in.fail("not a Medit .sol file: expected 'MeshVersionFormatted' at the start");
  }
  in.need_int("the mesh version");
  bool found = false;
  bool ended = false;
  while (!ended && in.next(token)) {
    const std::string key = lower(token);
    if (key == "end") {
      ended = true;
      continue;
    }
    if (key == "dimension") {
      s.dimension = static_cast<int>(in.need_int("the dimension"));
      if (s.dimension != 2 && s.dimension != 3) {
        in.fail("Dimension " + std::to_string(s.dimension) + " (expected 2 or 3)");
      }
    } else if (key == "solatvertices") {
      const long long n = in.need_int("the number of vertices");
      const long long nfields = in.need_int("the number of fields");
      if (n < 0 || nfields < 1 || nfields > 1000) {
        in.fail("bad SolAtVertices header: " + std::to_string(n) + " vertices, " +
                std::to_string(nfields) + " fields");
      }
      for (long long f = 0; f < nfields; ++f) {
        const long long kind = in.need_int("a field kind");
        if (kind < 1 || kind > 4) {
          in.fail("field kind " + std::to_string(kind) +
                  " (expected 1 scalar, 2 vector, 3 symmetric matrix or 4 matrix)");
        }
        s.fields.push_back(static_cast<VertexSolution::Kind>(kind));
      }
      s.values.resize(static_cast<size_t>(n) * s.stride());
      for (double& v : s.values) v = in.need_double("a solution value");
      found = true;
    } else {
      in.fail("keyword '" + std::string(token) +
              "' is not read in .sol files (expected Dimension, SolAtVertices or End)");
    }
  }
  if (!found) in.fail("no SolAtVertices keyword");
  if (!ended) in.fail("unexpected end of file: no 'End' keyword (truncated?)");
  return s;
}

VertexSolution read_binary(const std::string& path) {
  const std::string data = io::read_file(path);
  io::ByteCursor in(path, data);
  const std::int32_t probe = in.get<std::int32_t>("the byte-order code");
  if (probe == 16777216) {
    in.set_swap(true);
  } else if (probe != 1) {
    in.fail("not a binary .solb file: the first int32 is " + std::to_string(probe) +
            " (expected 1)");
  }
  const std::int32_t version = in.get<std::int32_t>("the format version");
  if (version < 1 || version > 4) {
    in.fail("GmfVersion " + std::to_string(version) + " is not supported (1 to 4)");
  }
  VertexSolution s;
  bool found = false;
  for (;;) {
    if (in.at_end()) in.fail("truncated: the file ends before the End keyword");
    const std::int32_t code = in.get<std::int32_t>("a keyword code");
    if (code == kKwdEnd) break;
    const std::uint64_t next =
        version >= 3 ? static_cast<std::uint64_t>(in.get<std::int64_t>("a keyword offset"))
                     : static_cast<std::uint32_t>(in.get<std::int32_t>("a keyword offset"));
    if (code == kKwdDimension) {
      s.dimension = in.get<std::int32_t>("the dimension");
      if (s.dimension != 2 && s.dimension != 3) {
        in.fail("Dimension " + std::to_string(s.dimension) + " (expected 2 or 3)");
      }
    } else if (code == kKwdSolAtVertices) {
      const long long n = version >= 4 ? in.get<std::int64_t>("the vertex count")
                                       : in.get<std::int32_t>("the vertex count");
      const std::int32_t nfields = in.get<std::int32_t>("the number of fields");
      if (n < 0 || nfields < 1 || nfields > 1000) {
        in.fail("bad SolAtVertices header: " + std::to_string(n) + " vertices, " +
                std::to_string(nfields) + " fields");
      }
      for (std::int32_t f = 0; f < nfields; ++f) {
        s.fields.push_back(to_kind(in.get<std::int32_t>("a field kind"), "'" + path + "'"));
      }
      const size_t count = static_cast<size_t>(n) * s.stride();
      in.require(count * (version == 1 ? 4 : 8), "the solution values");
      s.values.resize(count);
      for (double& v : s.values) {
        v = version == 1 ? in.get<float>("a value") : in.get<double>("a value");
      }
      found = true;
    } else {
      if (next == 0 || next <= in.pos()) {
        in.fail("keyword " + std::to_string(code) + " has a bad next-keyword offset " +
                std::to_string(next));
      }
      in.seek(static_cast<size_t>(next), "the next keyword");
    }
  }
  if (!found) in.fail("no SolAtVertices keyword");
  return s;
}

}  // namespace

size_t VertexSolution::size_of(Kind kind) const {
  const size_t d = static_cast<size_t>(dimension);
  switch (kind) {
    case kScalar:
      return 1;
    case kVector:
      return d;
    case kSymmetricMatrix:
      return d * (d + 1) / 2;
    case kMatrix:
      return d * d;
  }
  return 0;
}

size_t VertexSolution::stride() const {
  size_t n = 0;
  for (Kind k : fields) n += size_of(k);
  return n;
}

void write_medit_sol(const VertexSolution& solution, const std::string& path) {
  const std::string ext = file_extension(path);
  if (ext != ".sol" && ext != ".solb") {
    throw InputError("'" + path + "': a solution is written as .sol or .solb, not '" + ext + "'");
  }
  check_solution(solution, path);
  AtomicOutput out(path);
  ext == ".sol" ? write_ascii(solution, out.path()) : write_binary(solution, out.path());
  out.commit();
}

VertexSolution read_medit_sol(const std::string& path) {
  const std::string ext = file_extension(path);
  if (ext == ".sol") return read_ascii(path);
  if (ext == ".solb") return read_binary(path);
  throw InputError("'" + path + "': a solution is read from .sol or .solb, not '" + ext + "'");
}

}  // namespace octomesh
