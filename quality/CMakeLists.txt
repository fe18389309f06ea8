# quality/: validators, metrics, exact predicates, improvement. Depends on mesh/ only.
# Every .cpp in this folder (not in subfolders) belongs to the library.
file(GLOB OCTOMESH_QUALITY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(OCTOMESH_QUALITY_SOURCES)
  add_library(octomesh_quality STATIC ${OCTOMESH_QUALITY_SOURCES})
  find_library(GMP_LIBRARY gmp REQUIRED)
  find_library(GMPXX_LIBRARY gmpxx REQUIRED)
  target_link_libraries(octomesh_quality PUBLIC octomesh_mesh ${GMPXX_LIBRARY} ${GMP_LIBRARY}
                        nlohmann_json::nlohmann_json)
endif()
