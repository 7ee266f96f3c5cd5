find_package(benchmark REQUIRED)
function(pivotal_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  pivotal_set_warnings(${name})
endfunction()
pivotal_add_bench(bench_cal SOURCES bench_cal.cpp LIBS pivotal::cal)
pivotal_add_bench(bench_io SOURCES bench_io.cpp LIBS pivotal::pipeline)
pivotal_add_bench(bench_cloud SOURCES bench_cloud.cpp LIBS pivotal::pipeline)
pivotal_add_bench(bench_digitize SOURCES bench_digitize.cpp LIBS pivotal::pipeline)
# Landmark matching by geometry against the number of landmarks.
pivotal_add_bench(bench_match SOURCES bench_match.cpp LIBS pivotal::register)
# Closest points on a 1M-triangle mesh, per mesh-index backend.
pivotal_add_bench(bench_closest SOURCES bench_closest.cpp LIBS pivotal::pipeline)
target_include_directories(bench_closest PRIVATE ${PROJECT_SOURCE_DIR}/pipeline/simulate/src ${PROJECT_SOURCE_DIR}/pipeline/register/src)
# Its reference row: a bare Embree BVH build of the same triangles.
if(PIVOTAL_WITH_EMBREE)
  find_package(embree 3 QUIET)
  if(embree_FOUND)
    target_link_libraries(bench_closest PRIVATE embree)
    target_compile_definitions(bench_closest PRIVATE PIVOTAL_BENCH_BARE_EMBREE=1)
  endif()
endif()
# The whole registration job on a 1M-triangle STL: reading, index, ICP.
pivotal_add_bench(bench_job SOURCES bench_job.cpp LIBS pivotal::pipeline)
target_include_directories(bench_job PRIVATE ${PROJECT_SOURCE_DIR}/pipeline/simulate/src)
# Live latency: runs the tests' OpenIGTLink server in-process.
pivotal_add_bench(bench_igtl SOURCES bench_igtl.cpp ${PROJECT_SOURCE_DIR}/tests/igtl_test_server.cpp
  LIBS pivotal::pipeline pivotal::openigtlink)
target_include_directories(bench_igtl PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# The same with the page of --serve published at 30 Hz to 0 or 2 pages (Beast clients).
pivotal_add_bench(bench_serve SOURCES bench_serve.cpp ${PROJECT_SOURCE_DIR}/tests/igtl_test_server.cpp
  LIBS pivotal::pipeline pivotal::openigtlink Boost::headers nlohmann_json::nlohmann_json)
target_include_directories(bench_serve PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# Surface registration against PCL's ICP and the global start against PCL's
# FPFH: the PCL registration and features modules are dependencies of these
# benchmarks only, never of the program.
find_package(PCL 1.13 REQUIRED COMPONENTS common io registration features kdtree search sample_consensus)
function(pivotal_add_pcl_bench name source)
  pivotal_add_bench(${name} SOURCES ${source} LIBS pivotal::pipeline ${PCL_LIBRARIES})
  target_include_directories(${name} SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/pipeline/simulate/src)
  target_compile_definitions(${name} PRIVATE ${PCL_DEFINITIONS})
  # GCC 12 reports a false -Warray-bounds inside Eigen's SSE loads as PCL's
  # registration templates instantiate them; it is not ours to fix.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${name} PRIVATE -Wno-array-bounds)
  endif()
endfunction()
pivotal_add_pcl_bench(bench_register bench_register.cpp)
pivotal_add_pcl_bench(bench_global bench_global.cpp)
# Open3D (Debian's libopen3d-dev, scripts/bench-deps.sh): optional, for the
# benchmark only. Its point-to-plane ICP sits in its own translation unit,
# away from PCL's headers; bench_register compares it when found.
find_package(Open3D QUIET)
if(Open3D_FOUND)
  add_library(pivotal_bench_open3d STATIC open3d_icp.cpp)
  target_link_libraries(pivotal_bench_open3d PRIVATE Open3D::Open3D)
  target_include_directories(pivotal_bench_open3d SYSTEM PRIVATE $<TARGET_PROPERTY:Open3D::Open3D,INTERFACE_INCLUDE_DIRECTORIES>)
  pivotal_set_warnings(pivotal_bench_open3d)
  target_link_libraries(bench_register PRIVATE pivotal_bench_open3d)
  target_compile_definitions(bench_register PRIVATE PIVOTAL_HAVE_OPEN3D)
  message(STATUS "bench_register: comparing Open3D ${Open3D_VERSION}")
endif()
