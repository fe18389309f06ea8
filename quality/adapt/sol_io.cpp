#include "quality/adapt/sol_io.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "common/atomic_file.h"
#include "common/errors.h"

namespace octomesh {

namespace {

constexpr std::int32_t kKwDimension = 3;
constexpr std::int32_t kKwSolAtVertices = 62;
constexpr std::int32_t kKwEnd = 54;

bool is_binary(const std::string& path) {
  const std::string ext = file_extension(path);
  if (ext == ".solb") return true;
  if (ext == ".sol") return false;
  throw InputError("metric file '" + path + "': extension '" + ext +
                   "' is not accepted (accepted: .sol, .solb)");
}

MetricField to_field(const std::string& path, int type, const std::vector<double>& v, size_t n) {
  MetricField field(n);
  for (size_t i = 0; i < n; ++i) {
    if (type == 1) {
      const double h = v[i];
      if (!(h > 0) || !std::isfinite(h)) {
        throw InputError("metric file '" + path + "': size " + std::to_string(h) + " at vertex " +
                         std::to_string(i + 1) + " (sizes must be > 0)");
      }
      field[i] = isotropic_metric(h);
    } else {
      SymTensor6 s;
      for (int k = 0; k < 6; ++k) s[k] = v[6 * i + k];
      field[i] = from_sym6(s);
      if (!is_spd(field[i])) {
        throw InputError("metric file '" + path + "': the tensor at vertex " +
                         std::to_string(i + 1) + " is not symmetric positive definite");
      }
    }
  }
  return field;
}

void check_count(const std::string& path, size_t n, size_t vertices) {
  if (vertices > 0 && n != vertices) {
    throw InputError("metric file '" + path + "' has " + std::to_string(n) +
                     " vertices; the mesh has " + std::to_string(vertices));
  }
}

MetricField read_ascii(const std::string& path, size_t vertices) {
  std::ifstream in(path);
  if (!in) throw InputError("metric file '" + path + "' cannot be read");
  std::stringstream text;
  std::string line;
  while (std::getline(in, line)) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    text << line << '\n';
  }
  std::string word;
  auto truncated = [&]() -> InputError {
    return InputError("metric file '" + path + "' is truncated or corrupt");
  };
  while (text >> word) {
    if (word == "SolAtVertices") {
      long long n = 0;
      int fields = 0, type = 0;
      if (!(text >> n >> fields) || n < 0 || fields < 1) throw truncated();
      std::vector<int> types(fields);
      for (auto& t : types) {
        if (!(text >> t)) throw truncated();
      }
      type = types[0];
      if (type != 1 && type != 3) {
        throw InputError("metric file '" + path + "': field type " + std::to_string(type) +
                         " (accepted: 1 scalar size, 3 symmetric tensor)");
      }
      check_count(path, static_cast<size_t>(n), vertices);
      int per_vertex = 0;
      for (auto t : types) per_vertex += t == 1 ? 1 : t == 2 ? 3 : 6;
      const int own = type == 1 ? 1 : 6;
      std::vector<double> values(static_cast<size_t>(n) * own);
      for (long long i = 0; i < n; ++i) {
        for (int k = 0; k < per_vertex; ++k) {
          double x;
          if (!(text >> x)) throw truncated();
          if (k < own) values[static_cast<size_t>(i) * own + k] = x;
        }
      }
      return to_field(path, type, values, static_cast<size_t>(n));
    }
    if (word == "End") break;
  }
  throw InputError("metric file '" + path + "' has no SolAtVertices");
}

struct Reader {
  const std::string& path;
  std::vector<char> data;
  size_t pos = 0;
  bool swap = false;
  template <typename T>
  T get() {
    if (pos + sizeof(T) > data.size()) {
      throw InputError("metric file '" + path + "' is truncated at offset " + std::to_string(pos));
    }
    T v;
    std::memcpy(&v, data.data() + pos, sizeof(T));
    if (swap) {
      char* b = reinterpret_cast<char*>(&v);
      for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    }
    pos += sizeof(T);
    return v;
  }
};

MetricField read_binary(const std::string& path, size_t vertices) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("metric file '" + path + "' cannot be read");
  Reader r{path, std::vector<char>(std::istreambuf_iterator<char>(in), {})};
  std::int32_t probe = r.get<std::int32_t>();
  if (probe != 1) {
    r.swap = true;
    r.pos = 0;
    probe = r.get<std::int32_t>();
    if (probe != 1) throw InputError("metric file '" + path + "' is not a .solb file");
  }
  const std::int32_t version = r.get<std::int32_t>();
  if (version < 1 || version > 4) {
    throw InputError("metric file '" + path + "': version " + std::to_string(version) +
                     " (accepted 1 to 4)");
  }
  for (;;) {
    const std::int32_t code = r.get<std::int32_t>();
    if (code == kKwEnd) break;
    const std::int64_t next =
        version >= 3 ? r.get<std::int64_t>() : static_cast<std::int64_t>(r.get<std::int32_t>());
    if (code == kKwSolAtVertices) {
      const std::int64_t n =
          version == 4 ? r.get<std::int64_t>() : static_cast<std::int64_t>(r.get<std::int32_t>());
      const std::int32_t fields = r.get<std::int32_t>();
      if (n < 0 || fields < 1) throw InputError("metric file '" + path + "' is corrupt");
      std::vector<std::int32_t> types(fields);
      for (auto& t : types) t = r.get<std::int32_t>();
      const int type = types[0];
      if (type != 1 && type != 3) {
        throw InputError("metric file '" + path + "': field type " + std::to_string(type) +
                         " (accepted: 1 scalar size, 3 symmetric tensor)");
      }
      check_count(path, static_cast<size_t>(n), vertices);
      int per_vertex = 0;
      for (auto t : types) per_vertex += t == 1 ? 1 : t == 2 ? 3 : 6;
      const int own = type == 1 ? 1 : 6;
      std::vector<double> values(static_cast<size_t>(n) * own);
      for (std::int64_t i = 0; i < n; ++i) {
        for (int k = 0; k < per_vertex; ++k) {
          const double x = version == 1 ? r.get<float>() : r.get<double>();
          if (k < own) values[static_cast<size_t>(i) * own + k] = x;
        }
      }
      return to_field(path, type, values, static_cast<size_t>(n));
    }
    if (next <= 0 || static_cast<size_t>(next) > r.data.size()) break;
    r.pos = static_cast<size_t>(next);
  }
  throw InputError("metric file '" + path + "' has no SolAtVertices");
}

template <typename T>
void put(std::ofstream& out, T v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

}  // namespace

MetricField read_metric_sol(const std::string& path, size_t vertices) {
  return is_binary(path) ? read_binary(path, vertices) : read_ascii(path, vertices);
}

void write_metric_sol(const std::string& path, const MetricField& field, bool isotropic) {
  const bool binary = is_binary(path);
  check_output_path(path);
  std::vector<double> sizes;
  if (isotropic) {
    for (size_t i = 0; i < field.size(); ++i) {
      const Mat3& m = field[i];
      const Mat3 iso = m(0, 0) * Mat3::Identity();
      if ((m - iso).norm() > 1e-12 * std::abs(m(0, 0)) || !(m(0, 0) > 0)) {
        throw InputError("metric file '" + path + "': the metric at vertex " +
                         std::to_string(i + 1) + " is not isotropic (write it as a tensor)");
      }
      sizes.push_back(1.0 / std::sqrt(m(0, 0)));
    }
  }
  AtomicOutput tmp(path);
  {
    std::ofstream out(tmp.path(), binary ? std::ios::binary : std::ios::out);
    if (!out) throw InputError("metric file '" + path + "' cannot be written");
    const std::int32_t n = static_cast<std::int32_t>(field.size());
    const std::int32_t type = isotropic ? 1 : 3;
    if (binary) {
      put<std::int32_t>(out, 1);
      put<std::int32_t>(out, 2);
      put<std::int32_t>(out, kKwDimension);
      put<std::int32_t>(out, 5 * 4);  // the next keyword starts after 5 int32
      put<std::int32_t>(out, 3);
      const std::int64_t per = isotropic ? 1 : 6;
      const std::int64_t end = 5 * 4 + 5 * 4 + static_cast<std::int64_t>(n) * per * 8;
      put<std::int32_t>(out, kKwSolAtVertices);
      put<std::int32_t>(out, static_cast<std::int32_t>(end));
      put<std::int32_t>(out, n);
      put<std::int32_t>(out, 1);
      put<std::int32_t>(out, type);
      for (std::int32_t i = 0; i < n; ++i) {
        if (isotropic) {
          put<double>(out, sizes[i]);
        } else {
          for (double x : to_sym6(field[i])) put<double>(out, x);
        }
      }
      put<std::int32_t>(out, kKwEnd);
    } else {
      out.precision(17);
      out << "MeshVersionFormatted 2\n\nDimension 3\n\nSolAtVertices\n"
          << n << "\n1 " << type << "\n";
      for (std::int32_t i = 0; i < n; ++i) {
        if (isotropic) {
          out << sizes[i] << "\n";
        } else {
          const SymTensor6 s = to_sym6(field[i]);
          for (int k = 0; k < 6; ++k) out << s[k] << (k < 5 ? ' ' : '\n');
        }
      }
      out << "\nEnd\n";
    }
    if (!out) throw InputError("metric file '" + path + "' cannot be written");
  }
  tmp.commit();
}

}  // namespace octomesh
