#include "mesh/vtk_xml_io.h"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkDataArray.h>
#include <vtkExecutive.h>
#include <vtkIdList.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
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
#include <vtkZLibDataCompressor.h>

#include <tbb/parallel_for.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <vector>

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

namespace {

// ---- the streaming .vtu writer -------------------------------------------------------------------
//
// The file VTK's XML writer makes with run_writer's settings (appended raw data, zlib level 1 in
// blocks of 32 KiB, UInt64 headers), written array by array from the mesh without building a
// vtkUnstructuredGrid: the memory beyond the mesh is a few blocks. Each compressed array is a
// header of UInt64 words (block count, block size, size of the last partial block or 0, the
// compressed size of every block) and the blocks; the header and the arrays' offsets in the XML
// are left blank and filled in once known, as VTK does.

constexpr size_t kBlockBytes = 32768;       // vtkXMLWriter's default block size
constexpr size_t kBlocksPerBatch = 64;      // blocks compressed in parallel at a time
constexpr int kOffsetWidth = 20;            // characters kept for an offset attribute

// One data array: its XML attributes, and its values as little-endian bytes: `fill(first,
// count, out)` writes values first .. first + count - 1 (each `value_bytes` long).
struct StreamedArray {
  std::string type, name;
  int components = 1;
  std::uint64_t values = 0;  // scalar values (tuples times components)
  size_t value_bytes = 0;
  std::function<void(std::uint64_t, size_t, unsigned char*)> fill;
  long offset_position = 0;  // where its offset attribute's blank is in the file
};

class VtuStream {
 public:
  explicit VtuStream(const std::string& path) : path_(path), file_(std::fopen(path.c_str(), "wb")) {
    if (file_ == nullptr) throw InputError("'" + path + "': cannot open the file for writing");
  }
  ~VtuStream() {
    if (file_ != nullptr) std::fclose(file_);
  }
  VtuStream(const VtuStream&) = delete;
  VtuStream& operator=(const VtuStream&) = delete;

  void text(const std::string& s) { bytes(s.data(), s.size()); }
  void bytes(const void* data, size_t n) {
    if (n > 0 && std::fwrite(data, 1, n, file_) != n) fail();
  }
  long tell() {
    const long at = std::ftell(file_);
    if (at < 0) fail();
    return at;
  }
  void seek(long at) {
    if (std::fseek(file_, at, SEEK_SET) != 0) fail();
  }
  void seek_end() {
    if (std::fseek(file_, 0, SEEK_END) != 0) fail();
  }
  // The DataArray element of `a` with a blank offset, whose position is kept in `a`.
  void array_element(StreamedArray& a, const char* indent) {
    std::string e = std::string(indent) + "<DataArray type=\"" + a.type + "\" Name=\"" + a.name + "\"";
    if (a.components != 1) e += " NumberOfComponents=\"" + std::to_string(a.components) + "\"";
    e += " format=\"appended\" offset=\"";
    text(e);
    a.offset_position = tell();
    text(std::string(kOffsetWidth, ' ') + "\"/>\n");
  }
  // The compressed array `a`, at the end of the file.
  void array_data(const StreamedArray& a) {
    const std::uint64_t total = a.values * a.value_bytes;
    const std::uint64_t blocks = (total + kBlockBytes - 1) / kBlockBytes;
    const long header_at = tell();
    std::vector<std::uint64_t> header(3 + blocks, 0);
    header[0] = blocks;
    header[1] = kBlockBytes;
    header[2] = total % kBlockBytes;
    bytes(header.data(), header.size() * sizeof(std::uint64_t));
    const size_t per_block = kBlockBytes / a.value_bytes;
    std::vector<unsigned char> raw(kBlocksPerBatch * kBlockBytes);
    std::vector<std::vector<unsigned char>> packed(kBlocksPerBatch);
    std::vector<size_t> packed_size(kBlocksPerBatch);
    for (std::uint64_t b0 = 0; b0 < blocks; b0 += kBlocksPerBatch) {
      const size_t batch = static_cast<size_t>(std::min<std::uint64_t>(kBlocksPerBatch, blocks - b0));
      tbb::parallel_for(size_t{0}, batch, [&](size_t i) {
        const std::uint64_t first = (b0 + i) * per_block;
        const size_t count = static_cast<size_t>(std::min<std::uint64_t>(per_block, a.values - first));
        unsigned char* in = raw.data() + i * kBlockBytes;
        a.fill(first, count, in);
        vtkNew<vtkZLibDataCompressor> zlib;
        zlib->SetCompressionLevel(1);
        const size_t n = count * a.value_bytes;
        packed[i].resize(zlib->GetMaximumCompressionSpace(n));
        packed_size[i] = zlib->Compress(in, n, packed[i].data(), packed[i].size());
      });
      for (size_t i = 0; i < batch; ++i) {
        if (packed_size[i] == 0) throw InputError("'" + path_ + "': zlib could not compress a block");
        header[3 + b0 + i] = packed_size[i];
        bytes(packed[i].data(), packed_size[i]);
      }
    }
    seek(header_at);
    bytes(header.data(), header.size() * sizeof(std::uint64_t));
    seek_end();
  }
  void set_offset(const StreamedArray& a, std::uint64_t offset) {
    char digits[kOffsetWidth + 1];
    std::snprintf(digits, sizeof(digits), "%-*llu", kOffsetWidth,
                  static_cast<unsigned long long>(offset));
    seek(a.offset_position);
    bytes(digits, kOffsetWidth);
  }
  void close() {
    FILE* f = file_;
    file_ = nullptr;
    if (std::fclose(f) != 0) fail();
  }

 private:
  [[noreturn]] void fail() {
    throw InputError("'" + path_ + "': cannot write the file (disk full or not writable?)");
  }
  std::string path_;
  FILE* file_;
};

// Values of one scalar kind copied from a vector-like source: value i = get(i).
template <typename T, typename Get>
std::function<void(std::uint64_t, size_t, unsigned char*)> values_of(Get get) {
  return [get](std::uint64_t first, size_t count, unsigned char* out) {
    for (size_t i = 0; i < count; ++i) {
      const T v = get(first + i);
      std::memcpy(out + i * sizeof(T), &v, sizeof(T));
    }
  };
}

template <typename T>
StreamedArray array_of(const char* type, const char* name, int components, std::uint64_t values) {
  StreamedArray a;
  a.type = type;
  a.name = name;
  a.components = components;
  a.values = values;
  a.value_bytes = sizeof(T);
  return a;
}

// The mesh's cells as tris, quads, tets, hexes (VTK's order of the cell blocks here).
struct CellOrder {
  const Mesh& mesh;
  std::uint64_t end[4];  // cumulative cell counts
  std::uint64_t corners_end[4];  // cumulative corner counts
  explicit CellOrder(const Mesh& m) : mesh(m) {
    const std::uint64_t n[4] = {m.tris.size(), m.quads.size(), m.tets.size(), m.hexes.size()};
    const std::uint64_t k[4] = {3, 4, 4, 8};
    std::uint64_t c = 0, v = 0;
    for (int b = 0; b < 4; ++b) {
      c += n[b];
      v += n[b] * k[b];
      end[b] = c;
      corners_end[b] = v;
    }
  }
  int block_of_cell(std::uint64_t cell) const {
    int b = 0;
    while (cell >= end[b]) ++b;
    return b;
  }
  int block_of_corner(std::uint64_t corner) const {
    int b = 0;
    while (corner >= corners_end[b]) ++b;
    return b;
  }
  std::int32_t material(std::uint64_t cell) const {
    const int b = block_of_cell(cell);
    const size_t i = static_cast<size_t>(cell - (b == 0 ? 0 : end[b - 1]));
    return b == 0 ? mesh.tris.material_of(i)
           : b == 1 ? mesh.quads.material_of(i)
           : b == 2 ? mesh.tets.material_of(i)
                    : mesh.hexes.material_of(i);
  }
  std::int32_t other(std::uint64_t cell) const {
    const int b = block_of_cell(cell);
    const size_t i = static_cast<size_t>(cell - (b == 0 ? 0 : end[b - 1]));
    const std::vector<std::int32_t>& o = b == 0   ? mesh.tris.other_material
                                         : b == 1 ? mesh.quads.other_material
                                         : b == 2 ? mesh.tets.other_material
                                                  : mesh.hexes.other_material;
    return o.empty() ? -1 : o[i];
  }
  std::int32_t corner(std::uint64_t k) const {
    const int b = block_of_corner(k);
    const std::uint64_t local = k - (b == 0 ? 0 : corners_end[b - 1]);
    switch (b) {
      case 0: return mesh.tris.cells[static_cast<size_t>(local / 3)][local % 3];
      case 1: return mesh.quads.cells[static_cast<size_t>(local / 4)][local % 4];
      case 2: return mesh.tets.cells[static_cast<size_t>(local / 4)][local % 4];
      default: return mesh.hexes.cells[static_cast<size_t>(local / 8)][local % 8];
    }
  }
  // End offset of cell `cell`'s corners (VTK's "offsets").
  std::int64_t corners_until(std::uint64_t cell) const {
    const int b = block_of_cell(cell);
    const std::uint64_t k[4] = {3, 4, 4, 8};
    const std::uint64_t before = b == 0 ? 0 : end[b - 1];
    const std::uint64_t corners_before = b == 0 ? 0 : corners_end[b - 1];
    return static_cast<std::int64_t>(corners_before + (cell - before + 1) * k[b]);
  }
  unsigned char type(std::uint64_t cell) const {
    const unsigned char t[4] = {VTK_TRIANGLE, VTK_QUAD, VTK_TETRA, VTK_HEXAHEDRON};
    return t[block_of_cell(cell)];
  }
};

}  // namespace

void write_vtu(const Mesh& mesh, const std::string& path) {
  check_mesh(mesh, "'" + path + "'");
  const CellOrder order(mesh);
  const std::uint64_t cells = order.end[3], corners = order.corners_end[3];
  const bool has_other = !mesh.tris.other_material.empty() || !mesh.quads.other_material.empty() ||
                         !mesh.tets.other_material.empty() || !mesh.hexes.other_material.empty();
  std::vector<StreamedArray> point_data, cell_data, point_array, cell_arrays;
  if (!mesh.point_tags.empty()) {
    point_data.push_back(array_of<std::uint32_t>("UInt32", "tags", 1, mesh.point_tags.size()));
    point_data.back().fill = values_of<std::uint32_t>(
        [&](std::uint64_t i) { return mesh.point_tags[static_cast<size_t>(i)]; });
  }
  cell_data.push_back(array_of<std::int32_t>("Int32", "material", 1, cells));
  cell_data.back().fill = values_of<std::int32_t>([&](std::uint64_t c) { return order.material(c); });
  if (has_other) {
    cell_data.push_back(array_of<std::int32_t>("Int32", "other_material", 1, cells));
    cell_data.back().fill = values_of<std::int32_t>([&](std::uint64_t c) { return order.other(c); });
  }
  point_array.push_back(array_of<double>("Float64", "Points", 3, 3 * mesh.points.size()));
  point_array.back().fill = values_of<double>(
      [&](std::uint64_t i) { return mesh.points[static_cast<size_t>(i / 3)][static_cast<int>(i % 3)]; });
  cell_arrays.push_back(array_of<std::int64_t>("Int64", "connectivity", 1, corners));
  cell_arrays.back().fill =
      values_of<std::int64_t>([&](std::uint64_t k) { return std::int64_t{order.corner(k)}; });
  cell_arrays.push_back(array_of<std::int64_t>("Int64", "offsets", 1, cells));
  cell_arrays.back().fill =
      values_of<std::int64_t>([&](std::uint64_t c) { return order.corners_until(c); });
  cell_arrays.push_back(array_of<std::uint8_t>("UInt8", "types", 1, cells));
  cell_arrays.back().fill = values_of<std::uint8_t>([&](std::uint64_t c) { return order.type(c); });

  VtuStream out(path);
  out.text(
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
      "byte_order=\"LittleEndian\" header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">\n"
      "  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"" +
      std::to_string(mesh.points.size()) + "\" NumberOfCells=\"" + std::to_string(cells) +
      "\">\n      <PointData>\n");
  for (auto& a : point_data) out.array_element(a, "        ");
  out.text("      </PointData>\n      <CellData>\n");
  for (auto& a : cell_data) out.array_element(a, "        ");
  out.text("      </CellData>\n      <Points>\n");
  for (auto& a : point_array) out.array_element(a, "        ");
  out.text("      </Points>\n      <Cells>\n");
  for (auto& a : cell_arrays) out.array_element(a, "        ");
  out.text("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n  <AppendedData encoding=\"raw\">\n   _");
  const long base = out.tell();
  std::vector<std::pair<const StreamedArray*, std::uint64_t>> offsets;
  for (const auto* group : {&point_data, &cell_data, &point_array, &cell_arrays}) {
    for (const StreamedArray& a : *group) {
      offsets.emplace_back(&a, static_cast<std::uint64_t>(out.tell() - base));
      out.array_data(a);
    }
  }
  out.text("\n  </AppendedData>\n</VTKFile>\n");
  for (const auto& [a, offset] : offsets) out.set_offset(*a, offset);
  out.close();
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
