cmake_minimum_required(VERSION 3.20)
# C is enabled on purpose: Debian's VTK config (pulled in by PCL) asks for MPI::MPI_C.
project(pivotal VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(PIVOTAL_BUILD_TESTS "Build the GoogleTest suites" ON)
option(PIVOTAL_BUILD_BENCH "Build the benchmarks in bench/" OFF)
option(PIVOTAL_WERROR "Treat warnings as errors" OFF)
option(PIVOTAL_ASAN "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PIVOTAL_TSAN "Build with ThreadSanitizer" OFF)
option(PIVOTAL_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang only)" OFF)
option(PIVOTAL_BUILD_PYTHON "Build the Python module (pybind11, NumPy) when pybind11 is found" ON)
# pivotal is a library others link (the installed CMake package, the Debian
# package, the Python module), so libcal and the stages are shared libraries
# with a soname; the program and the tests link the same ones.
option(BUILD_SHARED_LIBS "Build libcal and the pipeline stages as shared libraries" ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Calls inside one library need not go through the PLT (nothing interposes
# pivotal's own functions), so GCC inlines across them as in a static build.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-fno-semantic-interposition)
endif()
include(GNUInstallDirs)
# The installed program and Python module find the installed libraries
# relative to themselves, so a tree installed under any prefix runs as is.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PivotalWarnings)
include(PivotalSanitizers)
include(PivotalLibrary)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(pugixml REQUIRED)
# Boost.Math (header-only: distributions for confidence intervals in registration).
find_package(Boost 1.74 REQUIRED)
# PCL (clouds and meshes at the io edge of pipeline only; brings VTK, hence C above).
find_package(PCL 1.13 REQUIRED COMPONENTS common io)

# Version and git revision go into every output the program writes.
find_package(Git QUIET)
set(PIVOTAL_GIT_REVISION "unknown")
if(GIT_FOUND AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    OUTPUT_VARIABLE PIVOTAL_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
endif()

add_subdirectory(libcal)
add_subdirectory(pipeline)
add_subdirectory(apps)

# The layering (README, "Layout"): no include from a stage to one above it,
# none from libcal into pipeline or apps, none from pipeline into apps. Part
# of every build: an offending include fails it, named as FILE:LINE.
add_custom_target(check_layering ALL
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check-layering.sh ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "Checking the layering of includes" VERBATIM)

if(PIVOTAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PIVOTAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(PIVOTAL_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
if(PIVOTAL_BUILD_PYTHON)
  add_subdirectory(python)
endif()
include(PivotalInstall)
