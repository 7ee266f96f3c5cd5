find_package(GTest REQUIRED)
include(GoogleTest)

# Tests find the real recordings at ../shared/data beside the project, unless
# PIVOTAL_SHARED_DATA points elsewhere; tests that need them skip with a reason
# when the folder is absent.
set(PIVOTAL_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real recordings for tests")

function(pivotal_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    PIVOTAL_SHARED_DATA="${PIVOTAL_SHARED_DATA}"
    PIVOTAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    PIVOTAL_BINARY="$<TARGET_FILE:pivotal>")
  pivotal_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

pivotal_add_test(test_cal SOURCES
  test_pose.cpp test_pivot_lsq.cpp test_pivot_methods.cpp test_pivot_quality.cpp
  test_pivot_uncertainty.cpp test_settings_check.cpp test_spin.cpp
  LIBS pivotal::cal)
pivotal_add_test(test_real SOURCES test_pivot_real.cpp LIBS pivotal::calibrate)
# Every input file checked before it is opened (pipes, devices, links), and the caps of small formats.
pivotal_add_test(test_input_files SOURCES test_input_files.cpp LIBS pivotal::io)
add_dependencies(test_input_files pivotal)
# Checking a tool before use: pipeline::checkTool and `pivotal check`.
pivotal_add_test(test_tool_check SOURCES test_tool_check.cpp LIBS pivotal::calibrate nlohmann_json::nlohmann_json)
add_dependencies(test_tool_check pivotal)
pivotal_add_test(test_io SOURCES
  test_plus_reader.cpp test_plus_writer.cpp test_table_reader.cpp test_matrix_reader.cpp
  test_open_source.cpp test_text_scan.cpp test_parallel_read.cpp
  LIBS pivotal::io)
# test_text_scan reads the readers' own number parsing (a private header).
target_include_directories(test_io PRIVATE ${CMAKE_SOURCE_DIR}/pipeline/io/src)
pivotal_add_test(test_cli SOURCES test_cli.cpp LIBS pivotal::io nlohmann_json::nlohmann_json)
add_dependencies(test_cli pivotal)
# The digitizing stage: tool files, landmarks, sweeps, markups, `pivotal digitize`.
pivotal_add_test(test_digitize SOURCES test_digitize.cpp test_tool_file.cpp test_markups.cpp test_digitize_real.cpp
  test_sweep_reference.cpp test_landmark_visits.cpp
  LIBS pivotal::digitize pivotal::simulate nlohmann_json::nlohmann_json)
add_dependencies(test_digitize pivotal)
# Recorded tracker formats (NDI Track CSV, Polhemus tables) and `pivotal record`.
# ... and labs' own pose tables (preambles, clock columns, several tools per row).
pivotal_add_test(test_recorded SOURCES test_ndi_csv.cpp test_polhemus.cpp test_nrrd.cpp test_lab_tables.cpp
  LIBS pivotal::digitize nlohmann_json::nlohmann_json)
add_dependencies(test_recorded pivotal)
pivotal_add_test(test_record SOURCES test_record.cpp igtl_test_server.cpp
  LIBS pivotal::io pivotal::openigtlink)
add_dependencies(test_record pivotal)
pivotal_add_test(test_cloud_io SOURCES test_cloud_io.cpp test_mesh_io.cpp LIBS pivotal::io)
pivotal_add_test(test_simulate_session SOURCES test_simulate_session.cpp LIBS pivotal::simulate)
add_dependencies(test_simulate_session pivotal)
# The live OpenIGTLink source against a test server on 127.0.0.1.
pivotal_add_test(test_igtl SOURCES test_igtl.cpp test_live_calibration.cpp test_live_digitize.cpp igtl_test_server.cpp
  test_publish.cpp igtl_test_client.cpp test_live_guidance.cpp
  LIBS pivotal::calibrate pivotal::simulate pivotal::openigtlink nlohmann_json::nlohmann_json)
add_dependencies(test_igtl pivotal)
# Config-driven batch runs: configs, the runner, run.json, the HTML report (and its browser test).
pivotal_add_test(test_run SOURCES test_run_config.cpp test_batch_run.cpp test_report_html.cpp
  LIBS pivotal::batch pivotal::report nlohmann_json::nlohmann_json)
add_dependencies(test_run pivotal)
# The registration stage: landmark registration, its files, ITK transforms, `pivotal register`.
pivotal_add_test(test_register SOURCES test_register_landmarks.cpp test_register_files.cpp test_register_cli.cpp
  test_landmark_matching.cpp test_register_match_cli.cpp
  LIBS pivotal::register Boost::headers nlohmann_json::nlohmann_json)
add_dependencies(test_register pivotal)
# The bad-input catalogue (every reader and the CLI on bad input) and write faults (issue 7).
pivotal_add_test(test_bad_input SOURCES test_bad_input.cpp test_faults.cpp igtl_test_server.cpp
  LIBS pivotal::io pivotal::openigtlink nlohmann_json::nlohmann_json)
add_dependencies(test_bad_input pivotal)
# Outputs that never destroy inputs, links, FIFOs, crash leftovers, runs whose stages left nothing.
pivotal_add_test(test_output_safety SOURCES test_output_safety.cpp igtl_test_server.cpp
  LIBS pivotal::io pivotal::openigtlink nlohmann_json::nlohmann_json)
add_dependencies(test_output_safety pivotal)
# Registration to meshes: closest points on triangles, surface ICP.
pivotal_add_test(test_register_surface SOURCES test_mesh_index.cpp test_surface_registration.cpp test_register_sweep_cli.cpp
  LIBS pivotal::register pivotal::simulate nlohmann_json::nlohmann_json)
add_dependencies(test_register_surface pivotal)
# Guidance while digitizing: patches, next-best patch, stop rule, landmark prompts (issue 15).
pivotal_add_test(test_guidance SOURCES test_guidance.cpp LIBS pivotal::register pivotal::simulate)
# Numerical robustness: far from the origin, small rotation spans, nearly collinear landmarks (issue 7).
pivotal_add_test(test_numeric SOURCES test_numeric.cpp LIBS pivotal::digitize pivotal::register pivotal::simulate)
# The layering check itself: planted upward includes are each named.
add_test(NAME LayeringCheck.NamesPlantedUpwardIncludes
  COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/check-layering.sh --self-test)
# The growth plots in docs/images are what the committed rows in
# docs/images/growth-data draw (scripts/plot-growth.py --check: each SVG parses,
# has its series, and equals a fresh drawing). Debian's python3 first.
find_program(PIVOTAL_PYTHON3 python3 HINTS /usr/bin)
if(PIVOTAL_PYTHON3)
  add_test(NAME GrowthPlot.CommittedSvgsAreWhatTheDataDraws
    COMMAND ${PIVOTAL_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/plot-growth.py --check)
endif()
# Estimating the time offset between the pointer's and the reference's streams.
pivotal_add_test(test_time_offset SOURCES test_time_offset.cpp LIBS pivotal::calibrate nlohmann_json::nlohmann_json)
add_dependencies(test_time_offset pivotal)
# A study as a Slurm job array on a single-node Slurm this test starts (scripts/slurm-test.sh):
# the shards' outputs and the merged index equal one run's. Exit 77: Slurm cannot start here.
add_test(NAME Slurm.JobArrayEqualsOneRun
  COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/slurm-test.sh $<TARGET_FILE:pivotal>)
set_tests_properties(Slurm.JobArrayEqualsOneRun PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 240)
# The page of `--serve`: the server (HTTP, WebSocket, safety, slow pages) with a
# Boost.Beast client, and the page itself in headless Chromium against a
# simulated tracker (tests/browser/, puppeteer-core; exit 77: no Chromium,
# node or puppeteer-core here).
pivotal_add_test(test_serve SOURCES test_web_server.cpp test_live_serve.cpp igtl_test_server.cpp
  LIBS pivotal::io pivotal::openigtlink Boost::headers Threads::Threads nlohmann_json::nlohmann_json)
add_dependencies(test_serve pivotal)
add_executable(serve_session_server browser/serve_session_server.cpp igtl_test_server.cpp)
# live_test_util.h (the poses the live tests use) comes with the tests' helpers and GoogleTest.
target_link_libraries(serve_session_server PRIVATE pivotal::io pivotal::openigtlink GTest::gtest)
target_compile_definitions(serve_session_server PRIVATE PIVOTAL_SHARED_DATA="${PIVOTAL_SHARED_DATA}"
  PIVOTAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}" PIVOTAL_BINARY="$<TARGET_FILE:pivotal>")
target_include_directories(serve_session_server PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
pivotal_set_warnings(serve_session_server)
# The page with guidance: app::LiveServer itself (apps/live_serve.cpp and the
# page built into apps/web_assets.cpp) fed a sweep and every guidance field.
set_source_files_properties(${CMAKE_BINARY_DIR}/apps/web_assets.cpp PROPERTIES GENERATED TRUE)
add_executable(serve_guidance_page browser/serve_guidance_page.cpp ${CMAKE_SOURCE_DIR}/apps/live_serve.cpp
  ${CMAKE_BINARY_DIR}/apps/web_assets.cpp)
target_link_libraries(serve_guidance_page PRIVATE pivotal::pipeline nlohmann_json::nlohmann_json)
target_include_directories(serve_guidance_page PRIVATE ${CMAKE_SOURCE_DIR}/apps)
pivotal_set_warnings(serve_guidance_page)
add_dependencies(serve_guidance_page pivotal)  # generates web_assets.cpp
add_test(NAME Serve.PageInHeadlessChromium
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser/run.sh $<TARGET_FILE:pivotal>
    $<TARGET_FILE:serve_session_server> ${CMAKE_CURRENT_BINARY_DIR}/browser-artifacts
    $<TARGET_FILE:serve_guidance_page>)
set_tests_properties(Serve.PageInHeadlessChromium PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
