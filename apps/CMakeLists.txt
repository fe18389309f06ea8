# The off-screen renderer: the only part of apps/ that sees VTK.
add_library(octomesh_render STATIC render_vtk.cpp)
target_link_libraries(octomesh_render
  PUBLIC octomesh_mesh_io
  PRIVATE octomesh_warnings VTK::CommonCore VTK::CommonDataModel VTK::RenderingCore
          VTK::RenderingOpenGL2 VTK::FiltersCore VTK::FiltersGeometry VTK::FiltersExtraction
          VTK::IOImage)
vtk_module_autoinit(TARGETS octomesh_render MODULES VTK::RenderingOpenGL2 VTK::RenderingCore)

add_executable(octomesh
  octomesh.cpp report.cpp input.cpp octree_cli.cpp output_frame.cpp virtual_display.cpp
  cmd_info.cpp cmd_surface.cpp cmd_tet.cpp cmd_tet_labels.cpp cmd_hex.cpp cmd_adapt.cpp cmd_quality.cpp cmd_convert.cpp cmd_render.cpp)
target_link_libraries(octomesh PRIVATE octomesh_render octomesh_adapt octomesh_tetmesh octomesh_hexmesh octomesh_contour octomesh_quality
  octomesh_mesh_io octomesh_volume_io octomesh_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
