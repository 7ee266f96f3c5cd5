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
  src/open_source.cpp
  src/tool_stream.cpp
  src/atomic_file.cpp
  src/calibration.cpp
  src/calibration_output.cpp
  src/version.cpp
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
