add_library(octomesh_common STATIC progress.cpp atomic_file.cpp)
target_link_libraries(octomesh_common PUBLIC octomesh_deps)
