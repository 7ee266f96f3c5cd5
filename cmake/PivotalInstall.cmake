# What `cmake --install` puts where, and the Debian package CPack makes of it
# (`cpack -G DEB` in the build tree; scripts/package-test.sh builds and checks it).
#
#   bin/pivotal                                  the program
#   lib/libpivotal_*.so.*                        libcal and the stages
#   include/pivotal/...                          their public headers (Eigen and the standard library only)
#   lib/cmake/pivotal/pivotalConfig.cmake        find_package(pivotal): pivotal::cal, pivotal::io, ...
#   lib/python3/dist-packages/pivotal/           the Python module (python/)
#   share/doc/pivotal/                           README and docs/
include(CMakePackageConfigHelpers)

set(PIVOTAL_LIBRARY_TARGETS pivotal_cal pivotal_io pivotal_calibrate pivotal_digitize pivotal_register
  pivotal_report pivotal_batch pivotal_simulate pivotal_pipeline)
set(PIVOTAL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pivotal)

install(TARGETS pivotal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(BUILD_SHARED_LIBS)
  install(TARGETS ${PIVOTAL_LIBRARY_TARGETS} EXPORT pivotalTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  # json_util.h sits among io's headers but is the stages' own (it includes
  # nlohmann-json, which no installed header may need).
  foreach(dir libcal pipeline/io pipeline/calibrate pipeline/digitize pipeline/register pipeline/report
      pipeline/batch pipeline/simulate)
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
      PATTERN json_util.h EXCLUDE)
  endforeach()
  install(EXPORT pivotalTargets NAMESPACE pivotal:: FILE pivotalTargets.cmake DESTINATION ${PIVOTAL_CMAKE_DIR})
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/pivotalConfig.cmake.in
    ${PROJECT_BINARY_DIR}/pivotalConfig.cmake INSTALL_DESTINATION ${PIVOTAL_CMAKE_DIR})
  # Before 1.0 a minor version may break the API, as the soname says.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/pivotalConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/pivotalConfig.cmake ${PROJECT_BINARY_DIR}/pivotalConfigVersion.cmake
    DESTINATION ${PIVOTAL_CMAKE_DIR})
else()
  message(STATUS "pivotal: static libraries are not installed (the CMake package needs BUILD_SHARED_LIBS=ON)")
endif()
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})

# The Debian package: one package with everything above, installed under /usr.
# Its runtime dependencies are the Debian packages that hold the shared
# libraries the program and the libraries load (dpkg-shlibdeps reads them off
# the binaries), plus what the Python module imports and what a project that
# builds on the headers needs.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME pivotal)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "pivotal")
set(CPACK_PACKAGE_CONTACT "pivotal developers <pivotal@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "tracked-pointer calibration, digitizing and registration with honest errors")
set(CPACK_PACKAGE_DESCRIPTION "pivotal turns a tracked pointer into a calibrated 3D digitizer: pivot and spin \
calibration, tip points in a reference frame, landmark and surface registration to meshes with FRE and \
predicted TRE, and study runs with an HTML report. The package holds the program, the shared libraries, \
their headers and CMake package, the Python module and the documentation.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# A shlibs file and the ldconfig trigger for the libraries it installs.
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
# What the Python module needs (python/CMakeLists.txt: Debian's python3 of
# the minor version it was built for, and NumPy); nothing without it.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "${PIVOTAL_PYTHON_DEPENDS}")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libeigen3-dev, cmake")
set(CPACK_STRIP_FILES ON)
include(CPack)
