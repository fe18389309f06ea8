# Core: the Mesh struct and the file formats written without third-party libraries.
add_library(octomesh_mesh INTERFACE)
target_link_libraries(octomesh_mesh INTERFACE octomesh_common)
