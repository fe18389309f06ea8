cmake_minimum_required(VERSION 3.20)
# C is enabled because ITK's CMake package configuration requires it.
project(octomesh VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(OCTOMESH_WERROR "Treat warnings in octomesh's own code as errors" ON)
option(OCTOMESH_BUILD_TESTS "Build the GoogleTest suites" ON)
option(OCTOMESH_BUILD_BENCH "Build the side-by-side benchmarks" ON)

# Warnings for the project's own targets only (third-party headers are included as SYSTEM).
add_library(octomesh_warnings INTERFACE)
target_compile_options(octomesh_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wno-unused-parameter)
if(OCTOMESH_WERROR)
  target_compile_options(octomesh_warnings INTERFACE -Werror)
endif()

# ---- dependencies -------------------------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(Threads REQUIRED)

# The core (volumes, mesh, octree, contour, tetmesh, hexmesh, quality) sees Eigen and TBB only.
add_library(octomesh_deps INTERFACE)
target_link_libraries(octomesh_deps INTERFACE Eigen3::Eigen TBB::tbb Threads::Threads
                      octomesh_warnings)
target_include_directories(octomesh_deps INTERFACE ${PROJECT_SOURCE_DIR})

# Adapters: each heavy library is found here and used by one small target only.
find_package(ITK REQUIRED COMPONENTS ITKCommon ITKIOImageBase ITKIONIFTI ITKIOMeta ITKIONRRD
             ITKIOGDCM ITKGDCM)
find_package(VTK REQUIRED COMPONENTS CommonCore CommonDataModel IOXML IOLegacy IOExodus
             IOImage RenderingCore RenderingOpenGL2 InteractionStyle RenderingFreeType
             FiltersCore FiltersGeneral FiltersGeometry FiltersExtraction IOImage)
# Debian ships OpenVDB's find module, not a package configuration.
list(APPEND CMAKE_MODULE_PATH /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB
     /usr/lib/cmake/OpenVDB /usr/share/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

enable_testing()
if(OCTOMESH_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# ---- the stages, in dependency order -----------------------------------------------------
add_subdirectory(common)
add_subdirectory(volumes)
add_subdirectory(mesh)
add_subdirectory(quality)
add_subdirectory(quality/adapt)
add_subdirectory(octree)
add_subdirectory(contour)
add_subdirectory(tetmesh)
add_subdirectory(hexmesh)
add_subdirectory(apps)
if(OCTOMESH_BUILD_BENCH)
  add_subdirectory(bench)
  add_subdirectory(bench/adapt)
endif()
if(OCTOMESH_BUILD_TESTS)
  add_subdirectory(tests)
endif()
