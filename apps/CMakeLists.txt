find_package(CLI11 REQUIRED)
add_executable(pivotal
  main.cpp
  cli_common.cpp
  cmd_calibrate.cpp
  cmd_calibrate_live.cpp
  cmd_check.cpp
  cmd_digitize.cpp
  live_publish.cpp
  live_guide.cpp
  live_serve.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  live_signals.cpp
  source_options.cpp
  cmd_record.cpp
  cmd_register.cpp
  cmd_simulate.cpp
  cmd_simulate_session.cpp
  cmd_run.cpp
)
target_link_libraries(pivotal PRIVATE pivotal::pipeline CLI11::CLI11 nlohmann_json::nlohmann_json)
pivotal_set_warnings(pivotal)

# The page of `--serve` (apps/web/) and three.js from Debian's libjs-three,
# built into the binary (cmake/embed_files.cmake), so that the page never
# reaches the network and the package needs no three.js at run time.
set(PIVOTAL_THREE_JS "/usr/share/javascript/three/three.min.js" CACHE FILEPATH "three.min.js built into the page of --serve")
if(NOT EXISTS "${PIVOTAL_THREE_JS}")
  message(FATAL_ERROR "pivotal: ${PIVOTAL_THREE_JS} not found: the page of --serve needs three.js "
    "(Debian's libjs-three; scripts/install-deps.sh installs it), or set PIVOTAL_THREE_JS")
endif()
set(web_dir ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(web_assets
  "${web_dir}/index.html|/|text/html"
  "${web_dir}/pivotal.js|/pivotal.js|application/javascript"
  "${web_dir}/pivotal.css|/pivotal.css|text/css"
  "${PIVOTAL_THREE_JS}|/three.min.js|application/javascript")
set(web_files ${web_dir}/index.html ${web_dir}/pivotal.js ${web_dir}/pivotal.css ${PIVOTAL_THREE_JS})
string(REPLACE ";" "$<SEMICOLON>" web_assets_arg "${web_assets}")
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp "-DASSETS=${web_assets_arg}"
    -P ${CMAKE_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${web_files} ${CMAKE_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "Building the page of --serve into pivotal"
  VERBATIM)
target_include_directories(pivotal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
