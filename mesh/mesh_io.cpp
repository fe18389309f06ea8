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
  // Surface formats: set (with the format's name), write_mesh runs the checks of `write` once
  // itself and calls this unchecked writer on the surface cells.
  void (*write_checked_surface)(const Mesh&, const std::string&);
  const char* surface_format;
};

constexpr Format kFormats[] = {
    {".vtu", write_vtu, read_vtu, nullptr, nullptr},
    {".vtp", write_vtp, read_vtp, write_vtp_surface, "VTK poly data (.vtp)"},
    {".msh", write_gmsh, read_gmsh, nullptr, nullptr},
    {".mesh", write_medit, read_medit, nullptr, nullptr},
    {".meshb", write_meshb, read_meshb, nullptr, nullptr},
    {".inp", write_abaqus, read_abaqus, nullptr, nullptr},
    {".exo", write_exodus, read_exodus, nullptr, nullptr},
    {".stl", write_stl, read_stl, write_stl_surface, "STL"},
    {".ply", write_ply, read_ply, write_ply_surface, "PLY"},
    {".obj", write_obj, read_obj, write_obj_surface, "OBJ"},
    {".off", write_off, read_off, write_off_surface, "OFF"},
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
  out.write_and_commit([&](const std::string& temp) {
    if (format.write_checked_surface != nullptr) {
      write_surface(mesh, format.surface_format, temp, format.write_checked_surface);
    } else {
      format.write(mesh, temp);
    }
  });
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
