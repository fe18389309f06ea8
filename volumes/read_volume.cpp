// Format dispatch for read_volume / write_volume and the checks every adapter shares.
#include "volumes/read_volume.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <sstream>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "volumes/volume_io_detail.h"

namespace octomesh {

namespace fs = std::filesystem;

namespace {

const std::vector<std::string>& itk_extensions() {
  static const std::vector<std::string> ext = {".nii", ".nii.gz", ".mha", ".mhd", ".nrrd", ".nhdr"};
  return ext;
}
const std::vector<std::string>& itk_write_extensions() {
  static const std::vector<std::string> ext = {".nii", ".nii.gz", ".mha", ".nrrd"};
  return ext;
}

bool contains(const std::vector<std::string>& list, const std::string& s) {
  for (const auto& e : list) {
    if (e == s) return true;
  }
  return false;
}

std::string joined(const std::vector<std::string>& list) {
  std::string out;
  for (const auto& e : list) out += (out.empty() ? "" : ", ") + e;
  return out;
}

std::string extension_shown(const std::string& ext) { return ext.empty() ? "(none)" : ext; }

// Splits "file.vdb#grid" into ("file.vdb", "grid"); other paths come back whole.
std::pair<std::string, std::string> split_grid_name(const std::string& spec) {
  const size_t hash = spec.rfind('#');
  if (hash == std::string::npos) return {spec, ""};
  const std::string file = spec.substr(0, hash);
  if (file_extension(file) != ".vdb") return {spec, ""};
  return {file, spec.substr(hash + 1)};
}

template <typename T>
void convert_labels(const T* data, std::size_t n, Volume& volume, const VolumeReadOptions& options,
                    const std::string& path) {
  volume.values.clear();
  volume.labels.resize(n);
  constexpr double lo = std::numeric_limits<std::int32_t>::min();
  constexpr double hi = std::numeric_limits<std::int32_t>::max();
  std::int64_t non_finite = 0, first_non_finite = -1;
  for (std::size_t s = 0; s < n; ++s) {
    double v = static_cast<double>(data[s]);
    if (!std::isfinite(v)) {
      if (first_non_finite < 0) first_non_finite = static_cast<std::int64_t>(s);
      ++non_finite;
      if (!options.nan_as) continue;
      v = *options.nan_as;
    }
    if (v != std::floor(v) || v < lo || v > hi) {
      std::ostringstream msg;
      msg.precision(17);
      msg << "'" << path << "': voxel " << detail::voxel_name(volume.geometry, std::int64_t(s))
          << " holds " << v << ", which is not an int32 label; labels must be integers in [" << lo
          << ", " << hi << "] (read the image as values instead)";
      throw InputError(msg.str());
    }
    volume.labels[s] = static_cast<std::int32_t>(v);
  }
  if (non_finite > 0 && !options.nan_as) {
    throw InputError(
        detail::non_finite_message(path, non_finite, volume.geometry, first_non_finite));
  }
}

// Runs a format reader; any failure other than InputError, MeshingError and std::bad_alloc (a
// library's own exception, a parse error) becomes an InputError naming the file.
template <typename Read>
Volume reading(const std::string& path, Read read) {
  try {
    return read();
  } catch (const InputError&) {
    throw;
  } catch (const MeshingError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError("'" + path + "': cannot read the image: " + e.what());
  }
}

}  // namespace

namespace detail {

std::string voxel_name(const GridGeometry& g, std::int64_t flat) {
  const std::int64_t i = flat % g.dims[0];
  const std::int64_t j = (flat / g.dims[0]) % g.dims[1];
  const std::int64_t k = flat / (g.dims[0] * g.dims[1]);
  return "(" + std::to_string(i) + ", " + std::to_string(j) + ", " + std::to_string(k) + ")";
}

std::string non_finite_message(const std::string& path, std::int64_t count, const GridGeometry& g,
                               std::int64_t first) {
  return "'" + path + "': " + std::to_string(count) +
         " voxels are NaN or infinite, the first at voxel " + voxel_name(g, first) +
         "; pass --nan-as VALUE to replace them";
}

void check_three_d(const std::string& path, int ndims, const std::int64_t* dims) {
  std::string sizes;
  for (int a = 0; a < ndims; ++a) sizes += (a ? " x " : "") + std::to_string(dims[a]);
  if (ndims < 3) {
    throw InputError("'" + path + "' is a " + std::to_string(ndims) + "-D image (" + sizes +
                     "); octomesh needs a 3-D volume");
  }
  if (ndims > 4 || (ndims == 4 && dims[3] != 1)) {
    throw InputError("'" + path + "' is a " + std::to_string(ndims) + "-D image (" + sizes +
                     "); octomesh needs a 3-D volume (a 4-D file must hold a single volume)");
  }
  for (int a = 0; a < 3; ++a) {
    if (dims[a] < 2) {
      throw InputError("'" + path + "' has a single " + (a == 2 ? "slice" : "row or column") +
                       " (" + sizes +
                       "), which is a 2-D image; octomesh needs a 3-D volume with at least 2 "
                       "samples along every axis");
    }
  }
}

std::string pixel_type_name(bool is_float, bool is_signed, std::size_t bytes) {
  const std::string bits = std::to_string(8 * bytes);
  if (is_float) return "float" + bits;
  return (is_signed ? "int" : "uint") + bits;
}

void check_finite(Volume& volume, const VolumeReadOptions& options, const std::string& path) {
  std::int64_t count = 0, first = -1;
  auto& v = volume.values;
  for (std::size_t s = 0; s < v.size(); ++s) {
    if (std::isfinite(v[s])) continue;
    if (first < 0) first = static_cast<std::int64_t>(s);
    ++count;
    if (options.nan_as) v[s] = *options.nan_as;
  }
  if (count > 0 && !options.nan_as) {
    throw InputError(non_finite_message(path, count, volume.geometry, first));
  }
}

void labels_from(const double* data, std::size_t n, Volume& volume,
                 const VolumeReadOptions& options, const std::string& path) {
  convert_labels(data, n, volume, options, path);
}
void labels_from(const float* data, std::size_t n, Volume& volume, const VolumeReadOptions& options,
                 const std::string& path) {
  convert_labels(data, n, volume, options, path);
}

void check_writable(const Volume& volume, const std::string& path) {
  const std::int64_t n = volume.geometry.sample_count();
  const auto& d = volume.geometry.dims;
  const size_t held = volume.is_labels() ? volume.labels.size() : volume.values.size();
  if (d[0] < 1 || d[1] < 1 || d[2] < 1 || static_cast<std::int64_t>(held) != n ||
      (!volume.labels.empty() && !volume.values.empty())) {
    throw InputError("cannot write '" + path + "': the volume's dims " + std::to_string(d[0]) +
                     " x " + std::to_string(d[1]) + " x " + std::to_string(d[2]) +
                     " do not match " + std::to_string(held) +
                     " samples of one kind (values or labels)");
  }
}

}  // namespace detail

std::vector<std::string> volume_extensions() {
  std::vector<std::string> ext = itk_extensions();
  ext.push_back(".vti");
  ext.push_back(".vdb");
  return ext;
}

Volume read_volume(const std::string& spec, const VolumeReadOptions& options) {
  const auto split = split_grid_name(spec);
  const std::string& path = split.first;
  const std::string& grid_name = split.second;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) {
    throw InputError("input file '" + path + "' does not exist");
  }
  if (fs::is_directory(status)) {
    return reading(path, [&] { return detail::read_dicom(path, options); });
  }
  const std::string ext = file_extension(path);
  const bool known = contains(itk_extensions(), ext) || ext == ".vti" || ext == ".vdb";
  if (!known) {
    throw InputError("input file '" + path + "': unknown image extension " + extension_shown(ext) +
                     "; known: " + joined(volume_extensions()) + ", or a DICOM series folder");
  }
  if (!std::ifstream(path, std::ios::binary).good()) {
    throw InputError("input file '" + path + "' cannot be opened for reading");
  }
  return reading(path, [&] {
    if (ext == ".vti") return detail::read_vti(path, options);
    if (ext == ".vdb") return detail::read_vdb(path, grid_name, options);
    return detail::read_itk(path, options);
  });
}

void write_volume(const Volume& volume, const std::string& path) {
  const std::string ext = file_extension(path);
  const bool known = contains(itk_write_extensions(), ext) || ext == ".vti" || ext == ".vdb";
  if (!known) {
    std::vector<std::string> all = itk_write_extensions();
    all.push_back(".vti");
    all.push_back(".vdb");
    throw InputError("output file '" + path + "': cannot write image extension " +
                     extension_shown(ext) + "; known: " + joined(all));
  }
  detail::check_writable(volume, path);
  AtomicOutput out(path);  // checks the output folder
  // The adapters (and the libraries' messages) name the temporary file: the target is named.
  out.write_and_commit([&](const std::string& temp) {
    if (ext == ".vti") {
      detail::write_vti(volume, temp);
    } else if (ext == ".vdb") {
      detail::write_vdb(volume, temp);
    } else {
      detail::write_itk(volume, temp);
    }
  });
}

void write_dicom_series(const Volume& volume, const std::string& folder) {
  detail::check_writable(volume, folder);
  // The samples are stored as int16: check them before the folder is created.
  const auto n = static_cast<std::size_t>(volume.geometry.sample_count());
  for (std::size_t s = 0; s < n; ++s) {
    const double v = volume.is_labels() ? volume.labels[s] : std::round(volume.values[s]);
    if (!(v >= std::numeric_limits<std::int16_t>::min() &&
          v <= std::numeric_limits<std::int16_t>::max())) {
      throw InputError("cannot write DICOM series '" + folder + "': voxel " +
                       detail::voxel_name(volume.geometry, static_cast<std::int64_t>(s)) +
                       " holds " + std::to_string(v) + ", outside the int16 range [-32768, 32767]");
    }
  }
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec || !fs::is_directory(folder)) {
    throw InputError("DICOM output folder '" + folder + "' cannot be created: " + ec.message());
  }
  detail::write_dicom(volume, folder);
}

}  // namespace octomesh
