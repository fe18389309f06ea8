#include "mesh/mesh_io.h"

#include <new>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "mesh/abaqus_io.h"
#include "mesh/exodus_io.h"
#include "mesh/gmsh_io.h"
#include "mesh/medit_io.h"
#include "mesh/mesh_utils.h"
#include "mesh/meshb_io.h"
#include "mesh/obj_io.h"
#include "mesh/off_io.h"
#include "mesh/ply_io.h"
#include "mesh/stl_io.h"
#include "mesh/vtk_xml_io.h"

namespace octomesh {
namespace {

struct Format {
  const char* extension;
  void (*write)(const Mesh&, const std::string&);
  Mesh (*read)(const std::string&);
};

constexpr Format kFormats[] = {
    {".vtu", write_vtu, read_vtu},       {".vtp", write_vtp, read_vtp},
    {".msh", write_gmsh, read_gmsh},     {".mesh", write_medit, read_medit},
    {".meshb", write_meshb, read_meshb}, {".inp", write_abaqus, read_abaqus},
    {".exo", write_exodus, read_exodus}, {".stl", write_stl, read_stl},
    {".ply", write_ply, read_ply},       {".obj", write_obj, read_obj},
    {".off", write_off, read_off},
};

std::string known_list() {
  std::string list;
  for (const Format& f : kFormats) list += (list.empty() ? "" : " ") + std::string(f.extension);
  return list;
}

const Format& format_of(const std::string& path, const char* action) {
  const std::string ext = file_extension(path);
  for (const Format& f : kFormats) {
    if (ext == f.extension) return f;
  }
  throw InputError("'" + path + "': cannot " + action + " a mesh with extension '" + ext +
                   "' (known: " + known_list() + ")");
}

}  // namespace

void write_mesh(const Mesh& mesh, const std::string& path) {
  const Format& format = format_of(path, "write");
  check_mesh(mesh, "mesh for '" + path + "'");
  AtomicOutput out(path);
  // Messages name the target, not the temporary file.
  out.write_and_commit([&](const std::string& temp) { format.write(mesh, temp); });
}

Mesh read_mesh(const std::string& path) {
  const Format& format = format_of(path, "read");
  Mesh mesh;
  try {
    mesh = format.read(path);
  } catch (const InputError&) {
    throw;
  } catch (const MeshingError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    // A library's own exception or a parse error: still bad input, named by its file.
    throw InputError("'" + path + "': cannot read the mesh: " + e.what());
  }
  check_mesh(mesh, "'" + path + "'");
  return mesh;
}

std::vector<std::string> mesh_extensions() {
  std::vector<std::string> out;
  for (const Format& f : kFormats) out.emplace_back(f.extension);
  return out;
}

}  // namespace octomesh
