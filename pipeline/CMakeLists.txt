# pipeline: one folder and one static library per stage. A stage may use
# the stages before it in this order, never one after (scripts/check-layering.sh
# holds it in CI), and links only the ones it uses:
#
#   io ← calibrate ← digitize ← register ← report ← batch      io ← simulate
#
# Public headers live under <stage>/include/pivotal/<stage>/ and expose Eigen
# and the standard library only; PCL, VTK, Embree, OpenIGTLink, oneTBB and
# nlohmann-json stay PRIVATE, in the translation units that need them.
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(VTK 9 REQUIRED COMPONENTS CommonCore CommonDataModel)
# OpenIGTLink (live sources): Debian's config defines no imported target, so
# one is made here from its variables, headers as SYSTEM; tests and benchmarks
# that run a server link pivotal::openigtlink too.
find_package(OpenIGTLink REQUIRED NO_MODULE)
find_library(PIVOTAL_OPENIGTLINK_LIBRARY NAMES ${OpenIGTLink_LIBRARIES} HINTS ${OpenIGTLink_LIBRARY_DIRS} REQUIRED)
add_library(pivotal_openigtlink INTERFACE IMPORTED GLOBAL)
add_library(pivotal::openigtlink ALIAS pivotal_openigtlink)
target_include_directories(pivotal_openigtlink SYSTEM INTERFACE ${OpenIGTLink_INCLUDE_DIRS})
target_link_libraries(pivotal_openigtlink INTERFACE ${PIVOTAL_OPENIGTLINK_LIBRARY} Threads::Threads)

# pivotal_add_stage(NAME SOURCES ... [PUBLIC deps...] [PRIVATE deps...])
# The library pivotal_NAME with its ALIAS pivotal::NAME, public headers from
# NAME/include, private headers beside the sources in NAME/src.
function(pivotal_add_stage name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(pivotal_${name} ${ARG_SOURCES})
  add_library(pivotal::${name} ALIAS pivotal_${name})
  target_include_directories(pivotal_${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  pivotal_library_properties(pivotal_${name} ${name})
  target_link_libraries(pivotal_${name} PUBLIC ${ARG_PUBLIC} PRIVATE nlohmann_json::nlohmann_json ${ARG_PRIVATE})
  pivotal_set_warnings(pivotal_${name})
endfunction()

add_subdirectory(io)
add_subdirectory(calibrate)
add_subdirectory(digitize)
add_subdirectory(register)
add_subdirectory(report)
add_subdirectory(batch)
add_subdirectory(simulate)

# Every stage at once, for the program and for tests and benchmarks that
# cross stages.
add_library(pivotal_pipeline INTERFACE)
add_library(pivotal::pipeline ALIAS pivotal_pipeline)
set_target_properties(pivotal_pipeline PROPERTIES EXPORT_NAME pipeline)
target_link_libraries(pivotal_pipeline INTERFACE pivotal::batch pivotal::simulate)
