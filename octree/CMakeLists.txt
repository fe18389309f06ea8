# octree/: every .cpp in this folder belongs to the library (several engineers add files here).
file(GLOB OCTOMESH_octree_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(OCTOMESH_octree_SOURCES)
  add_library(octomesh_octree STATIC ${OCTOMESH_octree_SOURCES})
  target_link_libraries(octomesh_octree PUBLIC octomesh_volumes)
endif()
