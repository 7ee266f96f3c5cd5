# libFuzzer targets, one per parser pivotal owns. Built with clang only
# (-DPIVOTAL_BUILD_FUZZERS=ON, usually together with -DPIVOTAL_ASAN=ON);
# scripts/fuzz.sh builds, seeds and runs them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PIVOTAL_BUILD_FUZZERS needs clang (e.g. CXX=clang++-14)")
endif()

function(pivotal_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_property(GLOBAL APPEND PROPERTY PIVOTAL_FUZZERS ${name})
endfunction()

pivotal_add_fuzzer(fuzz_plus SOURCES fuzz_plus.cpp LIBS pivotal::io)
pivotal_add_fuzzer(fuzz_table SOURCES fuzz_table.cpp LIBS pivotal::io)
pivotal_add_fuzzer(fuzz_matrix SOURCES fuzz_matrix.cpp LIBS pivotal::io)
pivotal_add_fuzzer(fuzz_landmarks SOURCES fuzz_landmarks.cpp LIBS pivotal::register)
pivotal_add_fuzzer(fuzz_nrrd SOURCES fuzz_nrrd.cpp LIBS pivotal::io)
pivotal_add_fuzzer(fuzz_ndi SOURCES fuzz_ndi.cpp LIBS pivotal::io)
pivotal_add_fuzzer(fuzz_markups SOURCES fuzz_markups.cpp LIBS pivotal::io)
pivotal_add_fuzzer(fuzz_tool SOURCES fuzz_tool.cpp LIBS pivotal::io)
pivotal_add_fuzzer(fuzz_mesh SOURCES fuzz_mesh.cpp LIBS pivotal::io)
pivotal_add_fuzzer(fuzz_config SOURCES fuzz_config.cpp LIBS pivotal::batch)
# The OpenIGTLink message handling is private to io (igtl_link.h).
pivotal_add_fuzzer(fuzz_igtl SOURCES fuzz_igtl.cpp LIBS pivotal::io)
target_include_directories(fuzz_igtl PRIVATE ${PROJECT_SOURCE_DIR}/pipeline/io/src/sources)

get_property(all_fuzzers GLOBAL PROPERTY PIVOTAL_FUZZERS)
add_custom_target(fuzzers DEPENDS ${all_fuzzers})
