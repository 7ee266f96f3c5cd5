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
