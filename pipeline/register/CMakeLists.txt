# register: landmark registration (paired points), surface registration (ICP
# on the mesh index), the registration's accuracy report and its outputs.
pivotal_add_stage(register
  SOURCES
    src/landmark_registration.cpp
    src/landmark_matching.cpp
    src/triangle_distance.cpp
    src/mesh_index.cpp
    src/morton.cpp
    src/mesh_index_vtk.cpp
    src/surface_registration.cpp
    src/surface_init.cpp
    src/weak_directions.cpp
    src/guidance.cpp
    src/register_run.cpp
    src/register_output.cpp
  PUBLIC pivotal::io
  PRIVATE TBB::tbb Boost::headers VTK::CommonCore VTK::CommonDataModel
)
# Closest points on meshes (mesh_index*.cpp). Two BVH backends, chosen at run
# time: VTK's static cell locator, always built (VTK comes with PCL), and
# Embree 3's rtcPointQuery, the default and the fast one, when CMake finds
# Embree (PIVOTAL_WITH_EMBREE=OFF leaves it out). All PRIVATE: mesh_index.h
# hides them behind a pimpl.
option(PIVOTAL_WITH_EMBREE "Closest points through Embree 3 when it is found" ON)
set(PIVOTAL_HAVE_EMBREE 0)
if(PIVOTAL_WITH_EMBREE)
  find_package(embree 3 QUIET)
  if(embree_FOUND)
    set(PIVOTAL_HAVE_EMBREE 1)
    target_sources(pivotal_register PRIVATE src/mesh_index_embree.cpp)
    target_link_libraries(pivotal_register PRIVATE embree)
  endif()
endif()
if(NOT PIVOTAL_HAVE_EMBREE)
  message(STATUS "pivotal: closest points through VTK's static cell locator only (no Embree 3)")
endif()
set_source_files_properties(src/mesh_index.cpp PROPERTIES COMPILE_DEFINITIONS PIVOTAL_HAVE_EMBREE=${PIVOTAL_HAVE_EMBREE})
