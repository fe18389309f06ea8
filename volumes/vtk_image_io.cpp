// VTK adapter: VTK XML image data (.vti). The only file of octomesh's volumes that includes VTK.
#include <vtkDataArray.h>
#include <vtkExecutive.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkIntArray.h>
#include <vtkMatrix3x3.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkType.h>
#include <vtkXMLImageDataReader.h>
#include <vtkXMLImageDataWriter.h>

#include <algorithm>
#include <cstring>

#include "common/errors.h"
#include "mesh/vtk_errors.h"
#include "volumes/volume_io_detail.h"

namespace octomesh::detail {

namespace {

bool vtk_type_is_signed(int t) {
  return t == VTK_CHAR || t == VTK_SIGNED_CHAR || t == VTK_SHORT || t == VTK_INT || t == VTK_LONG ||
         t == VTK_LONG_LONG || t == VTK_ID_TYPE;
}

// Copies a contiguous single-component array of type T to `out` (float or double).
template <typename T, typename Out>
void copy_as(const vtkDataArray& array, std::size_t n, Out* out) {
  const T* in = static_cast<const T*>(const_cast<vtkDataArray&>(array).GetVoidPointer(0));
  for (std::size_t s = 0; s < n; ++s) out[s] = static_cast<Out>(in[s]);
}

template <typename Out>
bool copy_array(const vtkDataArray& array, std::size_t n, Out* out) {
  switch (const_cast<vtkDataArray&>(array).GetDataType()) {
    case VTK_CHAR:
      copy_as<char>(array, n, out);
      return true;
    case VTK_SIGNED_CHAR:
      copy_as<signed char>(array, n, out);
      return true;
    case VTK_UNSIGNED_CHAR:
      copy_as<unsigned char>(array, n, out);
      return true;
    case VTK_SHORT:
      copy_as<short>(array, n, out);
      return true;
    case VTK_UNSIGNED_SHORT:
      copy_as<unsigned short>(array, n, out);
      return true;
    case VTK_INT:
      copy_as<int>(array, n, out);
      return true;
    case VTK_UNSIGNED_INT:
      copy_as<unsigned int>(array, n, out);
      return true;
    case VTK_LONG:
      copy_as<long>(array, n, out);
      return true;
    case VTK_UNSIGNED_LONG:
      copy_as<unsigned long>(array, n, out);
      return true;
    case VTK_LONG_LONG:
      copy_as<long long>(array, n, out);
      return true;
    case VTK_UNSIGNED_LONG_LONG:
      copy_as<unsigned long long>(array, n, out);
      return true;
    case VTK_ID_TYPE:
      copy_as<vtkIdType>(array, n, out);
      return true;
    case VTK_FLOAT:
      copy_as<float>(array, n, out);
      return true;
    case VTK_DOUBLE:
      copy_as<double>(array, n, out);
      return true;
    default:
      return false;
  }
}

}  // namespace

Volume read_vti(const std::string& path, const VolumeReadOptions& options) {
  vtkNew<vtkXMLImageDataReader> reader;
  vtkio::VtkErrors errors;
  errors.watch(reader);
  errors.watch(reader->GetExecutive());
  reader->SetReaderErrorObserver(errors.observer());
  reader->SetParserErrorObserver(errors.observer());
  if (!reader->CanReadFile(path.c_str())) {
    throw InputError("'" + path + "' is not a readable VTK image data (.vti) file");
  }
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkImageData* image = reader->GetOutput();
  if (errors.failed() || image == nullptr) {
    throw InputError("'" + path + "': cannot read the VTK image data (truncated or corrupt?): " +
                     (errors.failed() ? errors.message() : std::string("no image")));
  }
  int extent[6];
  image->GetExtent(extent);
  std::int64_t dims[3];
  for (int a = 0; a < 3; ++a) dims[a] = extent[2 * a + 1] - extent[2 * a] + 1;
  check_three_d(path, 3, dims);

  vtkDataArray* array = image->GetPointData()->GetScalars();
  if (array == nullptr) array = image->GetPointData()->GetArray(0);
  if (array == nullptr) {
    throw InputError("'" + path +
                     "' holds no point data array; octomesh needs one scalar per "
                     "voxel");
  }
  if (array->GetNumberOfComponents() != 1) {
    throw InputError("'" + path + "': the array '" +
                     std::string(array->GetName() ? array->GetName() : "") + "' holds " +
                     std::to_string(array->GetNumberOfComponents()) + "-component " +
                     array->GetDataTypeAsString() +
                     " pixels (vector/RGB); octomesh reads images with one scalar per voxel");
  }

  Volume v;
  GridGeometry& g = v.geometry;
  for (int a = 0; a < 3; ++a) g.dims[static_cast<size_t>(a)] = dims[a];
  double first[3];
  image->TransformIndexToPhysicalPoint(extent[0], extent[2], extent[4], first);
  const double* spacing = image->GetSpacing();
  Mat3 direction;
  for (int a = 0; a < 3; ++a) {
    g.spacing[a] = spacing[a];
    g.origin[a] = first[a];
    for (int b = 0; b < 3; ++b) direction(a, b) = image->GetDirectionMatrix()->GetElement(a, b);
  }
  g.set_direction(direction);
  const int type = array->GetDataType();
  const bool is_float = type == VTK_FLOAT || type == VTK_DOUBLE;
  v.pixel_type = pixel_type_name(is_float, vtk_type_is_signed(type),
                                 static_cast<std::size_t>(array->GetDataTypeSize()));
  const auto n = static_cast<std::size_t>(g.sample_count());
  if (static_cast<std::size_t>(array->GetNumberOfTuples()) != n) {
    throw InputError("'" + path + "': the array holds " +
                     std::to_string(array->GetNumberOfTuples()) + " values for " +
                     std::to_string(n) + " voxels");
  }
  bool supported = true;
  if (options.labels) {
    std::vector<double> exact(n);
    supported = copy_array(*array, n, exact.data());
    if (supported) labels_from(exact.data(), n, v, options, path);
  } else {
    v.values.resize(n);
    supported = copy_array(*array, n, v.values.data());
    if (supported) check_finite(v, options, path);
  }
  if (!supported) {
    throw InputError("'" + path + "' has the unsupported pixel type " +
                     std::string(array->GetDataTypeAsString()) +
                     "; accepted: 8 to 64-bit integers, float32, float64");
  }
  return v;
}

void write_vti(const Volume& volume, const std::string& path) {
  const GridGeometry& g = volume.geometry;
  vtkNew<vtkImageData> image;
  image->SetDimensions(static_cast<int>(g.dims[0]), static_cast<int>(g.dims[1]),
                       static_cast<int>(g.dims[2]));
  image->SetSpacing(g.spacing.data());
  image->SetOrigin(g.origin.data());
  double d[9];
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) d[3 * a + b] = g.direction(a, b);
  image->SetDirectionMatrix(d);
  const auto n = static_cast<vtkIdType>(g.sample_count());
  if (volume.is_labels()) {
    vtkNew<vtkIntArray> array;
    array->SetName("labels");
    array->SetNumberOfValues(n);
    std::copy(volume.labels.begin(), volume.labels.end(), array->GetPointer(0));
    image->GetPointData()->SetScalars(array);
  } else {
    vtkNew<vtkFloatArray> array;
    array->SetName("values");
    array->SetNumberOfValues(n);
    std::copy(volume.values.begin(), volume.values.end(), array->GetPointer(0));
    image->GetPointData()->SetScalars(array);
  }
  vtkNew<vtkXMLImageDataWriter> writer;
  vtkio::VtkErrors errors;
  errors.watch(writer);
  writer->SetFileName(path.c_str());
  writer->SetInputData(image);
  writer->SetDataModeToAppended();
  writer->EncodeAppendedDataOff();
  if (writer->Write() != 1 || errors.failed()) {
    throw InputError("cannot write '" + path +
                     "': " + (errors.failed() ? errors.message() : std::string("unknown error")));
  }
}

}  // namespace octomesh::detail
