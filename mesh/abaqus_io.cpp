#include "mesh/abaqus_io.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <limits>
#include <map>
#include <tuple>
#include <type_traits>
#include <unordered_map>
#include <vector>

#include "mesh/format_util.h"
#include "mesh/mesh_utils.h"

namespace octomesh {
namespace {

constexpr int kIdsPerLine = 16;  // Abaqus data lines hold at most 16 entries

std::string elset_name(std::int32_t material) {
  return material < 0 ? "MATERIAL_M" + std::to_string(-static_cast<long long>(material))
                      : "MATERIAL_" + std::to_string(material);
}

template <int N>
void append_elements(std::string& out, io::OutputFile& file, const CellBlock<N>& block,
                     const char* type, long long first_id) {
  if (block.empty()) return;
  out += "*ELEMENT, TYPE=";
  out += type;
  out += '\n';
  for (size_t i = 0; i < block.size(); ++i) {
    io::append_int(out, first_id + static_cast<long long>(i));
    for (std::int32_t v : block.cells[i]) {
      out += ", ";
      io::append_int(out, v + 1);
    }
    out += '\n';
    io::flush_when_full(out, file);
  }
}

template <int N>
void collect_elset(const CellBlock<N>& block, std::int32_t material, long long first_id,
                   std::vector<long long>& ids) {
  for (size_t i = 0; i < block.size(); ++i) {
    if (block.material_of(i) == material) ids.push_back(first_id + static_cast<long long>(i));
  }
}

std::string upper(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

/// Comma-separated fields of a line, trimmed; a trailing comma gives no empty field.
std::vector<std::string_view> fields(std::string_view line) {
  std::vector<std::string_view> out;
  size_t start = 0;
  while (start <= line.size()) {
    size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) comma = line.size();
    const std::string_view f = trim(line.substr(start, comma - start));
    if (!f.empty() || comma < line.size()) out.push_back(f);
    start = comma + 1;
  }
  while (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}

/// Cell slot (0 tri, 1 quad, 2 tet, 3 hex) of an Abaqus element type; -1 if unsupported.
int slot_of(const std::string& type) {
  static const std::map<std::string, int> kTypes = {
      {"S3", 0},   {"S3R", 0},  {"STRI3", 0}, {"M3D3", 0},  {"CPS3", 0},
      {"R3D3", 0}, {"S4", 1},   {"S4R", 1},   {"M3D4", 1},  {"CPS4", 1},
      {"R3D4", 1}, {"C3D4", 2}, {"C3D8", 3},  {"C3D8R", 3}, {"C3D8I", 3},
  };
  const auto it = kTypes.find(type);
  return it == kTypes.end() ? -1 : it->second;
}

constexpr int kNodesPerSlot[4] = {3, 4, 4, 8};

struct RawElement {
  long long id;
  std::array<long long, 8> nodes;
};

struct AbaqusData {
  std::vector<Vec3> points;
  std::unordered_map<long long, std::int32_t> node_index;
  std::vector<RawElement> elements[4];
  std::unordered_map<long long, std::int32_t> element_material;
  std::unordered_map<long long, char> element_exists;
};

/// Material id of an element set name, or false when the set is not a material.
bool material_of_elset(const std::string& name, std::int32_t& material) {
  const std::string prefix = "MATERIAL_";
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return false;
  std::string digits = name.substr(prefix.size());
  bool negative = false;
  if (digits[0] == 'M') {
    negative = true;
    digits = digits.substr(1);
  }
  if (digits.empty() ||
      !std::all_of(digits.begin(), digits.end(), [](unsigned char c) { return std::isdigit(c); })) {
    return false;
  }
  if (digits.size() > 10) return false;
  const long long value = std::stoll(digits);
  if (value > std::numeric_limits<std::int32_t>::max()) return false;
  material = static_cast<std::int32_t>(negative ? -value : value);
  return true;
}

enum class Section { kNone, kNode, kElement, kElset, kSkip };

struct Keyword {
  std::string name;
  std::map<std::string, std::string> params;
  bool has(const std::string& key) const { return params.count(key) > 0; }
};

Keyword parse_keyword(std::string_view line) {
  Keyword k;
  const std::vector<std::string_view> f = fields(line.substr(1));
  if (f.empty()) return k;
  k.name = upper(f[0]);
  for (size_t i = 1; i < f.size(); ++i) {
    const size_t eq = f[i].find('=');
    if (eq == std::string_view::npos) {
      k.params[upper(f[i])] = "";
    } else {
      k.params[upper(trim(f[i].substr(0, eq)))] = upper(trim(f[i].substr(eq + 1)));
    }
  }
  return k;
}

}  // namespace

void write_abaqus(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  io::OutputFile file(path);
  std::string out;
  out.reserve(1 << 20);
  out += "*HEADING\noctomesh mesh: " + mesh_summary(mesh) + "\n*NODE\n";
  for (size_t i = 0; i < mesh.points.size(); ++i) {
    io::append_int(out, static_cast<long long>(i + 1));
    for (int k = 0; k < 3; ++k) {
      out += ", ";
      io::append_double(out, mesh.points[i][k]);
    }
    out += '\n';
    io::flush_when_full(out, file);
  }
  const long long tri0 = 1;
  const long long quad0 = tri0 + static_cast<long long>(mesh.tris.size());
  const long long tet0 = quad0 + static_cast<long long>(mesh.quads.size());
  const long long hex0 = tet0 + static_cast<long long>(mesh.tets.size());
  append_elements(out, file, mesh.tris, "S3", tri0);
  append_elements(out, file, mesh.quads, "S4", quad0);
  append_elements(out, file, mesh.tets, "C3D4", tet0);
  append_elements(out, file, mesh.hexes, "C3D8", hex0);
  for (std::int32_t m : mesh_materials(mesh)) {
    std::vector<long long> ids;
    collect_elset(mesh.tris, m, tri0, ids);
    collect_elset(mesh.quads, m, quad0, ids);
    collect_elset(mesh.tets, m, tet0, ids);
    collect_elset(mesh.hexes, m, hex0, ids);
    out += "*ELSET, ELSET=" + elset_name(m) + "\n";
    for (size_t i = 0; i < ids.size(); ++i) {
      io::append_int(out, ids[i]);
      const bool last = i + 1 == ids.size() || (i + 1) % kIdsPerLine == 0;
      out += last ? "\n" : ", ";
      io::flush_when_full(out, file);
    }
  }
  file.write(out);
  file.close();
}

Mesh read_abaqus(const std::string& path) {
  const std::string text = io::read_file(path);
  io::TextCursor in(path, text);
  AbaqusData data;
  Section section = Section::kNone;
  int slot = -1;
  std::int32_t set_material = 0;
  bool set_is_material = false;
  bool generate = false;
  std::vector<long long> pending;  // an element whose node list continues on the next line
  auto assign = [&](long long element) {
    if (data.element_exists.count(element) == 0) {
      in.fail("element set lists element " + std::to_string(element) +
              ", which no *ELEMENT defined before it");
    }
    data.element_material[element] = set_material;
  };
  std::string_view line;
  while (in.next_line(line)) {
    line = trim(line);
    if (line.empty() || line.rfind("**", 0) == 0) continue;
    if (line[0] == '*') {
      if (!pending.empty()) in.fail("the element before this keyword lacks nodes");
      const Keyword k = parse_keyword(line);
      section = Section::kSkip;
      if (k.name == "NODE") {
        section = Section::kNode;
      } else if (k.name == "ELEMENT") {
        const auto type = k.params.find("TYPE");
        if (type == k.params.end()) in.fail("*ELEMENT without TYPE=");
        slot = slot_of(type->second);
        if (slot < 0) {
          in.fail("element type " + type->second +
                  " is not supported (octomesh reads S3, S3R, STRI3, M3D3, CPS3, R3D3, S4, S4R, "
                  "M3D4, CPS4, R3D4, C3D4, C3D8, C3D8R, C3D8I)");
        }
        section = Section::kElement;
        const auto elset = k.params.find("ELSET");
        set_is_material = elset != k.params.end() && material_of_elset(elset->second, set_material);
      } else if (k.name == "ELSET") {
        const auto elset = k.params.find("ELSET");
        if (elset == k.params.end()) in.fail("*ELSET without ELSET=");
        set_is_material = material_of_elset(elset->second, set_material);
        generate = k.has("GENERATE");
        section = set_is_material ? Section::kElset : Section::kSkip;
      }
      continue;
    }
    const std::vector<std::string_view> f = fields(line);
    switch (section) {
      case Section::kNone:
        in.fail("data line before any keyword (expected *NODE or *ELEMENT)");
      case Section::kSkip:
        break;
      case Section::kNode: {
        if (f.size() < 3) in.fail("a *NODE line needs an id and 2 or 3 coordinates");
        const long long id = in.to_int(f[0], "a node id");
        Vec3 p = Vec3::Zero();
        for (size_t k = 1; k < f.size() && k <= 3; ++k)
          p[static_cast<int>(k) - 1] = in.to_double(f[k], "a coordinate");
        if (!data.node_index.emplace(id, static_cast<std::int32_t>(data.points.size())).second) {
          in.fail("node " + std::to_string(id) + " is defined twice");
        }
        data.points.push_back(p);
        break;
      }
      case Section::kElement: {
        for (std::string_view v : f) pending.push_back(in.to_int(v, "an element or node id"));
        const size_t need = static_cast<size_t>(kNodesPerSlot[slot]) + 1;
        if (pending.size() < need && !line.empty() && line.back() == ',') break;  // continues
        if (pending.size() != need) {
          in.fail("element " + std::to_string(pending[0]) + " has " +
                  std::to_string(pending.size() - 1) + " nodes, expected " +
                  std::to_string(need - 1));
        }
        RawElement e{pending[0], {}};
        std::copy(pending.begin() + 1, pending.end(), e.nodes.begin());
        if (!data.element_exists.emplace(e.id, 1).second) {
          in.fail("element " + std::to_string(e.id) + " is defined twice");
        }
        data.elements[slot].push_back(e);
        if (set_is_material) data.element_material[e.id] = set_material;
        pending.clear();
        break;
      }
      case Section::kElset: {
        if (generate) {
          if (f.size() < 2 || f.size() > 3) in.fail("a GENERATE line needs first, last[, step]");
          const long long first = in.to_int(f[0], "the first element id");
          const long long last = in.to_int(f[1], "the last element id");
          const long long step = f.size() == 3 ? in.to_int(f[2], "the id step") : 1;
          if (step <= 0) in.fail("GENERATE step " + std::to_string(step) + " (expected > 0)");
          for (long long id = first; id <= last; id += step) assign(id);
        } else {
          for (std::string_view v : f) {
            if (std::isalpha(static_cast<unsigned char>(v.empty() ? '0' : v[0]))) {
              in.fail("element set '" + std::string(v) +
                      "' inside a material set is not supported (list element ids)");
            }
            assign(in.to_int(v, "an element id"));
          }
        }
        break;
      }
    }
  }
  if (!pending.empty()) in.fail("unexpected end of file inside an element's node list");
  Mesh mesh;
  mesh.points = std::move(data.points);
  auto fill = [&](auto& block, int s) {
    constexpr int N =
        std::tuple_size<typename std::decay_t<decltype(block.cells)>::value_type>::value;
    for (const RawElement& e : data.elements[s]) {
      std::array<std::int32_t, N> cell;
      for (int k = 0; k < N; ++k) {
        const auto it = data.node_index.find(e.nodes[static_cast<size_t>(k)]);
        if (it == data.node_index.end()) {
          throw InputError("'" + path + "': element " + std::to_string(e.id) + " uses node " +
                           std::to_string(e.nodes[static_cast<size_t>(k)]) +
                           ", which no *NODE line defines");
        }
        cell[static_cast<size_t>(k)] = it->second;
      }
      const auto m = data.element_material.find(e.id);
      block.add(cell, m == data.element_material.end() ? 0 : m->second);
    }
  };
  fill(mesh.tris, 0);
  fill(mesh.quads, 1);
  fill(mesh.tets, 2);
  fill(mesh.hexes, 3);
  return mesh;
}

}  // namespace octomesh
