# libcal: the calibration stage. Eigen and the standard library only; no PCL,
# no io.
add_library(pivotal_cal
  src/numbers.cpp
  src/pose.cpp
  src/pivot_lsq.cpp
  src/pivot_alt.cpp
  src/pivot_robust.cpp
  src/pivot_quality.cpp
  src/pivot.cpp
  src/spin.cpp
  src/simulate.cpp
  src/time_offset.cpp
  src/simulate_reference.cpp
  src/names.cpp
  src/settings_check.cpp
)
add_library(pivotal::cal ALIAS pivotal_cal)
target_include_directories(pivotal_cal PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
pivotal_library_properties(pivotal_cal cal)
find_package(Threads REQUIRED)
target_link_libraries(pivotal_cal PUBLIC Eigen3::Eigen PRIVATE Threads::Threads)
pivotal_set_warnings(pivotal_cal)
