#include "mesh/exodus_io.h"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkDataArray.h>
#include <vtkExodusIIReader.h>
#include <vtkExodusIIWriter.h>
#include <vtkIdList.h>
#include <vtkIntArray.h>
#include <vtkMultiBlockDataSet.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnsignedIntArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtk_exodusII.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <vector>

#include "common/errors.h"
#include "mesh/mesh_utils.h"
#include "mesh/vtk_errors.h"

namespace octomesh {
namespace {

template <typename T>
using Ptr = vtkSmartPointer<T>;

constexpr int kVtkTypes[4] = {VTK_TRIANGLE, VTK_QUAD, VTK_TETRA, VTK_HEXAHEDRON};

/// Block id of every (cell type slot, material) pair, as write_exodus documents.
std::map<std::pair<int, std::int32_t>, int> block_ids(const Mesh& mesh) {
  std::set<std::int32_t> per_slot[4];
  auto collect = [&](const auto& block, int slot) {
    for (size_t i = 0; i < block.size(); ++i) per_slot[slot].insert(block.material_of(i));
  };
  collect(mesh.tris, 0);
  collect(mesh.quads, 1);
  collect(mesh.tets, 2);
  collect(mesh.hexes, 3);
  std::int32_t largest = 0;
  for (const auto& s : per_slot) {
    if (!s.empty()) largest = std::max(largest, *s.rbegin());
  }
  std::map<std::pair<int, std::int32_t>, int> ids;
  std::set<int> taken;
  int next = largest + 1;
  for (int slot = 0; slot < 4; ++slot) {
    for (std::int32_t m : per_slot[slot]) {
      int id = m;
      if (m < 1 || taken.count(m) > 0) id = next++;
      taken.insert(id);
      ids[{slot, m}] = id;
    }
  }
  return ids;
}

template <int N>
void add_block(const CellBlock<N>& block, int slot,
               const std::map<std::pair<int, std::int32_t>, int>& ids, vtkCellArray* cells,
               vtkUnsignedCharArray* types, vtkIntArray* block_id, vtkIntArray* material,
               vtkIntArray* index) {
  vtkIdType v[N];
  for (size_t i = 0; i < block.size(); ++i) {
    for (int k = 0; k < N; ++k) v[k] = block.cells[i][static_cast<size_t>(k)];
    cells->InsertNextCell(N, v);
    types->InsertNextValue(static_cast<unsigned char>(kVtkTypes[slot]));
    const std::int32_t m = block.material_of(i);
    block_id->InsertNextValue(ids.at({slot, m}));
    material->InsertNextValue(m);
    index->InsertNextValue(static_cast<int>(i));
  }
}

/// What vtkExodusIIReader gives in float only (it reads with a 4-byte computation word size):
/// the node coordinates and the element variables "material" and "octomesh_index", read here in
/// double through the same Exodus library.
struct ExactData {
  std::vector<Vec3> points;
  std::map<int, std::vector<double>> material;  // block id -> one value per element
  std::map<int, std::vector<double>> order;
  std::map<int, std::int64_t> block_size;  // block id -> number of elements
};

ExactData read_exact(const std::string& path) {
  int compute_word_size = 8;
  int io_word_size = 0;
  float version = 0;
  const int exo = ex_open(path.c_str(), EX_READ | EX_ALL_INT64_API, &compute_word_size,
                          &io_word_size, &version);
  if (exo < 0) throw InputError("'" + path + "': the Exodus library cannot open the file");
  ExactData out;
  ex_init_params init;
  bool ok = ex_get_init_ext(exo, &init) >= 0;
  const size_t n = ok ? static_cast<size_t>(init.num_nodes) : 0;
  std::vector<double> x(n), y(n), z(n, 0.0);
  ok = ok && (n == 0 ||
              ex_get_coord(exo, x.data(), y.data(), init.num_dim >= 3 ? z.data() : nullptr) >= 0);
  out.points.resize(n);
  for (size_t i = 0; i < n && ok; ++i) out.points[i] = Vec3(x[i], y[i], z[i]);
  int num_vars = 0;
  ok = ok && ex_get_variable_param(exo, EX_ELEM_BLOCK, &num_vars) >= 0;
  int material_var = 0;
  int order_var = 0;
  if (ok && num_vars > 0) {
    std::vector<std::vector<char>> names(static_cast<size_t>(num_vars),
                                         std::vector<char>(MAX_STR_LENGTH + 1, '\0'));
    std::vector<char*> pointers;
    for (auto& name : names) pointers.push_back(name.data());
    ok = ex_get_variable_names(exo, EX_ELEM_BLOCK, num_vars, pointers.data()) >= 0;
    for (int v = 0; v < num_vars && ok; ++v) {
      const std::string name(names[static_cast<size_t>(v)].data());
      if (name == "material") material_var = v + 1;
      if (name == "octomesh_index") order_var = v + 1;
    }
  }
  const int steps = ok ? static_cast<int>(ex_inquire_int(exo, EX_INQ_TIME)) : 0;
  const bool with_vars = steps > 0 && (material_var > 0 || order_var > 0);
  if (ok && init.num_elem_blk > 0) {
    std::vector<std::int64_t> ids(static_cast<size_t>(init.num_elem_blk));
    ok = ex_get_ids(exo, EX_ELEM_BLOCK, ids.data()) >= 0;
    for (std::int64_t id : ids) {
      if (!ok) break;
      char type[MAX_STR_LENGTH + 1] = {0};
      std::int64_t count = 0, per_entry = 0, edges = 0, faces = 0, attributes = 0;
      ok = ex_get_block(exo, EX_ELEM_BLOCK, id, type, &count, &per_entry, &edges, &faces,
                        &attributes) >= 0;
      out.block_size[static_cast<int>(id)] = count;
      if (!with_vars) continue;
      for (auto [var, target] :
           {std::make_pair(material_var, &out.material), std::make_pair(order_var, &out.order)}) {
        if (!ok || var == 0 || count == 0) continue;
        std::vector<double>& values = (*target)[static_cast<int>(id)];
        values.resize(static_cast<size_t>(count));
        ok = ex_get_var(exo, 1, EX_ELEM_BLOCK, var, id, count, values.data()) >= 0;
      }
    }
  }
  ex_close(exo);
  if (!ok) throw InputError("'" + path + "': corrupt Exodus II file (the Exodus library fails)");
  return out;
}

struct ReadCell {
  long long order;  // octomesh_index, else the running count
  std::array<std::int32_t, 8> nodes;
  std::int32_t material;
};

int slot_of_vtk_type(int type) {
  switch (type) {
    case VTK_TRIANGLE:
      return 0;
    case VTK_QUAD:
      return 1;
    case VTK_TETRA:
      return 2;
    case VTK_HEXAHEDRON:
      return 3;
    default:
      return -1;
  }
}

template <int N>
void fill(CellBlock<N>& block, std::vector<ReadCell>& cells) {
  std::stable_sort(cells.begin(), cells.end(),
                   [](const ReadCell& a, const ReadCell& b) { return a.order < b.order; });
  for (const ReadCell& c : cells) {
    std::array<std::int32_t, N> cell;
    std::copy(c.nodes.begin(), c.nodes.begin() + N, cell.begin());
    block.add(cell, c.material);
  }
}

}  // namespace

void write_exodus(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  const auto ids = block_ids(mesh);
  auto grid = Ptr<vtkUnstructuredGrid>::New();
  auto points = Ptr<vtkPoints>::New();
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(mesh.points.size()));
  for (size_t i = 0; i < mesh.points.size(); ++i) {
    points->SetPoint(static_cast<vtkIdType>(i), mesh.points[i].data());
  }
  grid->SetPoints(points);
  auto cells = Ptr<vtkCellArray>::New();
  auto types = Ptr<vtkUnsignedCharArray>::New();
  auto block_id = Ptr<vtkIntArray>::New();
  block_id->SetName("ElementBlockIds");
  auto material = Ptr<vtkIntArray>::New();
  material->SetName("material");
  auto index = Ptr<vtkIntArray>::New();
  index->SetName("octomesh_index");
  add_block(mesh.tris, 0, ids, cells, types, block_id, material, index);
  add_block(mesh.quads, 1, ids, cells, types, block_id, material, index);
  add_block(mesh.tets, 2, ids, cells, types, block_id, material, index);
  add_block(mesh.hexes, 3, ids, cells, types, block_id, material, index);
  grid->SetCells(types, cells);
  grid->GetCellData()->AddArray(block_id);
  grid->GetCellData()->AddArray(material);
  grid->GetCellData()->AddArray(index);
  if (!mesh.point_tags.empty()) {
    auto tags = Ptr<vtkUnsignedIntArray>::New();
    tags->SetName("tags");
    for (std::uint32_t t : mesh.point_tags) tags->InsertNextValue(t);
    grid->GetPointData()->AddArray(tags);
  }
  auto writer = Ptr<vtkExodusIIWriter>::New();
  vtkio::VtkErrors errors;
  errors.watch(writer);
  writer->SetFileName(path.c_str());
  writer->SetInputData(grid);
  writer->SetStoreDoubles(1);
  writer->SetIgnoreMetaDataWarning(true);
  writer->SetBlockIdArrayName("ElementBlockIds");
  writer->WriteOutBlockIdArrayOff();
  const int ok = writer->Write();
  if (ok != 1 || errors.failed()) {
    throw InputError("'" + path + "': VTK could not write the Exodus file: " +
                     (errors.failed() ? errors.message() : std::string("unknown error")));
  }
}

Mesh read_exodus(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError("'" + path + "': no such file (expected an existing Exodus II file)");
  }
  auto reader = Ptr<vtkExodusIIReader>::New();
  vtkio::VtkErrors errors;
  errors.watch(reader);
  if (reader->CanReadFile(path.c_str()) == 0) {
    throw InputError("'" + path + "': not a readable Exodus II file (corrupt or truncated?)");
  }
  reader->SetFileName(path.c_str());
  reader->UpdateInformation();
  if (errors.failed()) {
    throw InputError("'" + path + "': corrupt or truncated Exodus II file: " + errors.message());
  }
  reader->SetAllArrayStatus(vtkExodusIIReader::ELEM_BLOCK, 1);
  reader->SetAllArrayStatus(vtkExodusIIReader::NODAL, 1);
  reader->GenerateImplicitNodeIdArrayOn();
  reader->Update();
  if (errors.failed()) {
    throw InputError("'" + path + "': corrupt or truncated Exodus II file: " + errors.message());
  }
  const ExactData exact = read_exact(path);
  const vtkIdType total_nodes = reader->GetTotalNumberOfNodes();
  if (static_cast<size_t>(total_nodes) != exact.points.size()) {
    throw InputError("'" + path + "': VTK reads " + std::to_string(total_nodes) +
                     " nodes, the Exodus library " + std::to_string(exact.points.size()));
  }
  Mesh mesh;
  mesh.points = exact.points;
  std::vector<char> seen(static_cast<size_t>(total_nodes), 0);
  std::vector<std::uint32_t> tags;
  std::vector<ReadCell> cells[4];

  auto* root = vtkMultiBlockDataSet::SafeDownCast(reader->GetOutput());
  auto* element_blocks = root != nullptr && root->GetNumberOfBlocks() > 0
                             ? vtkMultiBlockDataSet::SafeDownCast(root->GetBlock(0))
                             : nullptr;
  const unsigned blocks = element_blocks != nullptr ? element_blocks->GetNumberOfBlocks() : 0;
  auto ids = Ptr<vtkIdList>::New();
  for (unsigned b = 0; b < blocks; ++b) {
    auto* grid = vtkUnstructuredGrid::SafeDownCast(element_blocks->GetBlock(b));
    if (grid == nullptr) continue;
    vtkDataArray* node_id = grid->GetPointData()->GetArray("ImplicitNodeId");
    vtkDataArray* point_tags = grid->GetPointData()->GetArray("tags");
    const int block_id = reader->GetObjectId(vtkExodusIIReader::ELEM_BLOCK, static_cast<int>(b));
    const auto size = exact.block_size.find(block_id);
    if (size == exact.block_size.end() || size->second != grid->GetNumberOfCells() ||
        (node_id == nullptr && grid->GetNumberOfCells() > 0)) {
      throw InputError("'" + path + "': corrupt or truncated Exodus II file: VTK read " +
                       std::to_string(grid->GetNumberOfCells()) + " of the " +
                       std::to_string(size == exact.block_size.end() ? -1 : size->second) +
                       " elements of element block " + std::to_string(block_id));
    }
    // Block-local points -> file node indices (ImplicitNodeId is 1-based).
    std::vector<std::int32_t> local(static_cast<size_t>(grid->GetNumberOfPoints()));
    for (vtkIdType p = 0; p < grid->GetNumberOfPoints(); ++p) {
      const long long id = static_cast<long long>(node_id->GetTuple1(p)) - 1;
      if (id < 0 || id >= total_nodes) {
        throw InputError("'" + path + "': node number " + std::to_string(id + 1) + " outside 1.." +
                         std::to_string(total_nodes));
      }
      local[static_cast<size_t>(p)] = static_cast<std::int32_t>(id);
      seen[static_cast<size_t>(id)] = 1;
      if (point_tags != nullptr) {
        tags.resize(static_cast<size_t>(total_nodes), 0);
        tags[static_cast<size_t>(id)] = static_cast<std::uint32_t>(point_tags->GetTuple1(p));
      }
    }
    const auto exact_material = exact.material.find(block_id);
    const auto exact_order = exact.order.find(block_id);
    const std::vector<double>* block_material =
        exact_material != exact.material.end() ? &exact_material->second : nullptr;
    const std::vector<double>* block_order =
        exact_order != exact.order.end() ? &exact_order->second : nullptr;
    for (const std::vector<double>* values : {block_material, block_order}) {
      if (values != nullptr && values->size() != static_cast<size_t>(grid->GetNumberOfCells())) {
        throw InputError("'" + path + "': element block " + std::to_string(block_id) + " has " +
                         std::to_string(grid->GetNumberOfCells()) + " cells in VTK but " +
                         std::to_string(values->size()) + " values");
      }
    }
    for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
      const int type = grid->GetCellType(c);
      const int slot = slot_of_vtk_type(type);
      if (slot < 0) {
        throw InputError("'" + path + "': element block " + std::to_string(block_id) +
                         " holds VTK cell type " + std::to_string(type) +
                         " (octomesh reads triangles, quads, tetrahedra and hexahedra)");
      }
      grid->GetCellPoints(c, ids);
      ReadCell cell;
      const size_t ci = static_cast<size_t>(c);
      cell.order = block_order != nullptr ? static_cast<long long>((*block_order)[ci])
                                          : static_cast<long long>(cells[slot].size());
      for (vtkIdType k = 0; k < ids->GetNumberOfIds() && k < 8; ++k) {
        cell.nodes[static_cast<size_t>(k)] = local[static_cast<size_t>(ids->GetId(k))];
      }
      cell.material =
          block_material != nullptr ? static_cast<std::int32_t>((*block_material)[ci]) : block_id;
      cells[slot].push_back(cell);
    }
  }
  if (!tags.empty()) mesh.point_tags = tags;
  fill(mesh.tris, cells[0]);
  fill(mesh.quads, cells[1]);
  fill(mesh.tets, cells[2]);
  fill(mesh.hexes, cells[3]);
  if (std::find(seen.begin(), seen.end(), 0) != seen.end()) mesh = remove_unused_points(mesh);
  return mesh;
}

}  // namespace octomesh
