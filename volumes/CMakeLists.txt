# Core: grid geometry, samples, implicit functions, the fields the octree reads. Eigen only.
add_library(octomesh_volumes STATIC volume.cpp grid_field.cpp implicit.cpp)
target_link_libraries(octomesh_volumes PUBLIC octomesh_common)
