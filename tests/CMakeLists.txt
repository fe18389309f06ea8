# One test binary per stage: tests/<stage>_*.cpp are picked up automatically and linked against
# the libraries named here. Tests that need the real Colin27 data read it from mricron-data.
set(OCTOMESH_MRICRON_DIR /usr/share/mricron/templates)

function(octomesh_test_suite stage)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${stage}_*.cpp)
  if(NOT sources)
    return()
  endif()
  set(libs)
  foreach(lib ${ARGN})
    if(NOT TARGET ${lib})
      message(FATAL_ERROR "tests/${stage}_*.cpp need the library ${lib}, which is not defined")
    endif()
    list(APPEND libs ${lib})
  endforeach()
  add_executable(test_${stage} ${sources})
  target_link_libraries(test_${stage} PRIVATE ${libs} octomesh_warnings GTest::gtest_main)
  target_include_directories(test_${stage} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(test_${stage} PRIVATE
    OCTOMESH_MRICRON_DIR="${OCTOMESH_MRICRON_DIR}"
    OCTOMESH_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
  gtest_discover_tests(test_${stage} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60)
endfunction()

octomesh_test_suite(common octomesh_common)
octomesh_test_suite(volumes octomesh_volumes octomesh_volume_io)
octomesh_test_suite(mesh octomesh_mesh octomesh_mesh_io)
octomesh_test_suite(quality octomesh_quality octomesh_mesh)
octomesh_test_suite(octree octomesh_octree octomesh_volumes octomesh_volume_io)
octomesh_test_suite(contour octomesh_contour octomesh_octree octomesh_quality octomesh_volumes
                    octomesh_volume_io)
octomesh_test_suite(tetmesh octomesh_tetmesh octomesh_contour octomesh_quality octomesh_volume_io
                    octomesh_mesh_io)
octomesh_test_suite(hexmesh octomesh_hexmesh octomesh_contour octomesh_quality octomesh_volume_io
                    octomesh_mesh_io)
octomesh_test_suite(adapt octomesh_adapt octomesh_quality octomesh_mesh_io octomesh_tetmesh octomesh_volume_io)
# quality/ against VTK (vtkMeshQuality, vtkFlyingEdges3D): tests/qualityvtk_*.cpp.
find_package(VTK REQUIRED COMPONENTS FiltersVerdict FiltersCore CommonDataModel)
octomesh_test_suite(qualityvtk octomesh_quality octomesh_volume_io VTK::FiltersVerdict
                    VTK::FiltersCore VTK::CommonDataModel)
octomesh_test_suite(cli octomesh_common octomesh_mesh_io octomesh_volume_io
                    nlohmann_json::nlohmann_json VTK::IOImage)
add_dependencies(test_cli octomesh)
target_compile_definitions(test_cli PRIVATE OCTOMESH_BINARY="$<TARGET_FILE:octomesh>")
