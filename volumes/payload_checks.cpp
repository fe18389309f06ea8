// Checks of the image data that the libraries skip: ITK's NIfTI reader (niftilib) zero-fills a
// data block cut short and replaces NaN and infinite floats by 0 without a word; ITK's MetaImage
// reader reports a short data block on stderr and goes on. No third-party header but zlib.
#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include "common/errors.h"
#include "volumes/volume_io_detail.h"

namespace octomesh::detail {

namespace {

namespace fs = std::filesystem;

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

}  // namespace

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
  // Read on to the end of the stream, so that zlib checks the CRC of what it inflated (data
  // after the samples is allowed).
  while (!p.corrupt && p.available == p.expected) {
    const int got = gzread(f, buf.data(), static_cast<unsigned>(buf.size()));
    if (got == 0) break;
    if (got < 0) {
      int code = 0;
      p.zlib_message = gzerror(f, &code);
      p.corrupt = true;
    }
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
    throw InputError(non_finite_message(path, static_cast<std::int64_t>(where.size()), v.geometry,
                                        where.front()));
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
    const auto [end, ec_parse] = std::from_chars(size.data(), size.data() + size.size(), expected);
    if (ec_parse != std::errc() || end != size.data() + size.size()) {
      throw InputError("'" + path + "': the MetaImage header's CompressedDataSize '" + size +
                       "' is not a byte count");
    }
  }
  if (held < expected) {
    throw InputError(
        "'" + path + "': cannot read the MetaImage image (truncated or corrupt?): " + "it needs " +
        std::to_string(expected) + " data bytes, the file holds " + std::to_string(held));
  }
}

}  // namespace octomesh::detail
