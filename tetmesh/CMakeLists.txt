# tetmesh/: tetrahedral meshes from the signed octree (edge-based pyramids and diamonds).
file(GLOB OCTOMESH_tetmesh_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(OCTOMESH_tetmesh_SOURCES)
  add_library(octomesh_tetmesh STATIC ${OCTOMESH_tetmesh_SOURCES})
  # octomesh_hexmesh: isosurface_projector, for tet_improve_options.
  target_link_libraries(octomesh_tetmesh PUBLIC octomesh_contour octomesh_octree octomesh_mesh
                        octomesh_quality octomesh_volumes octomesh_hexmesh)
endif()
