# ugawg_bench: the UGAWG cube cases (linear, polar-1, polar-2) adapted by octomesh_adapt.
# mmg3d, the peer of ANCHORS.md, is not packaged by Debian here, so it is not run.
if(TARGET octomesh_adapt)
  add_executable(ugawg_bench ugawg_bench.cpp)
  target_link_libraries(ugawg_bench PRIVATE octomesh_adapt octomesh_warnings CLI11::CLI11)
endif()
# brain_block: the coarse ch2bet block tet mesh of the README's Hessian-metric example.
if(TARGET octomesh_adapt AND TARGET octomesh_volume_io AND TARGET octomesh_tetmesh)
  add_executable(brain_block brain_block.cpp)
  target_link_libraries(brain_block PRIVATE octomesh_tetmesh octomesh_volume_io octomesh_mesh_io
                        octomesh_warnings CLI11::CLI11)
endif()
