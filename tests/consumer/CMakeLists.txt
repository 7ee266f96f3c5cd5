# A project that builds on an installed pivotal, as a lab's own program
# would: find_package(pivotal), link a stage, calibrate a recording.
# scripts/package-test.sh configures it against `cmake --install`'s tree.
cmake_minimum_required(VERSION 3.20)
project(pivotal_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(pivotal 0.1 REQUIRED)
add_executable(calibrate_demo main.cpp)
target_link_libraries(calibrate_demo PRIVATE pivotal::calibrate)
