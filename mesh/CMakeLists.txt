# mesh/: the Mesh struct helpers and the mesh file formats.
#
# octomesh_mesh (core, Eigen only): every format written without third-party libraries.
add_library(octomesh_mesh STATIC
  mesh_utils.cpp
  format_util.cpp
  gmsh_io.cpp
  medit_io.cpp
  medit_sol.cpp
  meshb_io.cpp
  abaqus_io.cpp
  stl_io.cpp
  ply_io.cpp
  obj_io.cpp
  off_io.cpp)
target_link_libraries(octomesh_mesh PUBLIC octomesh_common)

# octomesh_mesh_io (adapter): VTK XML (.vtu, .vtp), Exodus II (.exo) and the write_mesh /
# read_mesh dispatch by extension. VTK headers appear only in this target's .cpp files.
#
# octomesh_vtk_errors (adapter, tiny): VTK error events collected into one message; shared by
# octomesh_mesh_io and octomesh_volume_io (.vti). VTK headers only in vtk_errors.cpp.
add_library(octomesh_vtk_errors STATIC vtk_errors.cpp)
target_link_libraries(octomesh_vtk_errors PRIVATE VTK::CommonCore)
target_include_directories(octomesh_vtk_errors PUBLIC ${PROJECT_SOURCE_DIR})

add_library(octomesh_mesh_io STATIC vtk_xml_io.cpp exodus_io.cpp mesh_io.cpp)
target_link_libraries(octomesh_mesh_io PUBLIC octomesh_mesh
                      PRIVATE octomesh_vtk_errors VTK::CommonCore VTK::CommonDataModel VTK::IOXML VTK::IOExodus
                              VTK::exodusII)
