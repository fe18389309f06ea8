// Internal to octomesh_volume_io: the per-library adapters (itk_io.cpp, vtk_image_io.cpp,
// vdb_io.cpp) and the checks they share (read_volume.cpp). No third-party header here.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "volumes/read_volume.h"
#include "volumes/volume.h"

namespace octomesh::detail {

// ---- adapters: each returns a finished Volume (checks below applied) or throws InputError ----

/// NIfTI, MetaImage, NRRD by extension (itk_io.cpp).
Volume read_itk(const std::string& path, const VolumeReadOptions& options);
void write_itk(const Volume& volume, const std::string& path);
/// The first DICOM series in `folder` (itk_io.cpp).
Volume read_dicom(const std::string& folder, const VolumeReadOptions& options);
void write_dicom(const Volume& volume, const std::string& folder);

/// VTK XML image data, .vti (vtk_image_io.cpp).
Volume read_vti(const std::string& path, const VolumeReadOptions& options);
void write_vti(const Volume& volume, const std::string& path);

/// OpenVDB float grid; grid_name empty: the first float grid (vdb_io.cpp).
Volume read_vdb(const std::string& path, const std::string& grid_name,
                const VolumeReadOptions& options);
void write_vdb(const Volume& volume, const std::string& path);

// ---- shared checks (read_volume.cpp) ---------------------------------------------------------

/// Throws InputError unless the image is 3-D with at least 2 samples on every axis. `ndims` is
/// the file's number of dimensions, `dims` its sizes (the first min(ndims, 4) matter; a 4th
/// dimension of size 1 is accepted).
void check_three_d(const std::string& path, int ndims, const std::int64_t* dims);

/// "uint8", "int16", "float32", ...: `is_float`, `is_signed` and the size in bytes.
std::string pixel_type_name(bool is_float, bool is_signed, std::size_t bytes);

/// Rejects (or, with options.nan_as, replaces) NaN and infinite values in volume.values.
void check_finite(Volume& volume, const VolumeReadOptions& options, const std::string& path);

/// Converts `n` samples to int32 labels into volume.labels (volume.geometry set already).
/// Non-finite samples are replaced by options.nan_as or rejected; non-integers and values outside
/// the int32 range are rejected, naming the first offending voxel.
void labels_from(const double* data, std::size_t n, Volume& volume,
                 const VolumeReadOptions& options, const std::string& path);
void labels_from(const float* data, std::size_t n, Volume& volume, const VolumeReadOptions& options,
                 const std::string& path);

/// "(i, j, k)" of a flat index in `g`.
std::string voxel_name(const GridGeometry& g, std::int64_t flat);

/// The InputError message for `count` NaN or infinite voxels of `path`, the first at flat index
/// `first` in `g`; it points to --nan-as.
std::string non_finite_message(const std::string& path, std::int64_t count, const GridGeometry& g,
                               std::int64_t first);

/// Throws InputError unless the volume has samples of one kind matching its dims.
void check_writable(const Volume& volume, const std::string& path);

// ---- payload checks the libraries skip (payload_checks.cpp) ----------------------------------

/// What a pass over a NIfTI-1 file's data found: its length and its non-finite float samples.
struct NiftiPayload {
  bool checked = false;                  // false: not a NIfTI-1 header this pass understands
  std::string stored_type;               // the header's datatype ("int16", ...), when known
  std::uint64_t expected = 0;            // data bytes the header announces
  std::uint64_t available = 0;           // data bytes the file holds (up to expected)
  std::vector<std::int64_t> non_finite;  // flat indices of NaN / infinite float samples
  bool corrupt = false;                  // the compressed stream is damaged
  std::string zlib_message;
};

/// Reads the NIfTI-1 header of `path` (.nii or .nii.gz) and streams the whole file through zlib
/// (which checks the gzip CRC), collecting the data length and the non-finite float samples.
/// Thread-safe; never throws: what it finds is in the result.
NiftiPayload scan_nifti(const std::string& path);
/// Throws InputError (naming `path`) when the scan found a damaged stream or too few data bytes.
void check_nifti_payload(const NiftiPayload& p, const std::string& path);
/// Rejects the non-finite samples found by scan_nifti (count and first voxel), or sets them to
/// options.nan_as (labels: it must be an integer), in volume v as read by ITK.
void apply_non_finite(const std::vector<std::int64_t>& where, Volume& v,
                      const VolumeReadOptions& options, const std::string& path);
/// Throws InputError when a MetaImage file (.mha, or .mhd and its data file) holds fewer data
/// bytes than `expected` (or than CompressedDataSize when compressed).
void check_metaimage_payload(const std::string& path, std::uint64_t expected);

}  // namespace octomesh::detail
