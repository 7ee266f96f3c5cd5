# io: everything that crosses the program's edge. src/sources: frame sources
# (recordings and the live OpenIGTLink client) and `pivotal record`;
# src/files: tool files, clouds, meshes, markups and landmark files, ITK
# transforms, the PLUS writer; src/common: errors, atomic writes, hashes,
# text scanning, versions. src/sources/web_server.cpp: the page of `--serve`
# (Boost.Beast, kept out of the public headers).
pivotal_add_stage(io
  SOURCES
    src/common/error.cpp
    src/common/text_scan.cpp
    src/common/chunk_pipeline.cpp
    src/common/atomic_file.cpp
    src/common/file_hash.cpp
    src/common/input_file.cpp
    src/common/huge_pages.cpp
    src/common/version.cpp
    src/common/units.cpp
    src/common/library_versions.cpp
    src/sources/plus_reader.cpp
    src/sources/plus_frames.cpp
    src/sources/nrrd_reader.cpp
    src/sources/ndi_csv_reader.cpp
    src/sources/ndi_csv_row.cpp
    src/sources/table_reader.cpp
    src/sources/table_layout.cpp
    src/sources/matrix_reader.cpp
    src/sources/igtl_link.cpp
    src/sources/igtl_address.cpp
    src/sources/igtl_source.cpp
    src/sources/igtl_publisher.cpp
    src/sources/web_server.cpp
    src/sources/open_source.cpp
    src/sources/tool_stream.cpp
    src/sources/record.cpp
    src/files/tool_file.cpp
    src/files/tool_file_plus.cpp
    src/files/cloud_check.cpp
    src/files/cloud_io.cpp
    src/files/cloud_text.cpp
    src/files/mesh_io.cpp
    src/files/mesh_stl.cpp
    src/files/mesh_pcl.cpp
    src/files/mesh_vtk.cpp
    src/files/markups_write.cpp
    src/files/markups_read.cpp
    src/files/landmark_files.cpp
    src/files/itk_transform.cpp
    src/files/plus_writer.cpp
  PUBLIC pivotal::cal
  PRIVATE pugixml::pugixml Threads::Threads Boost::headers pivotal::openigtlink OpenSSL::Crypto ${PCL_LIBRARIES}
)
target_include_directories(pivotal_io PRIVATE src/common src/sources src/files)
# PCL (and the VTK it brings) for clouds and meshes, headers as SYSTEM so
# their warnings do not count; only cloud_io.cpp, mesh_pcl.cpp and
# library_versions.cpp include them. oneTBB's headers for its version only.
target_include_directories(pivotal_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS}
  $<TARGET_PROPERTY:TBB::tbb,INTERFACE_INCLUDE_DIRECTORIES>)
# The version and git revision on the two files that print them only, so a
# new commit recompiles those two and not the whole stage.
set_source_files_properties(src/common/version.cpp src/common/library_versions.cpp PROPERTIES COMPILE_DEFINITIONS
  "PIVOTAL_VERSION=\"${PROJECT_VERSION}\";PIVOTAL_GIT_REVISION=\"${PIVOTAL_GIT_REVISION}\";PIVOTAL_OPENIGTLINK_VERSION=\"${OpenIGTLink_VERSION_MAJOR}.${OpenIGTLink_VERSION_MINOR}.${OpenIGTLink_VERSION_PATCH}\"")
