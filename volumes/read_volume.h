// Image files <-> Volume. The formats are read and written by ITK, VTK and OpenVDB in the adapter
// target octomesh_volume_io; this header includes none of them.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "volumes/volume.h"

namespace octomesh {

struct VolumeReadOptions {
  /// Read the samples as int32 labels (Volume::labels) instead of float values.
  bool labels = false;
  /// Replace NaN and infinite voxels by this value instead of rejecting the file.
  std::optional<float> nan_as;
};

/// Reads NIfTI (.nii, .nii.gz), MetaImage (.mha, .mhd), NRRD (.nrrd, .nhdr) and a DICOM series
/// folder through ITK (GDCM), VTK image data (.vti) through VTK, OpenVDB float grids (.vdb, the
/// first float grid, or the one named after '#': file.vdb#density, dense over its active bounding
/// box, background elsewhere) through OpenVDB. Any scalar pixel type is read as float, or as int32
/// labels when options.labels (non-integer values are then an error). Spacing, origin and
/// direction (oblique too) are honoured: ITK's LPS frame, mm. Volume::pixel_type names the stored
/// type ("uint8", "int16", "float32", ...). NIfTI's scl_slope / scl_inter are applied (values are
/// slope * stored + inter) while pixel_type still names the stored type.
/// A DICOM folder holding several series is read as its first series (in GDCM's order).
/// A 4-D file with one volume (NIfTI dim[4] = 1) is read as 3-D.
/// Throws InputError: missing or unreadable file; truncated or corrupt image; unsupported pixel
/// type (vector/RGB/complex: named); a 2-D image (a 3-D image with one slice counts as 2-D); a
/// 4-D image with more than one volume; NaN or infinite voxels unless nan_as is set (the message
/// gives the count and the first voxel index, and suggests --nan-as); labels out of the int32
/// range or not integers; an unknown extension (the known ones are listed).
Volume read_volume(const std::string& path, const VolumeReadOptions& options = {});

/// Writes .nii/.nii.gz/.mha/.nrrd (ITK), .vti (VTK), .vdb (OpenVDB float grid named "density";
/// voxels within tol::kVdbBackgroundTolerance of the background 0 are left inactive, and the
/// grid's dense box is stored as metadata so read_volume restores the full dims). Float values are
/// written as float32, labels as int32 (labels to .vdb as float, exact up to 2^24). Atomic: a
/// failure leaves no file (common/atomic_file.h).
/// Throws InputError: unknown extension (the known ones are listed), unwritable folder, an empty
/// volume or one whose sample count does not match its dims, a label beyond 2^24 in magnitude
/// written to .vdb.
void write_volume(const Volume& volume, const std::string& path);

/// Writes `volume` as a DICOM series into `folder` (created if missing): one file per k slice,
/// slice_0000.dcm, ..., 16-bit signed CT-style pixels (values rounded; outside [-32768, 32767]
/// is an InputError), with Image Position / Orientation (Patient) and Pixel Spacing from the
/// geometry, through ITK's GDCM series writer. read_volume(folder) reads it back.
/// Throws InputError: the folder cannot be created, or the values do not fit int16 (checked
/// first: the folder is then not created).
void write_dicom_series(const Volume& volume, const std::string& folder);

/// The file extensions read_volume and write_volume know ("a DICOM series folder" aside).
std::vector<std::string> volume_extensions();

}  // namespace octomesh
