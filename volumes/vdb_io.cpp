// OpenVDB adapter: float grids in .vdb files, dense over their active bounding box. The only file
// of octomesh's volumes that includes OpenVDB.
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>

#include <cmath>
#include <mutex>

#include "common/errors.h"
#include "common/tolerances.h"
#include "volumes/volume_io_detail.h"

namespace octomesh::detail {

namespace {

// Grid metadata written by write_vdb: the index box of the dense volume, so that a volume whose
// border is at the background value comes back with its full dims.
constexpr const char* kDenseMin = "octomesh_dense_min";
constexpr const char* kDenseMax = "octomesh_dense_max";
constexpr const char* kGridName = "density";

void initialize_openvdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

std::string grid_list(const openvdb::GridPtrVec& grids) {
  std::string out;
  for (const auto& g : grids) {
    out += (out.empty() ? "" : ", ") + g->getName() + " (" + g->valueType() + ")";
  }
  return out.empty() ? "none" : out;
}

openvdb::CoordBBox dense_box(const openvdb::FloatGrid& grid) {
  const auto lo = grid.getMetadata<openvdb::Vec3IMetadata>(kDenseMin);
  const auto hi = grid.getMetadata<openvdb::Vec3IMetadata>(kDenseMax);
  if (lo && hi) {
    return openvdb::CoordBBox(openvdb::Coord(lo->value()), openvdb::Coord(hi->value()));
  }
  return grid.evalActiveVoxelBoundingBox();
}

}  // namespace

Volume read_vdb(const std::string& path, const std::string& grid_name,
                const VolumeReadOptions& options) {
  initialize_openvdb();
  openvdb::FloatGrid::Ptr grid;
  try {
    openvdb::io::File file(path);
    file.open(/*delayLoad=*/false);
    const openvdb::GridPtrVecPtr all = file.readAllGridMetadata();
    std::string name = grid_name;
    if (name.empty()) {
      for (const auto& g : *all) {
        if (g->isType<openvdb::FloatGrid>()) {
          name = g->getName();
          break;
        }
      }
      if (name.empty()) {
        throw InputError("'" + path + "' holds no float grid; its grids: " + grid_list(*all) +
                         "; octomesh reads float grids");
      }
    }
    if (!file.hasGrid(name)) {
      throw InputError("'" + path + "' has no grid named '" + name +
                       "'; its grids: " + grid_list(*all));
    }
    openvdb::GridBase::Ptr base = file.readGrid(name);
    grid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
    if (!grid) {
      throw InputError("'" + path + "': grid '" + name + "' holds " + base->valueType() +
                       " values; octomesh reads float grids");
    }
    file.close();
  } catch (const openvdb::Exception& e) {
    throw InputError("'" + path + "': cannot read the OpenVDB file (truncated or corrupt?): " +
                     std::string(e.what()));
  }
  const openvdb::math::Transform& xf = grid->transform();
  if (!xf.isLinear()) {
    throw InputError("'" + path + "': grid '" + grid->getName() +
                     "' has a non-linear (frustum) transform; octomesh reads linear transforms");
  }
  const openvdb::CoordBBox box = dense_box(*grid);
  if (box.empty()) {
    throw InputError("'" + path + "': grid '" + grid->getName() + "' has no active voxels");
  }
  const openvdb::Coord extent = box.dim();
  std::int64_t dims[3] = {extent.x(), extent.y(), extent.z()};
  check_three_d(path + "#" + grid->getName(), 3, dims);

  Volume v;
  v.pixel_type = "float32";
  GridGeometry& g = v.geometry;
  const openvdb::Vec3d origin = xf.indexToWorld(box.min());
  Mat3 direction;
  for (int a = 0; a < 3; ++a) {
    g.dims[static_cast<size_t>(a)] = dims[a];
    g.origin[a] = origin[a];
    openvdb::Coord step = box.min();
    step[a] += 1;
    const openvdb::Vec3d axis = xf.indexToWorld(step) - origin;
    g.spacing[a] = axis.length();
    for (int b = 0; b < 3; ++b) direction(b, a) = axis[b] / g.spacing[a];
  }
  g.set_direction(direction);
  const auto n = static_cast<std::size_t>(g.sample_count());
  std::vector<float> dense_values(n);
  openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box, dense_values.data());
  openvdb::tools::copyToDense(*grid, dense);
  if (options.labels) {
    labels_from(dense_values.data(), n, v, options, path);
  } else {
    v.values = std::move(dense_values);
    check_finite(v, options, path);
  }
  return v;
}

void write_vdb(const Volume& volume, const std::string& path) {
  initialize_openvdb();
  const GridGeometry& g = volume.geometry;
  // VDB maps row vectors: world = index * M, with the translation in the last row.
  openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
  const Mat3 a = g.direction * g.spacing.asDiagonal();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = a(c, r);
    m(3, r) = g.origin[r];
  }
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName(kGridName);
  grid->setTransform(openvdb::math::Transform::createLinearTransform(m));
  const openvdb::Coord hi(static_cast<int>(g.dims[0] - 1), static_cast<int>(g.dims[1] - 1),
                          static_cast<int>(g.dims[2] - 1));
  const openvdb::CoordBBox box(openvdb::Coord(0, 0, 0), hi);
  std::vector<float> samples;
  if (volume.is_labels()) {
    constexpr std::int32_t kExactInFloat = 1 << 24;
    for (std::size_t s = 0; s < volume.labels.size(); ++s) {
      if (std::abs(volume.labels[s]) > kExactInFloat) {
        throw InputError("cannot write '" + path + "': label " + std::to_string(volume.labels[s]) +
                         " at voxel " + voxel_name(g, static_cast<std::int64_t>(s)) +
                         " is not exact in a float grid; labels up to 2^24 = 16777216 in "
                         "magnitude are (write .nii.gz, .mha, .nrrd or .vti for larger ones)");
      }
    }
    samples.assign(volume.labels.begin(), volume.labels.end());
  }
  // copyFromDense only reads the dense samples; the const_cast saves a copy of the volume.
  float* data = volume.is_labels() ? samples.data() : const_cast<float*>(volume.values.data());
  openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box, data);
  openvdb::tools::copyFromDense(dense, *grid, static_cast<float>(tol::kVdbBackgroundTolerance));
  // copyFromDense drops NaN samples (no comparison with the background holds for them); keep
  // them, so that read_volume reports them like every other format.
  auto accessor = grid->getAccessor();
  const auto n = static_cast<std::size_t>(g.sample_count());
  for (std::size_t s = 0; s < n; ++s) {
    if (!std::isnan(data[s])) continue;
    const auto i = static_cast<std::int64_t>(s);
    accessor.setValue(openvdb::Coord(static_cast<int>(i % g.dims[0]),
                                     static_cast<int>((i / g.dims[0]) % g.dims[1]),
                                     static_cast<int>(i / (g.dims[0] * g.dims[1]))),
                      data[s]);
  }
  // Only a volume whose active voxels do not reach every face needs its box stored; otherwise
  // the file is an ordinary grid that any OpenVDB reader sees the same way.
  if (grid->evalActiveVoxelBoundingBox() != box) {
    grid->insertMeta(kDenseMin, openvdb::Vec3IMetadata(openvdb::Vec3i(0, 0, 0)));
    grid->insertMeta(kDenseMax, openvdb::Vec3IMetadata(openvdb::Vec3i(hi.x(), hi.y(), hi.z())));
  }
  try {
    openvdb::io::File file(path);
    file.write({grid});
    file.close();
  } catch (const openvdb::Exception& e) {
    throw InputError("cannot write '" + path + "': " + std::string(e.what()));
  }
}

}  // namespace octomesh::detail
