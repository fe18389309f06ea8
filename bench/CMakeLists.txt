# Side-by-side benchmarks against VTK, OpenVDB and CGAL. Its own set of targets: the third-party
# headers used here never reach the core.

# surface_bench: octomesh's surfaces against vtkFlyingEdges3D, vtkMarchingCubes and OpenVDB's
# volumeToMesh on the same volumes. The octomesh rows, the file inputs and the quality columns
# appear as soon as the libraries that provide them exist.
add_executable(surface_bench surface_bench.cpp)
target_link_libraries(surface_bench PRIVATE octomesh_volumes octomesh_warnings CLI11::CLI11
                      VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::FiltersGeneral
                      OpenVDB::openvdb)
foreach(lib octomesh_contour octomesh_quality octomesh_volume_io)
  if(TARGET ${lib})
    target_link_libraries(surface_bench PRIVATE ${lib})
    string(TOUPPER ${lib} flag)
    target_compile_definitions(surface_bench PRIVATE HAVE_${flag}=1)
  endif()
endforeach()

# adaptive_sweep: octomesh's adaptive surface of one input over a range of error tolerances
# (triangles, topology, self-intersections, geometric error).
if(TARGET octomesh_contour AND TARGET octomesh_quality AND TARGET octomesh_volume_io)
  add_executable(adaptive_sweep adaptive_sweep.cpp)
  target_link_libraries(adaptive_sweep PRIVATE octomesh_contour octomesh_quality octomesh_volume_io
                        octomesh_volumes octomesh_warnings CLI11::CLI11)
endif()

# tet_bench: CGAL Mesh_3 (gray-image domain for a mask, labeled-image domain for a label image;
# perturb and exude) and octomesh's tets (tet, tet --labels) with improvement on the same image.
# CGAL (Debian's libcgal-dev) is found here only and never linked into octomesh; without it the
# target is skipped. Not part of `all` (CGAL's headers take minutes to compile): build it with
# `cmake --build build --target tet_bench`.
find_package(CGAL QUIET COMPONENTS ImageIO)
if(CGAL_FOUND AND TARGET octomesh_tetmesh AND TARGET octomesh_hexmesh)
  add_executable(tet_bench EXCLUDE_FROM_ALL tet_bench.cpp)
  target_link_libraries(tet_bench PRIVATE octomesh_tetmesh octomesh_hexmesh octomesh_quality
                        octomesh_volume_io octomesh_volumes octomesh_warnings CLI11::CLI11
                        CGAL::CGAL CGAL::CGAL_ImageIO)
  include(CGAL_TBB_support OPTIONAL)
  if(TARGET CGAL::TBB_support)
    target_link_libraries(tet_bench PRIVATE CGAL::TBB_support)
  endif()
endif()

# hex_bench: the hex pipeline (mesh, pillow, improvement by phase) on an image or a block of it.
if(TARGET octomesh_hexmesh AND TARGET octomesh_volume_io)
  add_executable(hex_bench hex_bench.cpp)
  target_link_libraries(hex_bench PRIVATE octomesh_hexmesh octomesh_quality octomesh_volume_io
                        octomesh_volumes octomesh_warnings CLI11::CLI11)
endif()

# uniform_profile: uniform dual contouring against vtkFlyingEdges3D in one process, runs
# alternating, by CPU time; a mesh hash per run; the driver to run under callgrind for
# instruction counts (see its header).
if(TARGET octomesh_contour AND TARGET octomesh_volume_io)
  add_executable(uniform_profile uniform_profile.cpp)
  target_link_libraries(uniform_profile PRIVATE octomesh_contour octomesh_volume_io
                        octomesh_volumes octomesh_warnings CLI11::CLI11 VTK::CommonCore
                        VTK::CommonDataModel VTK::FiltersCore)
endif()

# tet_improve_bench: the tet improvement of `octomesh tet` on an image or a block of it, timed,
# with the tets left under a dihedral angle classified (boundary faces, shape, needle triangles).
if(TARGET octomesh_tetmesh AND TARGET octomesh_hexmesh AND TARGET octomesh_volume_io)
  add_executable(tet_improve_bench tet_improve_bench.cpp)
  target_link_libraries(tet_improve_bench PRIVATE octomesh_tetmesh octomesh_hexmesh
                        octomesh_quality octomesh_volume_io octomesh_volumes octomesh_warnings
                        CLI11::CLI11)
endif()

# sphere_memory: peak memory of an implicit sphere's adaptive surface against its size at
# 1024^3, 2048^3 and 4096^3 (issue #3's memory target for computed fields).
if(TARGET octomesh_contour)
  add_executable(sphere_memory sphere_memory.cpp)
  target_link_libraries(sphere_memory PRIVATE octomesh_contour octomesh_volumes octomesh_warnings
                        CLI11::CLI11)
endif()

# collapse_bench: the adaptive surface's edge collapse alone (wall and CPU seconds, a hash of the
# result), on an image or a block of it, the surface before the collapse cached in a file.
if(TARGET octomesh_contour AND TARGET octomesh_quality AND TARGET octomesh_volume_io)
  add_executable(collapse_bench collapse_bench.cpp)
  target_link_libraries(collapse_bench PRIVATE octomesh_contour octomesh_quality
                        octomesh_volume_io octomesh_volumes octomesh_warnings CLI11::CLI11)
endif()
