#include "mesh/gmsh_io.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <unordered_map>
#include <vector>

#include "mesh/format_util.h"
#include "mesh/mesh_utils.h"

namespace octomesh {
namespace {

constexpr int kTypeLine = 1;
constexpr int kTypeTri = 2;
constexpr int kTypeQuad = 3;
constexpr int kTypeTet = 4;
constexpr int kTypeHex = 5;
constexpr int kTypePoint = 15;

// ---- writing ------------------------------------------------------------------------------

/// Gmsh physical tags of the materials: the id itself when >= 1, fresh tags above the largest
/// material for ids <= 0.
std::map<std::int32_t, int> physical_tags(const std::vector<std::int32_t>& materials) {
  std::map<std::int32_t, int> tags;
  int next = 1;
  for (std::int32_t m : materials) next = std::max(next, m + 1);
  for (std::int32_t m : materials) tags[m] = m >= 1 ? m : next++;
  return tags;
}

struct Entity {
  int dim = 0;
  int tag = 0;
  std::int32_t material = 0;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
};

template <int N>
void grow_entities(const CellBlock<N>& block, const Mesh& mesh,
                   std::map<std::int32_t, Entity>& entities) {
  for (size_t i = 0; i < block.size(); ++i) {
    Entity& e = entities[block.material_of(i)];
    for (std::int32_t v : block.cells[i]) {
      e.lo = e.lo.cwiseMin(mesh.points[static_cast<size_t>(v)]);
      e.hi = e.hi.cwiseMax(mesh.points[static_cast<size_t>(v)]);
    }
  }
}

template <int N>
std::vector<std::int32_t> block_materials(const CellBlock<N>& block) {
  std::vector<std::int32_t> m;
  if (block.empty()) return m;
  if (block.material.empty()) return {0};
  m = block.material;
  std::sort(m.begin(), m.end());
  m.erase(std::unique(m.begin(), m.end()), m.end());
  return m;
}

void append_entity(std::string& out, const Entity& e, int physical) {
  io::append_int(out, e.tag);
  for (int k = 0; k < 3; ++k) {
    out += ' ';
    io::append_double(out, e.lo[k]);
  }
  for (int k = 0; k < 3; ++k) {
    out += ' ';
    io::append_double(out, e.hi[k]);
  }
  out += " 1 ";
  io::append_int(out, physical);
  out += " 0\n";
}

/// Appends the element blocks of one cell type: one block per entity (material), elements in the
/// mesh's order, tags from `first_tag`.
template <int N>
void append_element_blocks(std::string& out, const CellBlock<N>& block, int dim, int type,
                           const std::map<std::int32_t, Entity>& entities, long long first_tag) {
  for (const auto& [material, entity] : entities) {
    size_t count = 0;
    for (size_t i = 0; i < block.size(); ++i) count += block.material_of(i) == material;
    if (count == 0) continue;
    io::append_int(out, dim);
    out += ' ';
    io::append_int(out, entity.tag);
    out += ' ';
    io::append_int(out, type);
    out += ' ';
    io::append_int(out, static_cast<long long>(count));
    out += '\n';
    for (size_t i = 0; i < block.size(); ++i) {
      if (block.material_of(i) != material) continue;
      io::append_int(out, first_tag + static_cast<long long>(i));
      for (std::int32_t v : block.cells[i]) {
        out += ' ';
        io::append_int(out, v + 1);
      }
      out += '\n';
    }
  }
}

template <int N>
size_t count_blocks(const CellBlock<N>& block, const std::map<std::int32_t, Entity>& entities) {
  size_t n = 0;
  for (const auto& entry : entities) {
    for (size_t i = 0; i < block.size(); ++i) {
      if (block.material_of(i) == entry.first) {
        ++n;
        break;
      }
    }
  }
  return n;
}

// ---- reading ------------------------------------------------------------------------------

struct RawCell {
  long long tag;
  std::array<long long, 8> nodes;
  int physical;  // -1: no physical group
  int dim;
};

struct GmshData {
  std::map<std::pair<int, int>, std::string> physical_names;  // (dim, tag) -> name
  std::map<std::pair<int, int>, int> entity_physical;         // (dim, entity tag) -> physical
  std::vector<Vec3> points;
  std::vector<long long> node_tags;  // one per point, in file order until index_nodes
  std::unordered_map<long long, std::int32_t> node_index;  // node tag -> point index
  std::vector<RawCell> cells[4];                           // tri, quad, tet, hex
};

int node_count(int type) {
  switch (type) {
    case kTypePoint:
      return 1;
    case kTypeLine:
      return 2;
    case kTypeTri:
      return 3;
    case kTypeQuad:
      return 4;
    case kTypeTet:
      return 4;
    case kTypeHex:
      return 8;
    default:
      return -1;
  }
}

int slot_of(int type) {
  switch (type) {
    case kTypeTri:
      return 0;
    case kTypeQuad:
      return 1;
    case kTypeTet:
      return 2;
    case kTypeHex:
      return 3;
    default:
      return -1;
  }
}

int dim_of_type(int type) {
  return type == kTypePoint ? 0 : type == kTypeLine ? 1 : type <= 3 ? 2 : 3;
}

[[noreturn]] void unsupported_type(io::TextCursor& in, long long type) {
  in.fail("element type " + std::to_string(type) +
          " is not supported (octomesh reads 2 = triangle, 3 = quadrangle, 4 = tetrahedron, "
          "5 = hexahedron; 1 = line and 15 = point are skipped)");
}

void expect(io::TextCursor& in, std::string_view want) {
  const std::string_view got = in.need(std::string(want).c_str());
  if (got != want) {
    in.fail("found '" + std::string(got) + "', expected '" + std::string(want) + "'");
  }
}

long long need_count(io::TextCursor& in, const char* what) {
  const long long n = in.need_int(what);
  if (n < 0) in.fail(std::string("negative ") + what + " " + std::to_string(n));
  return n;
}

void read_physical_names(io::TextCursor& in, GmshData& data) {
  const long long n = need_count(in, "the number of physical names");
  in.rest_of_line();
  for (long long i = 0; i < n; ++i) {
    const int dim = static_cast<int>(in.need_int("a physical group dimension"));
    const int tag = static_cast<int>(in.need_int("a physical tag"));
    std::string name(in.rest_of_line());
    if (name.size() >= 2 && name.front() == '"' && name.back() == '"') {
      name = name.substr(1, name.size() - 2);
    }
    data.physical_names[{dim, tag}] = name;
  }
  expect(in, "$EndPhysicalNames");
}

void read_entities(io::TextCursor& in, GmshData& data) {
  long long counts[4];
  for (long long& c : counts) c = need_count(in, "an entity count");
  for (int dim = 0; dim < 4; ++dim) {
    for (long long i = 0; i < counts[dim]; ++i) {
      const int tag = static_cast<int>(in.need_int("an entity tag"));
      const int coords = dim == 0 ? 3 : 6;
      for (int k = 0; k < coords; ++k) in.need_double("an entity bounding box coordinate");
      const long long nphys = need_count(in, "the number of physical tags");
      for (long long p = 0; p < nphys; ++p) {
        const int phys = static_cast<int>(in.need_int("a physical tag"));
        if (p == 0) data.entity_physical[{dim, tag}] = std::abs(phys);
      }
      if (dim > 0) {
        const long long nbound = need_count(in, "the number of bounding entities");
        for (long long b = 0; b < nbound; ++b) in.need_int("a bounding entity tag");
      }
    }
  }
  expect(in, "$EndEntities");
}

void add_node(io::TextCursor& in, GmshData& data, long long tag, const Vec3& p) {
  if (data.points.size() >= static_cast<size_t>(std::numeric_limits<std::int32_t>::max())) {
    in.fail("too many nodes for 32-bit indices");
  }
  data.node_tags.push_back(tag);
  data.points.push_back(p);
}

/// Orders the points by node tag (the order Gmsh numbers them in) and maps tags to indices.
void index_nodes(const std::string& path, GmshData& data) {
  const size_t n = data.points.size();
  if (!std::is_sorted(data.node_tags.begin(), data.node_tags.end())) {
    std::vector<size_t> order(n);
    for (size_t i = 0; i < n; ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return data.node_tags[a] < data.node_tags[b]; });
    std::vector<Vec3> points(n);
    std::vector<long long> tags(n);
    for (size_t i = 0; i < n; ++i) {
      points[i] = data.points[order[i]];
      tags[i] = data.node_tags[order[i]];
    }
    data.points = std::move(points);
    data.node_tags = std::move(tags);
  }
  data.node_index.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    if (i > 0 && data.node_tags[i] == data.node_tags[i - 1]) {
      throw InputError("'" + path + "': node tag " + std::to_string(data.node_tags[i]) +
                       " appears twice in $Nodes");
    }
    data.node_index.emplace(data.node_tags[i], static_cast<std::int32_t>(i));
  }
}

void read_nodes_41(io::TextCursor& in, GmshData& data) {
  const long long blocks = need_count(in, "the number of node blocks");
  const long long total = need_count(in, "the number of nodes");
  in.need_int("the smallest node tag");
  in.need_int("the largest node tag");
  data.points.reserve(static_cast<size_t>(std::min<long long>(total, 1LL << 26)));
  data.node_tags.reserve(static_cast<size_t>(std::min<long long>(total, 1LL << 26)));
  std::vector<long long> tags;
  for (long long b = 0; b < blocks; ++b) {
    const long long dim = in.need_int("a node block's entity dimension");
    in.need_int("a node block's entity tag");
    const long long parametric = in.need_int("a node block's parametric flag");
    const long long n = need_count(in, "the number of nodes in the block");
    tags.resize(static_cast<size_t>(n));
    for (long long& t : tags) t = in.need_int("a node tag");
    const int extra = parametric != 0 ? static_cast<int>(dim) : 0;
    for (long long t : tags) {
      Vec3 p;
      for (int k = 0; k < 3; ++k) p[k] = in.need_double("a node coordinate");
      for (int k = 0; k < extra; ++k) in.need_double("a parametric coordinate");
      add_node(in, data, t, p);
    }
  }
  if (static_cast<long long>(data.points.size()) != total) {
    in.fail("$Nodes announces " + std::to_string(total) + " nodes but its blocks hold " +
            std::to_string(data.points.size()));
  }
  expect(in, "$EndNodes");
}

void read_nodes_22(io::TextCursor& in, GmshData& data) {
  const long long n = need_count(in, "the number of nodes");
  data.points.reserve(static_cast<size_t>(std::min<long long>(n, 1LL << 26)));
  for (long long i = 0; i < n; ++i) {
    const long long tag = in.need_int("a node tag");
    Vec3 p;
    for (int k = 0; k < 3; ++k) p[k] = in.need_double("a node coordinate");
    add_node(in, data, tag, p);
  }
  expect(in, "$EndNodes");
}

void read_element(io::TextCursor& in, GmshData& data, int type, long long tag, int physical) {
  const int slot = slot_of(type);
  const int n = node_count(type);
  RawCell cell{tag, {}, physical, dim_of_type(type)};
  for (int k = 0; k < n; ++k) {
    const long long node = in.need_int("an element node tag");
    if (slot >= 0) cell.nodes[static_cast<size_t>(k)] = node;
  }
  if (slot >= 0) data.cells[slot].push_back(cell);
}

void read_elements_41(io::TextCursor& in, GmshData& data) {
  const long long blocks = need_count(in, "the number of element blocks");
  need_count(in, "the number of elements");
  in.need_int("the smallest element tag");
  in.need_int("the largest element tag");
  for (long long b = 0; b < blocks; ++b) {
    const int dim = static_cast<int>(in.need_int("an element block's entity dimension"));
    const int entity = static_cast<int>(in.need_int("an element block's entity tag"));
    const long long type = in.need_int("an element type");
    const long long n = need_count(in, "the number of elements in the block");
    if (node_count(static_cast<int>(type)) < 0) unsupported_type(in, type);
    const auto phys = data.entity_physical.find({dim, entity});
    const int physical = phys == data.entity_physical.end() ? -1 : phys->second;
    for (long long i = 0; i < n; ++i) {
      const long long tag = in.need_int("an element tag");
      read_element(in, data, static_cast<int>(type), tag, physical);
    }
  }
  expect(in, "$EndElements");
}

void read_elements_22(io::TextCursor& in, GmshData& data) {
  const long long n = need_count(in, "the number of elements");
  for (long long i = 0; i < n; ++i) {
    const long long tag = in.need_int("an element tag");
    const long long type = in.need_int("an element type");
    if (node_count(static_cast<int>(type)) < 0) unsupported_type(in, type);
    const long long ntags = need_count(in, "the number of element tags");
    int physical = -1;
    for (long long t = 0; t < ntags; ++t) {
      const long long value = in.need_int("an element tag value");
      if (t == 0) physical = static_cast<int>(value);
    }
    read_element(in, data, static_cast<int>(type), tag, physical);
  }
  expect(in, "$EndElements");
}

void skip_section(io::TextCursor& in, std::string_view name) {
  const std::string end = "$End" + std::string(name.substr(1));
  std::string_view line;
  while (in.next_line(line)) {
    size_t start = line.find_first_not_of(" \t");
    if (start != std::string_view::npos && line.substr(start) == end) return;
  }
  in.fail("section " + std::string(name) + " has no " + end);
}

/// Material of a physical group: the id in its "material_<id>" name, else the tag itself.
std::int32_t material_of(const GmshData& data, int dim, int physical) {
  if (physical < 0) return 0;
  const auto name = data.physical_names.find({dim, physical});
  if (name != data.physical_names.end()) {
    const std::string prefix = "material_";
    const std::string& s = name->second;
    if (s.size() > prefix.size() && s.compare(0, prefix.size(), prefix) == 0) {
      try {
        size_t used = 0;
        const long long m = std::stoll(s.substr(prefix.size()), &used);
        if (used == s.size() - prefix.size()) return static_cast<std::int32_t>(m);
      } catch (const std::exception&) {
        // Not one of ours: fall back to the physical tag.
      }
    }
  }
  return physical;
}

template <int N>
void fill_block(const std::string& path, GmshData& data, std::vector<RawCell>& raw,
                CellBlock<N>& block) {
  std::stable_sort(raw.begin(), raw.end(),
                   [](const RawCell& a, const RawCell& b) { return a.tag < b.tag; });
  for (const RawCell& c : raw) {
    std::array<std::int32_t, N> cell;
    for (int k = 0; k < N; ++k) {
      const auto it = data.node_index.find(c.nodes[static_cast<size_t>(k)]);
      if (it == data.node_index.end()) {
        throw InputError("'" + path + "': element " + std::to_string(c.tag) + " references node " +
                         std::to_string(c.nodes[static_cast<size_t>(k)]) +
                         ", which is not in $Nodes");
      }
      cell[static_cast<size_t>(k)] = it->second;
    }
    block.add(cell, material_of(data, c.dim, c.physical));
  }
}

}  // namespace

void write_gmsh(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  // Entities: per dimension, one per material, tags 1, 2, ... in material order.
  std::map<std::int32_t, Entity> surfaces;
  std::map<std::int32_t, Entity> volumes;
  grow_entities(mesh.tris, mesh, surfaces);
  grow_entities(mesh.quads, mesh, surfaces);
  grow_entities(mesh.tets, mesh, volumes);
  grow_entities(mesh.hexes, mesh, volumes);
  int tag = 1;
  for (auto& [m, e] : surfaces) e = {2, tag++, m, e.lo, e.hi};
  tag = 1;
  for (auto& [m, e] : volumes) e = {3, tag++, m, e.lo, e.hi};
  const std::map<std::int32_t, int> phys = physical_tags(mesh_materials(mesh));

  io::OutputFile file(path);
  std::string out;
  out.reserve(1 << 20);
  out += "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";
  out += "$PhysicalNames\n";
  io::append_int(out, static_cast<long long>(surfaces.size() + volumes.size()));
  out += '\n';
  for (const auto* entities : {&surfaces, &volumes}) {
    for (const auto& [m, e] : *entities) {
      io::append_int(out, e.dim);
      out += ' ';
      io::append_int(out, phys.at(m));
      out += " \"material_";
      io::append_int(out, m);
      out += "\"\n";
    }
  }
  out += "$EndPhysicalNames\n$Entities\n";
  const bool no_entity = surfaces.empty() && volumes.empty();
  out += no_entity ? "1 0 " : "0 0 ";
  io::append_int(out, static_cast<long long>(surfaces.size()));
  out += ' ';
  io::append_int(out, static_cast<long long>(volumes.size()));
  out += '\n';
  if (no_entity) out += "1 0 0 0 0\n";  // a point entity to hold the nodes of a cell-less mesh
  for (const auto& entry : surfaces) append_entity(out, entry.second, phys.at(entry.first));
  for (const auto& entry : volumes) append_entity(out, entry.second, phys.at(entry.first));
  out += "$EndEntities\n";

  // All nodes in one block, on the first volume (else surface) entity.
  const Entity holder = !volumes.empty()    ? volumes.begin()->second
                        : !surfaces.empty() ? surfaces.begin()->second
                                            : Entity{0, 1, 0, {}, {}};
  const long long n = static_cast<long long>(mesh.points.size());
  out += "$Nodes\n";
  out += n > 0 ? "1 " : "0 ";
  io::append_int(out, n);
  out += n > 0 ? " 1 " : " 0 ";
  io::append_int(out, n);
  out += '\n';
  if (n > 0) {
    io::append_int(out, holder.dim);
    out += ' ';
    io::append_int(out, holder.tag);
    out += " 0 ";
    io::append_int(out, n);
    out += '\n';
    for (long long i = 1; i <= n; ++i) {
      io::append_int(out, i);
      out += '\n';
      io::flush_when_full(out, file);
    }
    for (const Vec3& p : mesh.points) {
      io::append_xyz(out, p.x(), p.y(), p.z());
      out += '\n';
      io::flush_when_full(out, file);
    }
  }
  out += "$EndNodes\n";
  file.write(out);
  out.clear();

  const long long total = static_cast<long long>(mesh.cell_count());
  const size_t blocks = count_blocks(mesh.tris, surfaces) + count_blocks(mesh.quads, surfaces) +
                        count_blocks(mesh.tets, volumes) + count_blocks(mesh.hexes, volumes);
  out += "$Elements\n";
  io::append_int(out, static_cast<long long>(blocks));
  out += ' ';
  io::append_int(out, total);
  out += total > 0 ? " 1 " : " 0 ";
  io::append_int(out, total);
  out += '\n';
  long long first = 1;
  append_element_blocks(out, mesh.tris, 2, kTypeTri, surfaces, first);
  first += static_cast<long long>(mesh.tris.size());
  append_element_blocks(out, mesh.quads, 2, kTypeQuad, surfaces, first);
  first += static_cast<long long>(mesh.quads.size());
  append_element_blocks(out, mesh.tets, 3, kTypeTet, volumes, first);
  first += static_cast<long long>(mesh.tets.size());
  append_element_blocks(out, mesh.hexes, 3, kTypeHex, volumes, first);
  out += "$EndElements\n";
  file.write(out);
  file.close();
}

Mesh read_gmsh(const std::string& path) {
  const std::string text = io::read_file(path);
  io::TextCursor in(path, text);
  GmshData data;
  std::string_view token;
  if (!in.next(token) || token != "$MeshFormat") {
    in.fail("not a Gmsh file: expected '$MeshFormat' at the start");
  }
  const std::string version(in.need("the format version"));
  if (version != "4.1" && version != "2.2" && version != "2.1" && version != "2") {
    in.fail("MSH version " + version + " is not supported (octomesh reads 4.1 and 2.2)");
  }
  const bool v4 = version == "4.1";
  if (in.need_int("the file type") != 0) {
    in.fail("binary MSH files are not supported (save the mesh as ASCII MSH 4.1 or 2.2)");
  }
  in.need_int("the data size");
  expect(in, "$EndMeshFormat");
  bool have_nodes = false;
  bool have_elements = false;
  while (in.next(token)) {
    if (token.empty() || token[0] != '$') {
      in.fail("found '" + std::string(token) + "', expected a section such as $Nodes");
    }
    in.rest_of_line();
    if (token == "$PhysicalNames") {
      read_physical_names(in, data);
    } else if (token == "$Entities" && v4) {
      read_entities(in, data);
    } else if (token == "$Nodes") {
      if (have_nodes) in.fail("a second $Nodes section");
      v4 ? read_nodes_41(in, data) : read_nodes_22(in, data);
      have_nodes = true;
    } else if (token == "$Elements") {
      if (have_elements) in.fail("a second $Elements section");
      v4 ? read_elements_41(in, data) : read_elements_22(in, data);
      have_elements = true;
    } else {
      skip_section(in, token);
    }
  }
  if (!have_nodes) in.fail("no $Nodes section");
  if (!have_elements) in.fail("no $Elements section");
  index_nodes(path, data);
  Mesh mesh;
  mesh.points = std::move(data.points);
  fill_block(path, data, data.cells[0], mesh.tris);
  fill_block(path, data, data.cells[1], mesh.quads);
  fill_block(path, data, data.cells[2], mesh.tets);
  fill_block(path, data, data.cells[3], mesh.hexes);
  return mesh;
}

}  // namespace octomesh
