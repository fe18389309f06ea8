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
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <optional>
#include <vector>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "volumes/volume_io_detail.h"

namespace octomesh::detail {

namespace {

namespace fs = std::filesystem;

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
  if (slices >= 0) {  // a DICOM series: the header is one file, the slices are the files
    dims[2] = slices;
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
  for (unsigned a = 0; a < 3; ++a) {
    g.dims[a] = static_cast<std::int64_t>(size[a]);
    g.spacing[a] = image.GetSpacing()[a];
    g.origin[a] = image.GetOrigin()[a];
    for (unsigned b = 0; b < 3; ++b) g.direction(a, b) = image.GetDirection()[a][b];
  }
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

// ---- NIfTI payload check --------------------------------------------------------------------
// ITK's NIfTI reader (niftilib) zero-fills a data block cut short and replaces NaN and infinite
// floats by 0 without a word. This pass reads the NIfTI-1 header and streams the samples
// (through zlib, which also reads uncompressed files) to find both before ITK reads the image.

struct NiftiPayload {
  bool checked = false;                  // false: not a NIfTI-1 header this pass understands
  std::string stored_type;               // the header's datatype ("int16", ...), when known
  std::uint64_t expected = 0;            // data bytes the header announces
  std::uint64_t available = 0;           // data bytes the file holds (up to expected)
  std::vector<std::int64_t> non_finite;  // flat indices of NaN / infinite float samples
  bool corrupt = false;                  // the compressed stream is damaged
  std::string zlib_message;
};

template <typename T>
T header_field(const unsigned char* h, size_t offset, bool swap) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, h + offset, sizeof(T));
  if (swap) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// Samples of `bytes` width in `buf` (swapped when `swap`): appends the flat indices of the
// non-finite ones, `first` being the flat index of buf's first sample.
template <typename T>
void find_non_finite(const unsigned char* buf, size_t count, bool swap, std::int64_t first,
                     std::vector<std::int64_t>& out) {
  for (size_t s = 0; s < count; ++s) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, buf + s * sizeof(T), sizeof(T));
    if (swap) std::reverse(b, b + sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    if (!std::isfinite(v)) out.push_back(first + static_cast<std::int64_t>(s));
  }
}

// The uncompressed length a file records: a gzip file's trailer (ISIZE, the length mod 2^32 of
// its last member), or a plain file's size.
struct StoredLength {
  bool gzip = false;
  std::uint64_t bytes = 0;
};

std::optional<StoredLength> stored_length(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  const std::streamoff size = in.tellg();
  if (!in || size < 18) return std::nullopt;
  unsigned char magic[2] = {0, 0};
  in.seekg(0);
  in.read(reinterpret_cast<char*>(magic), 2);
  if (magic[0] != 0x1f || magic[1] != 0x8b) return StoredLength{false, std::uint64_t(size)};
  unsigned char t[4];
  in.seekg(size - 4);
  in.read(reinterpret_cast<char*>(t), 4);
  if (!in) return std::nullopt;
  return StoredLength{true, std::uint64_t(t[0]) | std::uint64_t(t[1]) << 8 |
                                std::uint64_t(t[2]) << 16 | std::uint64_t(t[3]) << 24};
}

// NIfTI-1 datatype codes of scalar types (nifti1.h), "" for the others.
std::string nifti_type_name(std::int16_t datatype) {
  switch (datatype) {
    case 2:
      return "uint8";
    case 4:
      return "int16";
    case 8:
      return "int32";
    case 16:
      return "float32";
    case 64:
      return "float64";
    case 256:
      return "int8";
    case 512:
      return "uint16";
    case 768:
      return "uint32";
    case 1024:
      return "int64";
    case 1280:
      return "uint64";
    default:
      return "";
  }
}

NiftiPayload scan_nifti(const std::string& path) {
  NiftiPayload p;
  gzFile f = gzopen(path.c_str(), "rb");
  if (f == nullptr) return p;
  constexpr unsigned kHeader = 348;  // NIfTI-1
  unsigned char h[kHeader];
  if (gzread(f, h, kHeader) != static_cast<int>(kHeader)) {
    gzclose(f);
    return p;
  }
  const bool swap = header_field<std::int32_t>(h, 0, false) != 348;
  if (header_field<std::int32_t>(h, 0, swap) != 348) {
    gzclose(f);
    return p;
  }
  const auto ndim = header_field<std::int16_t>(h, 40, swap);
  const auto datatype = header_field<std::int16_t>(h, 70, swap);
  const auto bitpix = header_field<std::int16_t>(h, 72, swap);
  const auto vox_offset = header_field<float>(h, 108, swap);
  if (ndim < 1 || ndim > 7 || bitpix <= 0 || bitpix % 8 != 0 || vox_offset < kHeader) {
    gzclose(f);
    return p;
  }
  std::uint64_t samples = 1;
  for (int a = 1; a <= ndim; ++a) {
    samples *= static_cast<std::uint64_t>(std::max<std::int16_t>(
        header_field<std::int16_t>(h, 40 + 2 * static_cast<size_t>(a), swap), 1));
  }
  const auto width = static_cast<std::uint64_t>(bitpix / 8);
  p.checked = true;
  p.expected = samples * width;
  p.stored_type = nifti_type_name(datatype);
  const bool is_float32 = datatype == 16, is_float64 = datatype == 64;
  // Integer samples cannot be NaN: the length alone matters, and a gzip trailer that records
  // exactly the announced length (mod 2^32) spares a second inflation of the file.
  const std::uint64_t needed = static_cast<std::uint64_t>(vox_offset) + p.expected;
  if (!is_float32 && !is_float64) {
    const auto length = stored_length(path);
    const bool whole = length && (length->gzip ? length->bytes == (needed & 0xffffffffu)
                                               : length->bytes >= needed);
    if (whole) {
      p.available = p.expected;
      gzclose(f);
      return p;
    }
  }
  // Skip the extensions up to vox_offset.
  const auto skip = static_cast<z_off_t>(vox_offset) - static_cast<z_off_t>(kHeader);
  if (skip > 0 && gzseek(f, skip, SEEK_CUR) < 0) p.corrupt = true;
  std::vector<unsigned char> buf(std::size_t(1) << 22);  // 4 MiB, a whole number of samples
  while (!p.corrupt && p.available < p.expected) {
    const auto want =
        static_cast<unsigned>(std::min<std::uint64_t>(buf.size(), p.expected - p.available));
    const int got = gzread(f, buf.data(), want);
    if (got < 0) {
      int code = 0;
      p.zlib_message = gzerror(f, &code);
      p.corrupt = code != Z_BUF_ERROR;  // Z_BUF_ERROR: the stream just ends (truncation)
      break;
    }
    if (got == 0) break;
    const auto first = static_cast<std::int64_t>(p.available / width);
    const auto count = static_cast<size_t>(got) / width;
    if (is_float32) find_non_finite<float>(buf.data(), count, swap, first, p.non_finite);
    if (is_float64) find_non_finite<double>(buf.data(), count, swap, first, p.non_finite);
    p.available += static_cast<std::uint64_t>(got);
  }
  gzclose(f);
  return p;
}

void check_nifti_payload(const NiftiPayload& p, const std::string& path) {
  if (p.corrupt) {
    throw InputError("'" + path + "': cannot read the NIfTI image (truncated or corrupt?): " +
                     "the compressed data is damaged (" + p.zlib_message + ")");
  }
  if (p.available < p.expected) {
    throw InputError("'" + path + "': cannot read the NIfTI image (truncated or corrupt?): " +
                     "the header announces " + std::to_string(p.expected) +
                     " data bytes, the file holds " + std::to_string(p.available));
  }
}

// Restores what niftilib zeroed: the non-finite samples found by scan_nifti are rejected or set
// to options.nan_as.
void apply_non_finite(const std::vector<std::int64_t>& where, Volume& v,
                      const VolumeReadOptions& options, const std::string& path) {
  if (where.empty()) return;
  if (!options.nan_as) {
    throw InputError("'" + path + "': " + std::to_string(where.size()) +
                     " voxels are NaN or infinite, the first at voxel " +
                     voxel_name(v.geometry, where.front()) +
                     "; pass --nan-as VALUE to replace them");
  }
  const float value = *options.nan_as;
  if (v.is_labels()) {
    if (value != std::floor(value)) {
      throw InputError("'" + path + "': --nan-as " + std::to_string(value) +
                       " is not an integer, as labels need");
    }
    for (auto s : where) v.labels[static_cast<size_t>(s)] = static_cast<std::int32_t>(value);
  } else {
    for (auto s : where) v.values[static_cast<size_t>(s)] = value;
  }
}

// ---- MetaImage payload check ----------------------------------------------------------------
// ITK's MetaImage reader reports a short data block on stderr and goes on. The header is text
// ending with the ElementDataFile line; the samples follow it (LOCAL) or sit in another file.

std::string header_value(const std::string& header, const std::string& key) {
  size_t at = 0;
  while ((at = header.find(key, at)) != std::string::npos) {
    const bool line_start = at == 0 || header[at - 1] == '\n';
    size_t p = at + key.size();
    while (p < header.size() && header[p] == ' ') ++p;
    if (line_start && p < header.size() && header[p] == '=') {
      ++p;
      while (p < header.size() && header[p] == ' ') ++p;
      size_t end = header.find('\n', p);
      if (end == std::string::npos) end = header.size();
      std::string v = header.substr(p, end - p);
      while (!v.empty() && (v.back() == '\r' || v.back() == ' ')) v.pop_back();
      return v;
    }
    at = p;
  }
  return "";
}

void check_metaimage_payload(const std::string& path, std::uint64_t expected) {
  std::ifstream in(path, std::ios::binary);
  std::string head(1 << 16, '\0');
  in.read(&head[0], static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  const size_t key = head.find("ElementDataFile");
  if (key == std::string::npos) return;  // ITK has already accepted the header; nothing to add
  const size_t line_end = head.find('\n', key);
  if (line_end == std::string::npos) return;
  const std::string data_file = header_value(head.substr(0, line_end + 1), "ElementDataFile");
  std::error_code ec;
  std::uint64_t held = 0;
  if (data_file == "LOCAL") {
    held = fs::file_size(path, ec) - (line_end + 1);
  } else if (data_file.find_first_of(" %") == std::string::npos && data_file != "LIST") {
    held = fs::file_size(fs::path(path).parent_path() / data_file, ec);
  } else {
    return;  // slice lists and file patterns: left to ITK
  }
  if (ec) return;
  if (header_value(head, "CompressedData") == "True") {
    const std::string size = header_value(head, "CompressedDataSize");
    if (size.empty()) return;
    expected = std::stoull(size);
  }
  if (held < expected) {
    throw InputError(
        "'" + path + "': cannot read the MetaImage image (truncated or corrupt?): " + "it needs " +
        std::to_string(expected) + " data bytes, the file holds " + std::to_string(held));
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
  NiftiPayload payload;
  if (ext == ".nii" || ext == ".nii.gz") {
    payload = scan_nifti(path);
    check_nifti_payload(payload, path);
  }
  if (ext == ".mha" || ext == ".mhd") {
    check_metaimage_payload(path, static_cast<std::uint64_t>(io->GetImageSizeInBytes()));
  }
  Volume v = options.labels ? read_file_as<double>(io, path, type, options)
                            : read_file_as<float>(io, path, type, options);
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
    const double v = volume.is_labels() ? volume.labels[s] : std::round(volume.values[s]);
    if (!(v >= std::numeric_limits<Pixel>::min() && v <= std::numeric_limits<Pixel>::max())) {
      throw InputError("cannot write DICOM series '" + folder + "': voxel " +
                       voxel_name(volume.geometry, static_cast<std::int64_t>(s)) + " holds " +
                       std::to_string(v) + ", outside the int16 range [-32768, 32767]");
    }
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
