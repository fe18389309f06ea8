// read_volume / write_volume: round trips through every format, geometry (oblique, anisotropic)
// checked against hand-written headers, the Colin27 images checked against a second reader
// written here, and every documented error with its message.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string>

#include "common/errors.h"
#include "volumes/read_volume.h"

namespace octomesh {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::StartsWith;

const std::string kMricron = OCTOMESH_MRICRON_DIR;

// A fresh scratch folder per test.
std::string scratch(const std::string& name) {
  const fs::path dir = fs::path(OCTOMESH_TEST_TMP) / ("volumes_io_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

// A rotation about the axis (1, 2, 2) / 3 by 30 degrees: oblique on every axis.
Mat3 oblique_direction() {
  const Vec3 axis = Vec3(1, 2, 2) / 3.0;
  const double t = 30.0 * 3.14159265358979323846 / 180.0;
  Mat3 k;
  k << 0, -axis.z(), axis.y(), axis.z(), 0, -axis.x(), -axis.y(), axis.x(), 0;
  return Mat3::Identity() + std::sin(t) * k + (1 - std::cos(t)) * k * k;
}

// 7 x 5 x 4 samples with distinct values exact in float: v = i + 8 j + 64 k + 0.25.
Volume test_volume(bool oblique) {
  Volume v;
  v.geometry.dims = {7, 5, 4};
  v.geometry.spacing = Vec3(0.5, 1.25, 2.0);
  v.geometry.origin = Vec3(-12.5, 30.0, 7.75);
  if (oblique) v.geometry.direction = oblique_direction();
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 7; ++i) v.values.push_back(float(i + 8 * j + 64 * k) + 0.25f);
  return v;
}

std::string error_of(const std::string& path, const VolumeReadOptions& options = {}) {
  try {
    read_volume(path, options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

void expect_geometry(const GridGeometry& got, const GridGeometry& want, double tol) {
  EXPECT_EQ(got.dims, want.dims);
  EXPECT_LE((got.spacing - want.spacing).cwiseAbs().maxCoeff(), tol);
  EXPECT_LE((got.origin - want.origin).cwiseAbs().maxCoeff(), tol);
  EXPECT_LE((got.direction - want.direction).cwiseAbs().maxCoeff(), tol);
}

// ---- round trips ------------------------------------------------------------------------------

// NIfTI stores the geometry in float32 (pixdim, quaternion, offsets): spacing and origin, exact in
// float here, come back exactly, the oblique rotation to float precision (measured 2e-8). The
// others keep doubles: MetaImage and VTK exactly, NRRD and OpenVDB to a few double ulps.
TEST(VolumesIo, RoundTripEveryFormatObliqueAnisotropic) {
  const std::string dir = scratch("roundtrip");
  const Volume v = test_volume(true);
  struct Tolerance {
    double direction, placement;  // direction entries; spacing and origin (mm)
  };
  const std::map<std::string, Tolerance> formats = {
      {".nii", {1e-7, 0.0}},   {".nii.gz", {1e-7, 0.0}}, {".mha", {0.0, 0.0}},
      {".nrrd", {1e-15, 0.0}}, {".vti", {0.0, 0.0}},     {".vdb", {1e-14, 1e-14}}};
  for (const auto& [ext, tol] : formats) {
    SCOPED_TRACE(ext);
    const std::string path = dir + "/v" + ext;
    write_volume(v, path);
    const Volume r = read_volume(path);
    EXPECT_EQ(r.geometry.dims, v.geometry.dims);
    EXPECT_LE((r.geometry.spacing - v.geometry.spacing).cwiseAbs().maxCoeff(), tol.placement);
    EXPECT_LE((r.geometry.origin - v.geometry.origin).cwiseAbs().maxCoeff(), tol.placement);
    EXPECT_LE((r.geometry.direction - v.geometry.direction).cwiseAbs().maxCoeff(), tol.direction);
    EXPECT_EQ(r.values, v.values);
    EXPECT_TRUE(r.labels.empty());
    EXPECT_EQ(r.pixel_type, "float32");
    // The atomic writer leaves nothing beside the file.
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()),
              std::distance(formats.begin(), formats.find(ext)) + 1);
  }
}

TEST(VolumesIo, LabelsRoundTrip) {
  const std::string dir = scratch("labels");
  Volume v = test_volume(false);
  v.labels.assign(v.values.begin(), v.values.end());
  for (auto& l : v.labels) l = (l * 37) % 1000 - 500;  // negative labels too
  v.values.clear();
  for (const std::string ext : {".nii.gz", ".mha", ".nrrd", ".vti", ".vdb"}) {
    SCOPED_TRACE(ext);
    write_volume(v, dir + "/l" + ext);
    const Volume r = read_volume(dir + "/l" + ext, {true, {}});
    EXPECT_EQ(r.labels, v.labels);
    EXPECT_TRUE(r.values.empty());
    EXPECT_EQ(r.pixel_type, ext == ".vdb" ? "float32" : "int32");
  }
}

// A VDB volume whose border is background (0) keeps its dims through the stored dense box.
TEST(VolumesIo, VdbGridNameAndBackground) {
  const std::string dir = scratch("vdb");
  Volume v = test_volume(false);
  for (std::int64_t k = 0; k < 4; ++k)
    for (std::int64_t j = 0; j < 5; ++j)
      for (std::int64_t i = 0; i < 7; ++i) {
        if (i == 0 || j == 0 || k == 0 || i == 6) {
          v.values[static_cast<size_t>(v.geometry.flat_index(i, j, k))] = 0.0f;
        }
      }
  write_volume(v, dir + "/v.vdb");
  const Volume r = read_volume(dir + "/v.vdb#density");
  expect_geometry(r.geometry, v.geometry, 1e-12);
  EXPECT_EQ(r.values, v.values);
  // Zeros inside a box whose faces all hold active voxels: no stored box, the active bounding box
  // gives the dims, and the inactive voxels inside read as the background 0.
  Volume holes = test_volume(true);
  holes.values[static_cast<size_t>(holes.geometry.flat_index(3, 2, 1))] = 0.0f;
  holes.values[static_cast<size_t>(holes.geometry.flat_index(0, 0, 0))] = 0.0f;
  write_volume(holes, dir + "/holes.vdb");
  const Volume rh = read_volume(dir + "/holes.vdb");
  expect_geometry(rh.geometry, holes.geometry, 1e-12);
  EXPECT_EQ(rh.values, holes.values);
  EXPECT_EQ(error_of(dir + "/v.vdb#pressure"),
            "'" + dir + "/v.vdb' has no grid named 'pressure'; its grids: density (float)");
}

// ---- geometry against hand-written headers (an independent statement of the convention) ------

void write_text(const std::string& path, const std::string& header, const void* data,
                size_t bytes) {
  std::ofstream out(path, std::ios::binary);
  out << header;
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
}

// NRRD "space directions" are the physical steps of the three axes (columns of D diag(s)).
TEST(VolumesIo, NrrdHandWrittenObliqueGeometry) {
  const std::string dir = scratch("nrrd");
  std::vector<std::uint16_t> data(3 * 4 * 5);
  for (size_t s = 0; s < data.size(); ++s) data[s] = static_cast<std::uint16_t>(1000 + s);
  const std::string header =
      "NRRD0004\ntype: uint16\ndimension: 3\nspace: left-posterior-superior\nsizes: 3 4 5\n"
      "space directions: (0.6,0.8,0) (-1.6,1.2,0) (0,0,2.5)\nkinds: domain domain domain\n"
      "endian: little\nencoding: raw\nspace origin: (10,-20,30.5)\n\n";
  write_text(dir + "/h.nrrd", header, data.data(), data.size() * 2);
  const Volume r = read_volume(dir + "/h.nrrd");
  GridGeometry want;
  want.dims = {3, 4, 5};
  want.spacing = Vec3(1.0, 2.0, 2.5);
  want.origin = Vec3(10, -20, 30.5);
  want.direction << 0.6, -0.8, 0, 0.8, 0.6, 0, 0, 0, 1;
  expect_geometry(r.geometry, want, 1e-12);
  EXPECT_EQ(r.pixel_type, "uint16");
  ASSERT_EQ(r.values.size(), data.size());
  for (size_t s = 0; s < data.size(); ++s) ASSERT_EQ(r.values[s], float(1000 + s));
  // The same voxel at its physical position: sample (2, 3, 4).
  const Vec3 x = r.geometry.to_physical(Vec3(2, 3, 4));
  EXPECT_NEAR((x - Vec3(10 + 1.2 - 4.8, -20 + 1.6 + 3.6, 30.5 + 10)).norm(), 0.0, 1e-12);
}

// VTK XML image data written by hand: Direction is row-major, and an extent that does not start
// at 0 moves the first sample to origin + D S (2, 1, 0).
TEST(VolumesIo, VtiHandWrittenDirectionAndExtent) {
  const std::string dir = scratch("vti");
  std::string values;
  for (int s = 0; s < 3 * 4 * 2; ++s) values += std::to_string(s * 3) + " ";
  const std::string xml =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" "
      "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
      "<ImageData WholeExtent=\"2 4 1 4 0 1\" Origin=\"1 2 3\" Spacing=\"1 2 0.5\" "
      "Direction=\"0 -1 0 1 0 0 0 0 1\">\n<Piece Extent=\"2 4 1 4 0 1\">\n"
      "<PointData Scalars=\"v\"><DataArray type=\"Int16\" Name=\"v\" format=\"ascii\">" +
      values +
      "</DataArray></PointData>\n<CellData></CellData>\n</Piece>\n</ImageData>\n"
      "</VTKFile>\n";
  write_text(dir + "/h.vti", xml, nullptr, 0);
  const Volume r = read_volume(dir + "/h.vti");
  EXPECT_EQ(r.pixel_type, "int16");
  EXPECT_EQ(r.geometry.dims, (Index3{3, 4, 2}));
  EXPECT_EQ(r.geometry.spacing, Vec3(1, 2, 0.5));
  Mat3 d;
  d << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_EQ(r.geometry.direction, d);
  // origin + D (2 * 1, 1 * 2, 0) = (1, 2, 3) + (-2, 2, 0).
  EXPECT_EQ(r.geometry.origin, Vec3(-1, 4, 3));
  for (size_t s = 0; s < 24; ++s) ASSERT_EQ(r.values[s], float(3 * s));
}

std::string mha_header(const std::string& ndims, const std::string& dim_size,
                       const std::string& element_type, int channels) {
  std::string spacing;
  for (int a = 0; a < std::stoi(ndims); ++a) spacing += a ? " 1" : "1";
  std::string h = "ObjectType = Image\nNDims = " + ndims + "\nBinaryData = True\n" +
                  "BinaryDataByteOrderMSB = False\nElementSpacing = " + spacing +
                  "\nDimSize = " + dim_size + "\n";
  if (channels > 1) h += "ElementNumberOfChannels = " + std::to_string(channels) + "\n";
  return h + "ElementType = " + element_type + "\nElementDataFile = LOCAL\n";
}

TEST(VolumesIo, MetaImageHandWrittenUint8AndInt16) {
  const std::string dir = scratch("mha");
  std::vector<std::uint8_t> bytes(4 * 3 * 2);
  for (size_t s = 0; s < bytes.size(); ++s) bytes[s] = static_cast<std::uint8_t>(250 - s);
  std::string h =
      "ObjectType = Image\nNDims = 3\nBinaryData = True\n"
      "BinaryDataByteOrderMSB = False\nOffset = 1.5 -2 3\n"
      "ElementSpacing = 0.25 0.5 4\nDimSize = 4 3 2\nElementType = MET_UCHAR\n"
      "ElementDataFile = LOCAL\n";
  write_text(dir + "/u8.mha", h, bytes.data(), bytes.size());
  const Volume r = read_volume(dir + "/u8.mha");
  EXPECT_EQ(r.pixel_type, "uint8");
  EXPECT_EQ(r.geometry.dims, (Index3{4, 3, 2}));
  EXPECT_EQ(r.geometry.spacing, Vec3(0.25, 0.5, 4));
  EXPECT_EQ(r.geometry.origin, Vec3(1.5, -2, 3));
  EXPECT_EQ(r.geometry.direction, Mat3::Identity());
  for (size_t s = 0; s < bytes.size(); ++s) ASSERT_EQ(r.values[s], float(250 - s));

  std::vector<std::int16_t> shorts(2 * 2 * 2);
  for (size_t s = 0; s < shorts.size(); ++s) shorts[s] = static_cast<std::int16_t>(-3000 + 7 * s);
  write_text(dir + "/s16.mha", mha_header("3", "2 2 2", "MET_SHORT", 1), shorts.data(), 16);
  const Volume s16 = read_volume(dir + "/s16.mha", {true, {}});
  EXPECT_EQ(s16.pixel_type, "int16");
  EXPECT_EQ(s16.labels, std::vector<std::int32_t>(shorts.begin(), shorts.end()));
}

TEST(VolumesIo, MetaImageBadCompressedDataSize) {
  const std::string dir = scratch("mha_bad_size");
  const std::vector<std::uint8_t> bytes(8, 1);
  for (const std::string size : {"abc", "99999999999999999999999"}) {
    const std::string h =
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
        "CompressedData = True\nCompressedDataSize = " +
        size +
        "\nElementSpacing = 1 1 1\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
        "ElementDataFile = LOCAL\n";
    const std::string file = dir + "/bad_size.mha";
    write_text(file, h, bytes.data(), bytes.size());
    // "abc" stops ITK's header parser; a size past 2^64 reaches octomesh's payload check.
    EXPECT_THAT(error_of(file), StartsWith("'" + file + "'")) << size;
    if (size != "abc") {
      EXPECT_THAT(error_of(file), HasSubstr("CompressedDataSize '" + size + "'"));
    }
  }
}

// A NIfTI-1 file written byte by byte: int16 samples with scl_slope 2 and scl_inter -5.
TEST(VolumesIo, NiftiHandWrittenScaledInt16) {
  const std::string dir = scratch("nifti_scaled");
  std::vector<char> h(352, 0);
  auto put = [&h](size_t at, auto v) { std::memcpy(&h[at], &v, sizeof v); };
  put(0, std::int32_t(348));
  const std::int16_t dim[8] = {3, 4, 3, 2, 1, 1, 1, 1};
  std::memcpy(&h[40], dim, sizeof dim);
  put(70, std::int16_t(4));   // datatype int16
  put(72, std::int16_t(16));  // bitpix
  const float pixdim[8] = {1, 0.5f, 0.75f, 3, 1, 1, 1, 1};
  std::memcpy(&h[76], pixdim, sizeof pixdim);
  put(108, 352.0f);           // vox_offset
  put(112, 2.0f);             // scl_slope
  put(116, -5.0f);            // scl_inter
  put(254, std::int16_t(1));  // sform_code: scanner
  const float srow[12] = {0.5f, 0, 0, -10, 0, 0.75f, 0, 20, 0, 0, 3, 30};
  std::memcpy(&h[280], srow, sizeof srow);
  std::memcpy(&h[344], "n+1", 4);
  std::vector<std::int16_t> data(24);
  for (int s = 0; s < 24; ++s) data[static_cast<size_t>(s)] = static_cast<std::int16_t>(s - 10);
  write_text(dir + "/s.nii", std::string(h.begin(), h.end()), data.data(), 48);
  const Volume r = read_volume(dir + "/s.nii");
  EXPECT_EQ(r.pixel_type, "int16");
  for (int s = 0; s < 24; ++s) ASSERT_EQ(r.values[static_cast<size_t>(s)], 2.0f * (s - 10) - 5);
  EXPECT_EQ(r.geometry.spacing, Vec3(0.5, 0.75, 3));
  EXPECT_EQ(r.geometry.origin, Vec3(10, -20, 30));  // RAS (-10, 20, 30) in LPS
  Mat3 lps = Mat3::Identity();
  lps(0, 0) = lps(1, 1) = -1;
  EXPECT_EQ(r.geometry.direction, lps);
  // Cut short by one sample.
  write_text(dir + "/cut.nii", std::string(h.begin(), h.end()), data.data(), 46);
  EXPECT_EQ(error_of(dir + "/cut.nii"),
            "'" + dir +
                "/cut.nii': cannot read the NIfTI image (truncated or corrupt?): the "
                "header announces 48 data bytes, the file holds 46");
}

// Detached headers: MetaImage .mhd + .raw and NRRD .nhdr + .raw, and a 4-D file.
TEST(VolumesIo, DetachedHeadersAndFourDimensions) {
  const std::string dir = scratch("detached");
  std::vector<float> px(3 * 4 * 5);
  for (size_t s = 0; s < px.size(); ++s) px[s] = float(s) * 0.5f;
  write_text(dir + "/data.raw", "", px.data(), px.size() * 4);
  const std::string mhd =
      "ObjectType = Image\nNDims = 3\nBinaryData = True\n"
      "BinaryDataByteOrderMSB = False\nElementSpacing = 1 2 3\n"
      "DimSize = 3 4 5\nElementType = MET_FLOAT\nElementDataFile = data.raw\n";
  write_text(dir + "/a.mhd", mhd, nullptr, 0);
  const std::string nhdr =
      "NRRD0004\ntype: float\ndimension: 3\nsizes: 3 4 5\n"
      "spacings: 1 2 3\nendian: little\nencoding: raw\n"
      "data file: data.raw\n";
  write_text(dir + "/a.nhdr", nhdr, nullptr, 0);
  for (const std::string name : {"/a.mhd", "/a.nhdr"}) {
    SCOPED_TRACE(name);
    const Volume r = read_volume(dir + name);
    EXPECT_EQ(r.values, px);
    EXPECT_EQ(r.geometry.spacing, Vec3(1, 2, 3));
  }
  write_text(dir + "/short.raw", "", px.data(), px.size() * 4 - 8);
  write_text(dir + "/short.mhd",
             mhd.substr(0, mhd.find("ElementDataFile")) + "ElementDataFile = short.raw\n", nullptr,
             0);
  EXPECT_EQ(error_of(dir + "/short.mhd"),
            "'" + dir +
                "/short.mhd': cannot read the MetaImage image (truncated or corrupt?): it "
                "needs 240 data bytes, the file holds 232");

  std::vector<float> two(3 * 4 * 5 * 2, 1.0f);
  write_text(dir + "/one.mha", mha_header("4", "3 4 5 1", "MET_FLOAT", 1), px.data(), 240);
  EXPECT_EQ(read_volume(dir + "/one.mha").values, px);
  write_text(dir + "/two.mha", mha_header("4", "3 4 5 2", "MET_FLOAT", 1), two.data(), 480);
  EXPECT_EQ(error_of(dir + "/two.mha"),
            "'" + dir +
                "/two.mha' is a 4-D image (3 x 4 x 5 x 2); octomesh needs a 3-D volume "
                "(a 4-D file must hold a single volume)");
}

// ---- DICOM ------------------------------------------------------------------------------------

TEST(VolumesIo, DicomSeriesRoundTrip) {
  const std::string dir = scratch("dicom") + "/series";
  Volume v = test_volume(true);
  for (size_t s = 0; s < v.values.size(); ++s) v.values[s] = float(int(s * 13) % 900 - 300);
  write_dicom_series(v, dir);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 4);
  const Volume r = read_volume(dir);
  // DICOM writes positions and spacings as decimal strings of at most 16 characters.
  expect_geometry(r.geometry, v.geometry, 1e-5);
  EXPECT_EQ(r.values, v.values);
  EXPECT_EQ(r.pixel_type, "int16");
  const std::string empty = scratch("dicom_empty");
  EXPECT_THAT(error_of(empty), StartsWith("folder '" + empty + "' holds no DICOM series"));
}

TEST(VolumesIo, DicomOutOfRangeLeavesNoFolder) {
  const std::string dir = scratch("dicom_range") + "/series";
  Volume v = test_volume(false);
  v.values[5] = 40000.0f;
  try {
    write_dicom_series(v, dir);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), StartsWith("cannot write DICOM series '" + dir + "': voxel (5, 0, 0)"));
    EXPECT_THAT(e.what(), HasSubstr("outside the int16 range"));
  }
  EXPECT_FALSE(fs::exists(dir));
}

// A multi-frame DICOM file written here byte by byte (explicit VR little endian, signed 16-bit
// samples): one file holding the whole volume, its frames the slices.
void put_element(std::string& out, std::uint16_t group, std::uint16_t element, const char* vr,
                 const std::string& value) {
  auto put16 = [&out](std::uint32_t x) {
    out.push_back(static_cast<char>(x & 0xff));
    out.push_back(static_cast<char>((x >> 8) & 0xff));
  };
  put16(group);
  put16(element);
  out.append(vr, 2);
  const std::string v = value.size() % 2 ? value + (std::string(vr) == "UI" ? '\0' : ' ') : value;
  if (std::string(vr) == "OW" || std::string(vr) == "OB") {
    put16(0);
    put16(static_cast<std::uint32_t>(v.size() & 0xffff));
    put16(static_cast<std::uint32_t>(v.size() >> 16));
  } else {
    put16(static_cast<std::uint32_t>(v.size()));
  }
  out += v;
}

std::string us_value(std::uint16_t x) {
  return std::string{static_cast<char>(x & 0xff), static_cast<char>(x >> 8)};
}

void write_multiframe_dicom(const std::string& file, int columns, int rows, int frames,
                            const std::vector<std::int16_t>& samples) {
  std::string meta;
  put_element(meta, 0x0002, 0x0001, "OB", std::string("\0\1", 2));
  put_element(meta, 0x0002, 0x0002, "UI", "1.2.840.10008.5.1.4.1.1.7.3");
  put_element(meta, 0x0002, 0x0003, "UI", "1.2.826.0.1.3680043.2.1125.9.1.3");
  put_element(meta, 0x0002, 0x0010, "UI", "1.2.840.10008.1.2.1");
  std::string out(128, '\0');
  out += "DICM";
  const auto n = static_cast<std::uint32_t>(meta.size());
  put_element(out, 0x0002, 0x0000, "UL",
              std::string{static_cast<char>(n & 0xff), static_cast<char>((n >> 8) & 0xff),
                          static_cast<char>((n >> 16) & 0xff), static_cast<char>(n >> 24)});
  out += meta;
  put_element(out, 0x0008, 0x0016, "UI", "1.2.840.10008.5.1.4.1.1.7.3");
  put_element(out, 0x0008, 0x0018, "UI", "1.2.826.0.1.3680043.2.1125.9.1.3");
  put_element(out, 0x0008, 0x0060, "CS", "OT");
  put_element(out, 0x0020, 0x000D, "UI", "1.2.826.0.1.3680043.2.1125.9.1.1");
  put_element(out, 0x0020, 0x000E, "UI", "1.2.826.0.1.3680043.2.1125.9.1.2");
  put_element(out, 0x0028, 0x0002, "US", us_value(1));
  put_element(out, 0x0028, 0x0004, "CS", "MONOCHROME2");
  put_element(out, 0x0028, 0x0008, "IS", std::to_string(frames));
  put_element(out, 0x0028, 0x0010, "US", us_value(static_cast<std::uint16_t>(rows)));
  put_element(out, 0x0028, 0x0011, "US", us_value(static_cast<std::uint16_t>(columns)));
  put_element(out, 0x0028, 0x0100, "US", us_value(16));
  put_element(out, 0x0028, 0x0101, "US", us_value(16));
  put_element(out, 0x0028, 0x0102, "US", us_value(15));
  put_element(out, 0x0028, 0x0103, "US", us_value(1));
  std::string pixels;
  for (std::int16_t v : samples) pixels += us_value(static_cast<std::uint16_t>(v));
  put_element(out, 0x7FE0, 0x0010, "OW", pixels);
  std::ofstream(file, std::ios::binary) << out;
}

TEST(VolumesIo, DicomMultiFrameFile) {
  const std::string dir = scratch("dicom_multiframe");
  std::vector<std::int16_t> samples;
  for (int s = 0; s < 4 * 3 * 5; ++s) samples.push_back(static_cast<std::int16_t>(s * 7 - 100));
  write_multiframe_dicom(dir + "/frames.dcm", 4, 3, 5, samples);
  const Volume r = read_volume(dir);
  EXPECT_EQ(r.geometry.dims, (Index3{4, 3, 5}));
  ASSERT_EQ(r.values.size(), samples.size());
  for (size_t s = 0; s < samples.size(); ++s) EXPECT_EQ(r.values[s], float(samples[s])) << s;
  EXPECT_EQ(r.pixel_type, "int16");
}

// ---- Colin27 ----------------------------------------------------------------------------------

// A second NIfTI-1 reader, written here from the format's header layout: gunzip through the
// gzip tool, then the header fields at their byte offsets and the raw uint8 samples.
struct HandNifti {
  std::int16_t dim[8];
  float pixdim[8];
  float srow[12];
  std::int16_t sform_code;
  std::vector<std::uint8_t> data;
};

HandNifti read_nifti_by_hand(const std::string& gz, const std::string& tmp) {
  const std::string raw = tmp + "/raw.nii";
  const std::string cmd = "gzip -dc '" + gz + "' > '" + raw + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(raw, std::ios::binary);
  std::vector<char> h(352);
  in.read(h.data(), 352);
  HandNifti n{};
  std::memcpy(n.dim, &h[40], sizeof n.dim);
  std::memcpy(n.pixdim, &h[76], sizeof n.pixdim);
  std::memcpy(n.srow, &h[280], sizeof n.srow);
  std::memcpy(&n.sform_code, &h[254], 2);
  std::int16_t datatype = 0;
  std::memcpy(&datatype, &h[70], 2);
  EXPECT_EQ(datatype, 2);  // uint8, which is what these files hold
  float vox_offset = 0;
  std::memcpy(&vox_offset, &h[108], 4);
  in.seekg(static_cast<std::streamoff>(vox_offset));
  n.data.resize(static_cast<size_t>(n.dim[1]) * n.dim[2] * n.dim[3]);
  in.read(reinterpret_cast<char*>(n.data.data()), static_cast<std::streamsize>(n.data.size()));
  EXPECT_EQ(static_cast<size_t>(in.gcount()), n.data.size());
  fs::remove(raw);
  return n;
}

TEST(VolumesIo, Colin27Ch2betMatchesHandReader) {
  const std::string file = kMricron + "/ch2bet.nii.gz";
  const Volume v = read_volume(file);
  EXPECT_EQ(v.geometry.dims, (Index3{181, 217, 181}));
  EXPECT_EQ(v.geometry.spacing, Vec3(1, 1, 1));
  EXPECT_EQ(v.pixel_type, "uint8");
  const HandNifti h = read_nifti_by_hand(file, scratch("ch2bet"));
  ASSERT_EQ(h.sform_code, 4);  // the sform (RAS) holds the geometry; LPS flips x and y
  EXPECT_EQ(v.geometry.origin, Vec3(-h.srow[3], -h.srow[7], h.srow[11]));
  EXPECT_EQ(v.geometry.origin, Vec3(90, 125, -71));
  Mat3 lps = Mat3::Zero();
  lps.diagonal() << -1, -1, 1;
  EXPECT_EQ(v.geometry.direction, lps);
  ASSERT_EQ(v.values.size(), h.data.size());
  size_t differ = 0;
  for (size_t s = 0; s < h.data.size(); ++s) differ += v.values[s] != float(h.data[s]) ? 1 : 0;
  EXPECT_EQ(differ, 0u);
}

// The read time of this 35.2 M voxel image is measured in bench/, not asserted here.
TEST(VolumesIo, Colin27Ch2better) {
  const Volume v = read_volume(kMricron + "/ch2better.nii.gz");
  EXPECT_EQ(v.geometry.dims, (Index3{301, 370, 316}));
  EXPECT_EQ(v.geometry.spacing, Vec3(0.5, 0.5, 0.5));
  EXPECT_EQ(v.values.size(), 301u * 370u * 316u);
  EXPECT_EQ(v.pixel_type, "uint8");
  // Qform and sform agree here: origin (-75, -107, -69.5) RAS.
  EXPECT_EQ(v.geometry.origin, Vec3(75, 107, -69.5));
}

TEST(VolumesIo, Colin27AalLabels) {
  const std::string file = kMricron + "/aal.nii.gz";
  const Volume v = read_volume(file, {true, {}});
  ASSERT_TRUE(v.is_labels());
  EXPECT_EQ(v.geometry.dims, (Index3{181, 217, 181}));
  std::map<std::int32_t, std::int64_t> counts;
  for (auto l : v.labels) ++counts[l];
  const HandNifti h = read_nifti_by_hand(file, scratch("aal"));
  std::map<std::int32_t, std::int64_t> hand;
  for (auto b : h.data) ++hand[b];
  EXPECT_EQ(counts, hand);
  // What the file holds (the same counts by both readers above, and by a Python count while
  // writing this test): background 0 and the 116 AAL labels 1..116, no others.
  ASSERT_EQ(counts.size(), 117u);
  EXPECT_EQ(counts.begin()->first, 0);
  EXPECT_EQ(counts.rbegin()->first, 116);
  EXPECT_EQ(counts[0], 5629168);
  EXPECT_EQ(counts[1], 28174);   // Precentral_L
  EXPECT_EQ(counts[2], 27058);   // Precentral_R
  EXPECT_EQ(counts[45], 12133);  // Cuneus_L
  EXPECT_EQ(counts[109], 404);   // the smallest region
  EXPECT_EQ(counts[116], 874);
}

// ---- errors -----------------------------------------------------------------------------------

TEST(VolumesIo, MissingFileAndUnknownExtension) {
  const std::string dir = scratch("errors");
  EXPECT_EQ(error_of(dir + "/none.nii"), "input file '" + dir + "/none.nii' does not exist");
  write_text(dir + "/x.png", "not an image", nullptr, 0);
  EXPECT_EQ(error_of(dir + "/x.png"),
            "input file '" + dir +
                "/x.png': unknown image extension .png; known: .nii, .nii.gz, .mha, .mhd, .nrrd, "
                ".nhdr, .vti, .vdb, or a DICOM series folder");
  write_text(dir + "/garbage.nii", std::string(400, 'x'), nullptr, 0);
  EXPECT_EQ(error_of(dir + "/garbage.nii"),
            "'" + dir +
                "/garbage.nii' is not a readable NIfTI file (missing, corrupt or truncated "
                "header)");
  EXPECT_THROW(write_volume(test_volume(false), dir + "/out.png"), InputError);
  EXPECT_FALSE(fs::exists(dir + "/out.png"));
  Volume big;
  big.geometry.dims = {2, 2, 2};
  big.labels = {1, 2, 3, 4, 5, 6, (1 << 24) + 1, 8};
  try {
    write_volume(big, dir + "/big.vdb");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), StartsWith("cannot write '" + dir + "/big.vdb"));
    EXPECT_THAT(e.what(), HasSubstr("label 16777217 at voxel (0, 1, 1) is not exact"));
  }
  EXPECT_FALSE(fs::exists(dir + "/big.vdb"));
  Volume mismatched = test_volume(false);
  mismatched.values.pop_back();
  EXPECT_THROW(write_volume(mismatched, dir + "/m.nii"), InputError);
}

TEST(VolumesIo, TruncatedNiftiGz) {
  const std::string dir = scratch("truncated");
  std::ifstream in(kMricron + "/ch2bet.nii.gz", std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 100000u);
  const std::string cut = dir + "/cut.nii.gz";
  write_text(cut, "", bytes.data(), bytes.size() / 2);
  EXPECT_THAT(error_of(cut),
              StartsWith("'" + cut + "': cannot read the NIfTI image (truncated or corrupt?): "));
  // Whole length, damaged in the middle: zlib's data or CRC check fails.
  for (size_t b = bytes.size() / 2; b < bytes.size() / 2 + 64; ++b) bytes[b] = char(~bytes[b]);
  const std::string bad = dir + "/bad.nii.gz";
  write_text(bad, "", bytes.data(), bytes.size());
  EXPECT_THAT(error_of(bad), StartsWith("'" + bad +
                                        "': cannot read the NIfTI image (truncated or "
                                        "corrupt?): the compressed data is damaged ("));
}

TEST(VolumesIo, TwoDimensionalImages) {
  const std::string dir = scratch("twod");
  const std::vector<float> px(4 * 5, 1.0f);
  write_text(dir + "/flat.mha", mha_header("2", "4 5", "MET_FLOAT", 1), px.data(), 80);
  EXPECT_EQ(error_of(dir + "/flat.mha"),
            "'" + dir + "/flat.mha' is a 2-D image (4 x 5); octomesh needs a 3-D volume");
  write_text(dir + "/slice.mha", mha_header("3", "4 5 1", "MET_FLOAT", 1), px.data(), 80);
  EXPECT_EQ(error_of(dir + "/slice.mha"),
            "'" + dir +
                "/slice.mha' has a single slice (4 x 5 x 1), which is a 2-D image; "
                "octomesh needs a 3-D volume with at least 2 samples along every axis");
}

// NaN and infinity in every float format. (ITK's NIfTI reader turns them into 0 silently;
// read_volume must still see them.)
TEST(VolumesIo, NanVoxelsWithAndWithoutNanAs) {
  const std::string dir = scratch("nan");
  Volume v = test_volume(false);
  const auto inf_at = static_cast<size_t>(v.geometry.flat_index(3, 0, 2));
  const auto nan_at = static_cast<size_t>(v.geometry.flat_index(1, 2, 1));
  v.values[inf_at] = -std::numeric_limits<float>::infinity();
  v.values[nan_at] = std::numeric_limits<float>::quiet_NaN();
  Volume want = test_volume(false);
  want.values[inf_at] = want.values[nan_at] = -7.0f;
  for (const std::string ext : {".nii", ".nii.gz", ".mha", ".nrrd", ".vti", ".vdb"}) {
    SCOPED_TRACE(ext);
    const std::string path = dir + "/nan" + ext;
    write_volume(v, path);
    EXPECT_EQ(error_of(path), "'" + path +
                                  "': 2 voxels are NaN or infinite, the first at voxel (1, 2, 1); "
                                  "pass --nan-as VALUE to replace them");
    EXPECT_EQ(read_volume(path, {false, -7.0f}).values, want.values);
    EXPECT_EQ(
        error_of(path, {true, {}}),
        "'" + path +
            "': voxel (0, 0, 0) holds 0.25, which is not an int32 label; labels "
            "must be integers in [-2147483648, 2147483647] (read the image as values instead)");
  }
}

// Every format written by write_volume, cut to 60 % of its bytes.
TEST(VolumesIo, TruncatedFilesOfEveryFormat) {
  const std::string dir = scratch("cut");
  Volume v;
  v.geometry.dims = {40, 40, 40};
  for (int s = 0; s < 40 * 40 * 40; ++s) v.values.push_back(float(s % 1001) + 0.5f);
  for (const std::string ext : {".nii", ".nii.gz", ".mha", ".nrrd", ".vti", ".vdb"}) {
    SCOPED_TRACE(ext);
    const std::string whole = dir + "/whole" + ext, cut = dir + "/cut" + ext;
    write_volume(v, whole);
    std::ifstream in(whole, std::ios::binary);
    std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    write_text(cut, "", bytes.data(), bytes.size() * 6 / 10);
    EXPECT_THAT(error_of(cut), HasSubstr("(truncated or corrupt?)"));
  }
}

TEST(VolumesIo, RgbImage) {
  const std::string dir = scratch("rgb");
  const std::vector<std::uint8_t> px(3 * 4 * 4 * 4, 7);
  const std::string header =
      "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 3 4 4 4\n"
      "kinds: RGB-color domain domain domain\nendian: little\nencoding: raw\n\n";
  write_text(dir + "/rgb.nrrd", header, px.data(), px.size());
  EXPECT_EQ(error_of(dir + "/rgb.nrrd"),
            "'" + dir +
                "/rgb.nrrd' holds RGB pixels (3 components of unsigned_char); octomesh "
                "reads images with one scalar per voxel: extract one channel first");
  write_text(dir + "/vec.mha", mha_header("3", "4 4 4", "MET_UCHAR", 3), px.data(), px.size());
  EXPECT_THAT(error_of(dir + "/vec.mha"), HasSubstr("(3 components of unsigned_char)"));
}

}  // namespace
}  // namespace octomesh
