# Core: grid geometry, samples, implicit functions, the fields the octree reads. Eigen only.
add_library(octomesh_volumes STATIC volume.cpp grid_field.cpp implicit.cpp
            volume_stats.cpp)
target_link_libraries(octomesh_volumes PUBLIC octomesh_common)

# Adapter: image files through ITK (NIfTI, MetaImage, NRRD, DICOM), VTK (.vti) and OpenVDB
# (.vdb). Their headers appear only in this target's .cpp files and stay private to it.
find_package(ZLIB REQUIRED)  # the NIfTI payload check (payload_checks.cpp)
add_library(octomesh_volume_io STATIC read_volume.cpp payload_checks.cpp itk_io.cpp vtk_image_io.cpp
                                      vdb_io.cpp)
target_link_libraries(octomesh_volume_io PUBLIC octomesh_volumes
                      PRIVATE octomesh_vtk_errors ${ITK_LIBRARIES} VTK::CommonCore VTK::CommonDataModel VTK::IOXML
                              VTK::IOImage OpenVDB::openvdb ZLIB::ZLIB)
target_include_directories(octomesh_volume_io SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
