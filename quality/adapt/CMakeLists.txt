# quality/adapt/: metric-based anisotropic tet adaptation (metric fields, the cavity operator, the
# unit-mesh loop, Medit .sol files, Hessian metrics). Depends on mesh/, quality/ and volumes/ (the
# Volume of an image whose intensity Hessian gives a metric): it adapts any tet mesh.
file(GLOB OCTOMESH_ADAPT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(octomesh_adapt STATIC ${OCTOMESH_ADAPT_SOURCES})
target_link_libraries(octomesh_adapt PUBLIC octomesh_quality octomesh_mesh octomesh_volumes)
