// ITK adapter: NIfTI, MetaImage, NRRD files and DICOM series (GDCM). The only file of octomesh
// that includes ITK headers.
#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkImageFileWriter.h>
#include <itkImageSeriesReader.h>
#include <itkImageSeriesWriter.h>
#include <itkMetaDataObject.h>
#include <itkMetaImageIO.h>
#include <itkNiftiImageIO.h>
#include <itkNrrdImageIO.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <mutex>
#include <vector>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "volumes/volume_io_detail.h"

namespace octomesh::detail {

namespace {

template <typename Pixel>
using Image3 = itk::Image<Pixel, 3>;

// ITK messages span several lines and start with the source location; keep the description.
std::string one_line(const itk::ExceptionObject& e) {
  std::string s = e.GetDescription();
  std::replace(s.begin(), s.end(), '\n', ' ');
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

// ITK and GDCM print warnings on stderr (e.g. "No Series were found") where octomesh reports one
// clear error of its own; switch them off once.
void quiet_itk() {
  static std::once_flag once;
  std::call_once(once, [] { itk::Object::GlobalWarningDisplayOff(); });
}

// The ImageIO for an extension, created directly so that reading does not depend on ITK's
// factory registration.
itk::ImageIOBase::Pointer io_for(const std::string& path) {
  quiet_itk();
  const std::string ext = file_extension(path);
  if (ext == ".nii" || ext == ".nii.gz") return itk::NiftiImageIO::New().GetPointer();
  if (ext == ".mha" || ext == ".mhd") return itk::MetaImageIO::New().GetPointer();
  if (ext == ".nrrd" || ext == ".nhdr") return itk::NrrdImageIO::New().GetPointer();
  throw InputError("'" + path + "': no ITK image reader for extension " + ext);
}

const char* format_name(const std::string& path) {
  const std::string ext = file_extension(path);
  if (ext == ".nii" || ext == ".nii.gz") return "NIfTI";
  if (ext == ".mha" || ext == ".mhd") return "MetaImage";
  if (ext == ".nrrd" || ext == ".nhdr") return "NRRD";
  return "DICOM";
}

bool component_is_signed(itk::IOComponentEnum c) {
  using C = itk::IOComponentEnum;
  return c == C::CHAR || c == C::SHORT || c == C::INT || c == C::LONG || c == C::LONGLONG;
}

bool component_is_float(itk::IOComponentEnum c) {
  return c == itk::IOComponentEnum::FLOAT || c == itk::IOComponentEnum::DOUBLE;
}

// Checks the header read by `io` (scalar pixels, 3-D) and returns the pixel type name.
std::string check_header(itk::ImageIOBase& io, const std::string& path, std::int64_t slices) {
  using P = itk::IOPixelEnum;
  const P pixel = io.GetPixelType();
  const auto component = io.GetComponentType();
  const std::string component_name = itk::ImageIOBase::GetComponentTypeAsString(component);
  if (pixel != P::SCALAR || io.GetNumberOfComponents() != 1) {
    std::string what = itk::ImageIOBase::GetPixelTypeAsString(pixel);
    if (pixel == P::RGB) what = "RGB";
    if (pixel == P::RGBA) what = "RGBA";
    if (pixel == P::SCALAR) what = "vector";
    throw InputError("'" + path + "' holds " + what + " pixels (" +
                     std::to_string(io.GetNumberOfComponents()) + " components of " +
                     component_name +
                     "); octomesh reads images with one scalar per voxel: extract one channel "
                     "first");
  }
  if (component == itk::IOComponentEnum::UNKNOWNCOMPONENTTYPE ||
      component == itk::IOComponentEnum::LDOUBLE) {
    throw InputError("'" + path + "' has the unsupported pixel type " + component_name +
                     "; accepted: 8 to 64-bit integers, float32, float64");
  }
  const int nd = static_cast<int>(io.GetNumberOfDimensions());
  std::int64_t dims[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  const int shown = std::min(nd, 8);
  for (int a = 0; a < shown; ++a) dims[a] = static_cast<std::int64_t>(io.GetDimensions(a));
  if (slices >= 0) {
    // A DICOM series: the slices are the files, unless one file holds them all (a multi-frame,
    // enhanced DICOM file, whose frame count GDCM reports as the third dimension).
    if (nd < 3 || dims[2] == 1) dims[2] = slices;
    check_three_d(path, 3, dims);
  } else {
    check_three_d(path, shown, dims);
  }
  return pixel_type_name(component_is_float(component), component_is_signed(component),
                         io.GetComponentSize());
}

template <typename Pixel>
GridGeometry geometry_of(const Image3<Pixel>& image) {
  GridGeometry g;
  const auto size = image.GetLargestPossibleRegion().GetSize();
  Mat3 direction;
  for (unsigned a = 0; a < 3; ++a) {
    g.dims[a] = static_cast<std::int64_t>(size[a]);
    g.spacing[a] = image.GetSpacing()[a];
    g.origin[a] = image.GetOrigin()[a];
    for (unsigned b = 0; b < 3; ++b) direction(a, b) = image.GetDirection()[a][b];
  }
  g.set_direction(direction);
  return g;
}

template <typename Pixel>
typename Image3<Pixel>::Pointer make_image(const GridGeometry& g) {
  auto image = Image3<Pixel>::New();
  typename Image3<Pixel>::SizeType size;
  typename Image3<Pixel>::SpacingType spacing;
  typename Image3<Pixel>::PointType origin;
  typename Image3<Pixel>::DirectionType direction;
  for (unsigned a = 0; a < 3; ++a) {
    size[a] = static_cast<itk::SizeValueType>(g.dims[a]);
    spacing[a] = g.spacing[a];
    origin[a] = g.origin[a];
    for (unsigned b = 0; b < 3; ++b) direction[a][b] = g.direction(a, b);
  }
  image->SetRegions(typename Image3<Pixel>::RegionType(size));
  image->SetSpacing(spacing);
  image->SetOrigin(origin);
  image->SetDirection(direction);
  image->Allocate();
  return image;
}

// Fills a Volume from an ITK image read as float (values) or double (labels).
template <typename Pixel>
Volume to_volume(const Image3<Pixel>& image, const std::string& pixel_type,
                 const VolumeReadOptions& options, const std::string& path) {
  Volume v;
  v.geometry = geometry_of(image);
  v.pixel_type = pixel_type;
  const Pixel* data = image.GetBufferPointer();
  const auto n = static_cast<std::size_t>(v.geometry.sample_count());
  if (options.labels) {
    labels_from(data, n, v, options, path);
  } else {
    v.values.assign(data, data + n);
    check_finite(v, options, path);
  }
  return v;
}

template <typename Reader>
void run_reader(Reader& reader, const std::string& path) {
  try {
    reader.Update();
  } catch (const itk::ExceptionObject& e) {
    throw InputError("'" + path + "': cannot read the " + format_name(path) +
                     " image (truncated or corrupt?): " + one_line(e));
  }
}

template <typename Pixel>
Volume read_file_as(itk::ImageIOBase* io, const std::string& path, const std::string& type,
                    const VolumeReadOptions& options) {
  auto reader = itk::ImageFileReader<Image3<Pixel>>::New();
  reader->SetImageIO(io);
  reader->SetFileName(path);
  run_reader(*reader, path);
  return to_volume(*reader->GetOutput(), type, options, path);
}

template <typename Pixel>
Volume read_series_as(itk::GDCMImageIO* io, const std::vector<std::string>& files,
                      const std::string& folder, const std::string& type,
                      const VolumeReadOptions& options) {
  auto reader = itk::ImageSeriesReader<Image3<Pixel>>::New();
  reader->SetImageIO(io);
  reader->SetFileNames(files);
  run_reader(*reader, folder);
  return to_volume(*reader->GetOutput(), type, options, folder);
}

template <typename Pixel, typename Source>
typename Image3<Pixel>::Pointer image_from(const GridGeometry& g, const std::vector<Source>& data) {
  auto image = make_image<Pixel>(g);
  std::copy(data.begin(), data.end(), image->GetBufferPointer());
  return image;
}

template <typename Pixel>
void write_file(const typename Image3<Pixel>::Pointer& image, const std::string& path) {
  auto writer = itk::ImageFileWriter<Image3<Pixel>>::New();
  writer->SetImageIO(io_for(path));
  writer->SetFileName(path);
  writer->SetInput(image);
  writer->SetUseCompression(file_extension(path) == ".nii.gz");
  try {
    writer->Update();
  } catch (const itk::ExceptionObject& e) {
    throw InputError("cannot write '" + path + "': " + one_line(e));
  }
}

}  // namespace

Volume read_itk(const std::string& path, const VolumeReadOptions& options) {
  itk::ImageIOBase::Pointer io = io_for(path);
  if (!io->CanReadFile(path.c_str())) {
    throw InputError("'" + path + "' is not a readable " + format_name(path) +
                     " file (missing, corrupt or truncated header)");
  }
  io->SetFileName(path);
  try {
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    throw InputError("'" + path + "': cannot read the " + format_name(path) +
                     " header: " + one_line(e));
  }
  const std::string type = check_header(*io, path, -1);
  const std::string ext = file_extension(path);
  if (ext == ".mha" || ext == ".mhd") {
    check_metaimage_payload(path, static_cast<std::uint64_t>(io->GetImageSizeInBytes()));
  }
  // ITK's NIfTI reader hides truncation, corruption and NaNs; a second pass over the file finds
  // them, on the other core while ITK reads.
  const bool nifti = ext == ".nii" || ext == ".nii.gz";
  std::future<NiftiPayload> scan;
  if (nifti) scan = std::async(std::launch::async, scan_nifti, path);
  Volume v = options.labels ? read_file_as<double>(io, path, type, options)
                            : read_file_as<float>(io, path, type, options);
  NiftiPayload payload;
  if (nifti) {
    payload = scan.get();
    check_nifti_payload(payload, path);
  }
  apply_non_finite(payload.non_finite, v, options, path);
  // ITK reports the type after scl_slope / scl_inter scaling (float32); name the stored one.
  if (!payload.stored_type.empty()) v.pixel_type = payload.stored_type;
  return v;
}

Volume read_dicom(const std::string& folder, const VolumeReadOptions& options) {
  quiet_itk();
  auto names = itk::GDCMSeriesFileNames::New();
  std::vector<std::string> files;
  try {
    names->SetUseSeriesDetails(false);
    names->SetDirectory(folder);
    const auto& uids = names->GetSeriesUIDs();
    if (!uids.empty()) files = names->GetFileNames(uids.front());
  } catch (const itk::ExceptionObject& e) {
    throw InputError("folder '" + folder + "': cannot scan for DICOM files: " + one_line(e));
  }
  if (files.empty()) {
    throw InputError("folder '" + folder +
                     "' holds no DICOM series (a folder is read as a DICOM series; give a file "
                     "for the other formats: " +
                     std::string(".nii, .nii.gz, .mha, .mhd, .nrrd, .nhdr, .vti, .vdb)"));
  }
  auto io = itk::GDCMImageIO::New();
  io->SetFileName(files.front());
  try {
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    throw InputError("'" + files.front() + "': cannot read the DICOM header: " + one_line(e));
  }
  const std::string type = check_header(*io, folder, static_cast<std::int64_t>(files.size()));
  return options.labels ? read_series_as<double>(io, files, folder, type, options)
                        : read_series_as<float>(io, files, folder, type, options);
}

void write_itk(const Volume& volume, const std::string& path) {
  if (volume.is_labels()) {
    write_file<std::int32_t>(image_from<std::int32_t>(volume.geometry, volume.labels), path);
  } else {
    write_file<float>(image_from<float>(volume.geometry, volume.values), path);
  }
}

void write_dicom(const Volume& volume, const std::string& folder) {
  using Pixel = std::int16_t;
  auto image = make_image<Pixel>(volume.geometry);
  Pixel* out = image->GetBufferPointer();
  const auto n = static_cast<std::size_t>(volume.geometry.sample_count());
  for (std::size_t s = 0; s < n; ++s) {
    // In range: write_dicom_series checked it before creating the folder.
    const double v = volume.is_labels() ? volume.labels[s] : std::round(volume.values[s]);
    out[s] = static_cast<Pixel>(v);
  }
  auto io = itk::GDCMImageIO::New();
  auto& dict = io->GetMetaDataDictionary();
  itk::EncapsulateMetaData<std::string>(dict, "0008|0060", "CT");        // modality
  itk::EncapsulateMetaData<std::string>(dict, "0008|0070", "octomesh");  // manufacturer
  itk::EncapsulateMetaData<std::string>(dict, "0028|0004", "MONOCHROME2");
  std::vector<std::string> files;
  for (std::int64_t k = 0; k < volume.geometry.dims[2]; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "/slice_%04d.dcm", static_cast<int>(k));
    files.push_back(folder + name);
  }
  auto writer = itk::ImageSeriesWriter<Image3<Pixel>, itk::Image<Pixel, 2>>::New();
  writer->SetInput(image);
  writer->SetImageIO(io);
  writer->SetFileNames(files);
  try {
    writer->Update();
  } catch (const itk::ExceptionObject& e) {
    throw InputError("cannot write DICOM series '" + folder + "': " + one_line(e));
  }
}

}  // namespace octomesh::detail
