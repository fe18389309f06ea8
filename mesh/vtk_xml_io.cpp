#include "mesh/vtk_xml_io.h"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkDataArray.h>
#include <vtkExecutive.h>
#include <vtkIdList.h>
#include <vtkIntArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnsignedIntArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>
#include <vtkXMLUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include <array>
#include <cstdint>
#include <filesystem>

#include "common/errors.h"
#include "mesh/format_util.h"
#include "mesh/mesh_utils.h"
#include "mesh/vtk_convert.h"
#include "mesh/vtk_errors.h"

namespace octomesh {
namespace {

template <typename T>
using Ptr = vtkSmartPointer<T>;

Ptr<vtkPoints> make_points(const Mesh& mesh) {
  auto points = Ptr<vtkPoints>::New();
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(mesh.points.size()));
  for (size_t i = 0; i < mesh.points.size(); ++i) {
    points->SetPoint(static_cast<vtkIdType>(i), mesh.points[i].data());
  }
  return points;
}

template <int N>
void add_cells(const CellBlock<N>& block, int vtk_type, vtkCellArray* cells,
               vtkUnsignedCharArray* types) {
  vtkIdType ids[N];
  for (const auto& c : block.cells) {
    for (int k = 0; k < N; ++k) ids[k] = c[static_cast<size_t>(k)];
    cells->InsertNextCell(N, ids);
    if (types != nullptr) types->InsertNextValue(static_cast<unsigned char>(vtk_type));
  }
}

template <int N>
void add_materials(const CellBlock<N>& block, vtkIntArray* material, vtkIntArray* other) {
  for (size_t i = 0; i < block.size(); ++i) {
    material->InsertNextValue(block.material_of(i));
    if (other != nullptr) {
      other->InsertNextValue(block.other_material.empty() ? -1 : block.other_material[i]);
    }
  }
}

/// Cell and point arrays of the mesh, for the blocks selected (the volume blocks only for .vtu).
void add_arrays(const Mesh& mesh, bool volumes, vtkDataSet* data) {
  auto material = Ptr<vtkIntArray>::New();
  material->SetName("material");
  const bool has_other =
      !mesh.tris.other_material.empty() || !mesh.quads.other_material.empty() ||
      (volumes && (!mesh.tets.other_material.empty() || !mesh.hexes.other_material.empty()));
  Ptr<vtkIntArray> other;
  if (has_other) {
    other = Ptr<vtkIntArray>::New();
    other->SetName("other_material");
  }
  add_materials(mesh.tris, material, other);
  add_materials(mesh.quads, material, other);
  if (volumes) {
    add_materials(mesh.tets, material, other);
    add_materials(mesh.hexes, material, other);
  }
  data->GetCellData()->AddArray(material);
  if (has_other) data->GetCellData()->AddArray(other);
  if (!mesh.point_tags.empty()) {
    auto tags = Ptr<vtkUnsignedIntArray>::New();
    tags->SetName("tags");
    tags->SetNumberOfValues(static_cast<vtkIdType>(mesh.point_tags.size()));
    for (size_t i = 0; i < mesh.point_tags.size(); ++i) {
      tags->SetValue(static_cast<vtkIdType>(i), mesh.point_tags[i]);
    }
    data->GetPointData()->AddArray(tags);
  }
}

template <typename Writer>
void run_writer(Writer* writer, vtkDataObject* data, const std::string& path) {
  vtkio::VtkErrors errors;
  errors.watch(writer);
  writer->SetFileName(path.c_str());
  writer->SetInputData(data);
  writer->SetDataModeToAppended();
  writer->EncodeAppendedDataOff();
  writer->SetCompressorTypeToZLib();
  // zlib level 1: about 4 times faster than VTK's default level on meshes of millions of cells,
  // for files some 10 % larger; every VTK reader reads it.
  writer->SetCompressionLevel(1);
  writer->SetHeaderTypeToUInt64();  // block headers of arrays beyond 4 GiB
  const int ok = writer->Write();
  if (ok != 1 || errors.failed()) {
    throw InputError("'" + path + "': VTK could not write the file: " +
                     (errors.failed() ? errors.message() : std::string("unknown error")));
  }
}

/// Runs a VTK XML reader on `path`; throws InputError when VTK reports an error.
template <typename Reader>
void run_reader(Reader* reader, const std::string& path, const char* kind) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError("'" + path + "': no such file (expected an existing " + kind + " file)");
  }
  vtkio::VtkErrors errors;
  errors.watch(reader);
  errors.watch(reader->GetExecutive());
  reader->SetReaderErrorObserver(errors.observer());
  reader->SetParserErrorObserver(errors.observer());
  if (reader->CanReadFile(path.c_str()) == 0) {
    throw InputError("'" + path + "': not a readable VTK XML " + kind + " file");
  }
  reader->SetFileName(path.c_str());
  reader->Update();
  if (errors.failed()) {
    throw InputError("'" + path + "': corrupt or truncated " + kind + " file: " + errors.message());
  }
}

struct CellArrays {
  vtkDataArray* material = nullptr;
  vtkDataArray* other = nullptr;
};

CellArrays find_arrays(vtkDataSet* data, Mesh& mesh, const std::string& path) {
  CellArrays a;
  a.material = data->GetCellData()->GetArray("material");
  a.other = data->GetCellData()->GetArray("other_material");
  vtkDataArray* tags = data->GetPointData()->GetArray("tags");
  if (tags != nullptr) {
    if (tags->GetNumberOfTuples() != static_cast<vtkIdType>(mesh.points.size())) {
      throw InputError("'" + path + "': point data 'tags' has " +
                       std::to_string(tags->GetNumberOfTuples()) + " values for " +
                       std::to_string(mesh.points.size()) + " points");
    }
    mesh.point_tags.resize(mesh.points.size());
    for (size_t i = 0; i < mesh.points.size(); ++i) {
      mesh.point_tags[i] = static_cast<std::uint32_t>(tags->GetTuple1(static_cast<vtkIdType>(i)));
    }
  }
  return a;
}

template <int N>
void add_cell(CellBlock<N>& block, const vtkIdType* ids, const int* order, vtkIdType cell,
              const CellArrays& arrays, bool surface) {
  std::array<std::int32_t, N> c;
  for (int k = 0; k < N; ++k) c[static_cast<size_t>(k)] = static_cast<std::int32_t>(ids[order[k]]);
  const std::int32_t m =
      arrays.material != nullptr ? static_cast<std::int32_t>(arrays.material->GetTuple1(cell)) : 0;
  block.add(c, m);
  if (surface && arrays.other != nullptr) {
    block.other_material.push_back(static_cast<std::int32_t>(arrays.other->GetTuple1(cell)));
  }
}

void read_points(vtkPointSet* data, Mesh& mesh) {
  const vtkIdType n = data->GetNumberOfPoints();
  mesh.points.resize(static_cast<size_t>(n));
  for (vtkIdType i = 0; i < n; ++i) data->GetPoint(i, mesh.points[static_cast<size_t>(i)].data());
}

void check_arrays(const CellArrays& arrays, vtkIdType cells, const std::string& path) {
  for (vtkDataArray* a : {arrays.material, arrays.other}) {
    if (a != nullptr && a->GetNumberOfTuples() != cells) {
      throw InputError("'" + path + "': cell data '" + a->GetName() + "' has " +
                       std::to_string(a->GetNumberOfTuples()) + " values for " +
                       std::to_string(cells) + " cells");
    }
  }
}

constexpr int kIdentity[8] = {0, 1, 2, 3, 4, 5, 6, 7};
constexpr int kPixelToQuad[4] = {0, 1, 3, 2};
constexpr int kVoxelToHex[8] = {0, 1, 3, 2, 4, 5, 7, 6};

}  // namespace

vtkSmartPointer<vtkUnstructuredGrid> to_vtk_unstructured_grid(const Mesh& mesh) {
  check_mesh(mesh, "the mesh");
  auto grid = Ptr<vtkUnstructuredGrid>::New();
  grid->SetPoints(make_points(mesh));
  auto cells = Ptr<vtkCellArray>::New();
  auto types = Ptr<vtkUnsignedCharArray>::New();
  const vtkIdType count = static_cast<vtkIdType>(mesh.cell_count());
  cells->AllocateExact(count, static_cast<vtkIdType>(3 * mesh.tris.size() + 4 * mesh.quads.size() +
                                                     4 * mesh.tets.size() + 8 * mesh.hexes.size()));
  types->Allocate(count);
  add_cells(mesh.tris, VTK_TRIANGLE, cells, types);
  add_cells(mesh.quads, VTK_QUAD, cells, types);
  add_cells(mesh.tets, VTK_TETRA, cells, types);
  add_cells(mesh.hexes, VTK_HEXAHEDRON, cells, types);
  grid->SetCells(types, cells);
  add_arrays(mesh, true, grid);
  return grid;
}

void write_vtu(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  auto writer = Ptr<vtkXMLUnstructuredGridWriter>::New();
  run_writer(writer.Get(), to_vtk_unstructured_grid(mesh), path);
}

void write_vtp(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  write_surface(mesh, "VTK poly data (.vtp)", path, write_vtp_surface);
}

void write_vtp_surface(const Mesh& mesh, const std::string& path) {
  auto poly = Ptr<vtkPolyData>::New();
  poly->SetPoints(make_points(mesh));
  auto cells = Ptr<vtkCellArray>::New();
  cells->AllocateExact(static_cast<vtkIdType>(mesh.tris.size() + mesh.quads.size()),
                       static_cast<vtkIdType>(3 * mesh.tris.size() + 4 * mesh.quads.size()));
  add_cells(mesh.tris, VTK_TRIANGLE, cells, nullptr);
  add_cells(mesh.quads, VTK_QUAD, cells, nullptr);
  poly->SetPolys(cells);
  add_arrays(mesh, false, poly);
  auto writer = Ptr<vtkXMLPolyDataWriter>::New();
  run_writer(writer.Get(), poly, path);
}

Mesh read_vtu(const std::string& path) {
  auto reader = Ptr<vtkXMLUnstructuredGridReader>::New();
  run_reader(reader.Get(), path, ".vtu");
  vtkUnstructuredGrid* grid = reader->GetOutput();
  Mesh mesh;
  read_points(grid, mesh);
  const CellArrays arrays = find_arrays(grid, mesh, path);
  const vtkIdType n = grid->GetNumberOfCells();
  check_arrays(arrays, n, path);
  auto ids = Ptr<vtkIdList>::New();
  for (vtkIdType i = 0; i < n; ++i) {
    const int type = grid->GetCellType(i);
    grid->GetCellPoints(i, ids);
    const vtkIdType* p = ids->GetPointer(0);
    switch (type) {
      case VTK_TRIANGLE:
        add_cell(mesh.tris, p, kIdentity, i, arrays, true);
        break;
      case VTK_QUAD:
        add_cell(mesh.quads, p, kIdentity, i, arrays, true);
        break;
      case VTK_PIXEL:
        add_cell(mesh.quads, p, kPixelToQuad, i, arrays, true);
        break;
      case VTK_TETRA:
        add_cell(mesh.tets, p, kIdentity, i, arrays, false);
        break;
      case VTK_HEXAHEDRON:
        add_cell(mesh.hexes, p, kIdentity, i, arrays, false);
        break;
      case VTK_VOXEL:
        add_cell(mesh.hexes, p, kVoxelToHex, i, arrays, false);
        break;
      case VTK_VERTEX:
      case VTK_POLY_VERTEX:
      case VTK_LINE:
      case VTK_POLY_LINE:
        break;
      default:
        throw InputError("'" + path + "': cell " + std::to_string(i) + " has VTK cell type " +
                         std::to_string(type) +
                         ", which octomesh does not read (it reads triangles 5, quads 9, pixels 8, "
                         "tetrahedra 10, hexahedra 12 and voxels 11; skips vertices and lines)");
    }
  }
  check_mesh(mesh, "'" + path + "'");
  return mesh;
}

Mesh read_vtp(const std::string& path) {
  auto reader = Ptr<vtkXMLPolyDataReader>::New();
  run_reader(reader.Get(), path, ".vtp");
  vtkPolyData* poly = reader->GetOutput();
  Mesh mesh;
  read_points(poly, mesh);
  const CellArrays arrays = find_arrays(poly, mesh, path);
  check_arrays(arrays, poly->GetNumberOfCells(), path);
  if (poly->GetNumberOfStrips() > 0) {
    throw InputError("'" + path + "': triangle strips are not supported (octomesh reads Polys)");
  }
  // Cell data order in vtkPolyData: verts, lines, polys, strips.
  vtkIdType cell = poly->GetNumberOfVerts() + poly->GetNumberOfLines();
  vtkCellArray* polys = poly->GetPolys();
  auto ids = Ptr<vtkIdList>::New();
  for (vtkIdType i = 0; i < polys->GetNumberOfCells(); ++i, ++cell) {
    polys->GetCellAtId(i, ids);
    const vtkIdType* p = ids->GetPointer(0);
    if (ids->GetNumberOfIds() == 3) {
      add_cell(mesh.tris, p, kIdentity, cell, arrays, true);
    } else if (ids->GetNumberOfIds() == 4) {
      add_cell(mesh.quads, p, kIdentity, cell, arrays, true);
    } else {
      throw InputError("'" + path + "': polygon " + std::to_string(i) + " has " +
                       std::to_string(ids->GetNumberOfIds()) +
                       " corners (octomesh reads polygons of 3 or 4 corners)");
    }
  }
  check_mesh(mesh, "'" + path + "'");
  return mesh;
}

}  // namespace octomesh
