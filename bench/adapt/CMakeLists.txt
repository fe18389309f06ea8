# ugawg_bench: the UGAWG cube cases (linear, polar-1, polar-2) adapted by octomesh_adapt.
# mmg3d, the peer of ANCHORS.md, is not packaged by Debian here, so it is not run.
if(TARGET octomesh_adapt)
  add_executable(ugawg_bench ugawg_bench.cpp)
  target_link_libraries(ugawg_bench PRIVATE octomesh_adapt octomesh_warnings CLI11::CLI11)
endif()
