# pipeline: frame sources and writers (and, later, digitizing, registration and
# reports). Algorithms work on Eigen types; PCL stays in a few io translation
# units and out of every public header.
add_library(pivotal_pipeline
  src/error.cpp
  src/text_scan.cpp
  src/plus_reader.cpp
  src/plus_frames.cpp
  src/plus_writer.cpp
  src/table_reader.cpp
  src/table_layout.cpp
  src/matrix_reader.cpp
  src/ndi_csv_reader.cpp
  src/ndi_csv_row.cpp
  src/nrrd_reader.cpp
  src/record.cpp
  src/open_source.cpp
  src/igtl_link.cpp
  src/igtl_address.cpp
  src/igtl_source.cpp
  src/live_calibration.cpp
  src/tool_stream.cpp
  src/atomic_file.cpp
  src/calibration.cpp
  src/calibration_output.cpp
  src/version.cpp
  src/cloud_check.cpp
  src/cloud_io.cpp
  src/cloud_text.cpp
  src/mesh_io.cpp
  src/mesh_stl.cpp
  src/mesh_pcl.cpp
  src/mesh_vtk.cpp
  src/simulate_mesh.cpp
  src/simulate_session.cpp
  src/simulate_output.cpp
  src/tool_file.cpp
  src/tool_file_plus.cpp
  src/tip_stream.cpp
  src/landmarks.cpp
  src/landmark_stats.cpp
  src/sweep.cpp
  src/huge_pages.cpp
  src/markups_write.cpp
  src/markups_read.cpp
  src/digitize_run.cpp
  src/digitize_output.cpp
  src/config_fields.cpp
  src/run_config.cpp
  src/file_hash.cpp
  src/library_versions.cpp
  src/truth_compare.cpp
  src/report_svg.cpp
  src/report_html.cpp
  src/batch_run.cpp
  src/landmark_registration.cpp
  src/landmark_files.cpp
  src/itk_transform.cpp
  src/register_run.cpp
  src/register_output.cpp
  src/triangle_distance.cpp
  src/mesh_index.cpp
  src/surface_registration.cpp
  src/surface_init.cpp
  src/weak_directions.cpp
)
add_library(pivotal::pipeline ALIAS pivotal_pipeline)
target_include_directories(pivotal_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
find_package(Threads REQUIRED)
target_link_libraries(pivotal_pipeline PUBLIC pivotal::cal
  PRIVATE nlohmann_json::nlohmann_json pugixml::pugixml Threads::Threads)
target_compile_definitions(pivotal_pipeline PRIVATE
  PIVOTAL_VERSION="${PROJECT_VERSION}" PIVOTAL_GIT_REVISION="${PIVOTAL_GIT_REVISION}")
pivotal_set_warnings(pivotal_pipeline)
# PCL (and the VTK it brings) for clouds and meshes: PRIVATE, headers as
# SYSTEM so their warnings do not count; only cloud_io.cpp and mesh_pcl.cpp
# include them.
target_include_directories(pivotal_pipeline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(pivotal_pipeline PRIVATE ${PCL_LIBRARIES})
# OpenIGTLink (live sources): Debian's config defines no imported target, so
# one is made here from its variables, headers as SYSTEM; tests and benchmarks
# that run a server link pivotal::openigtlink too.
find_package(OpenIGTLink REQUIRED NO_MODULE)
find_library(PIVOTAL_OPENIGTLINK_LIBRARY NAMES ${OpenIGTLink_LIBRARIES} HINTS ${OpenIGTLink_LIBRARY_DIRS} REQUIRED)
add_library(pivotal_openigtlink INTERFACE IMPORTED GLOBAL)
add_library(pivotal::openigtlink ALIAS pivotal_openigtlink)
target_include_directories(pivotal_openigtlink SYSTEM INTERFACE ${OpenIGTLink_INCLUDE_DIRS})
target_link_libraries(pivotal_openigtlink INTERFACE ${PIVOTAL_OPENIGTLINK_LIBRARY} Threads::Threads)
target_link_libraries(pivotal_pipeline PRIVATE pivotal::openigtlink)
# Batch runs: subjects in parallel with oneTBB, SHA-256 of inputs with OpenSSL.
find_package(TBB REQUIRED)
find_package(OpenSSL REQUIRED)
target_link_libraries(pivotal_pipeline PRIVATE TBB::tbb OpenSSL::Crypto)
target_compile_definitions(pivotal_pipeline PRIVATE
  PIVOTAL_OPENIGTLINK_VERSION="${OpenIGTLink_VERSION_MAJOR}.${OpenIGTLink_VERSION_MINOR}.${OpenIGTLink_VERSION_PATCH}")
# Closest points on meshes: Embree 3's BVH (rtcPointQuery), parallel batches
# with oneTBB. Both PRIVATE: mesh_index.h hides them behind a pimpl.
find_package(embree 3 REQUIRED)
target_link_libraries(pivotal_pipeline PRIVATE embree)
