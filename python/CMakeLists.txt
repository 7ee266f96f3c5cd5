# The Python module `pivotal` (pybind11 from Debian's pybind11-dev, NumPy
# arrays in and out): a thin layer over the same libraries the program links,
# no maths of its own. Built into build/python/pivotal, where the pytest suite
# (python/tests) imports it; installed into lib/python3/dist-packages.
#
# Debian's Python is the one pybind11-dev and python3-numpy serve; another
# python3 first in PATH (a pyenv, a venv) is not used unless asked for with
# -DPython3_EXECUTABLE.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
find_package(pybind11 2.10 CONFIG QUIET)
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "pivotal: no Python module (needs pybind11-dev and python3-dev)")
  return()
endif()
math(EXPR next_minor "${Python3_VERSION_MINOR} + 1")
set(PIVOTAL_PYTHON_DEPENDS
  "python3 (>= ${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}), python3 (<< ${Python3_VERSION_MAJOR}.${next_minor}), python3-numpy"
  PARENT_SCOPE)
set(PIVOTAL_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
  "Where the Python package pivotal is installed, relative to the prefix")

# NO_EXTRAS: no LTO or stripping of its own; the build type says how to optimise.
pybind11_add_module(pivotal_python MODULE NO_EXTRAS
  src/module.cpp
  src/py_calibrate.cpp
  src/py_recordings.cpp
  src/py_register.cpp
)
# Keywords are read with the run config's field lists (config_fields.h, the
# batch stage's own header), so they keep the config's names, units and checks.
target_include_directories(pivotal_python PRIVATE ${PROJECT_SOURCE_DIR}/pipeline/batch/src)
target_link_libraries(pivotal_python PRIVATE pivotal::pipeline nlohmann_json::nlohmann_json)
pivotal_set_warnings(pivotal_python)
set(PIVOTAL_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/pivotal)
set_target_properties(pivotal_python PROPERTIES OUTPUT_NAME _pivotal
  LIBRARY_OUTPUT_DIRECTORY ${PIVOTAL_PYTHON_PACKAGE_DIR}
  # From lib/python3/dist-packages/pivotal up to the prefix, then the libraries.
  INSTALL_RPATH "$ORIGIN/../../../../${CMAKE_INSTALL_LIBDIR}")
# The package's pure-Python files beside the module in the build tree.
set(PIVOTAL_PYTHON_FILES __init__.py __init__.pyi py.typed)
foreach(f ${PIVOTAL_PYTHON_FILES})
  configure_file(pivotal/${f} ${PIVOTAL_PYTHON_PACKAGE_DIR}/${f} COPYONLY)
  install(FILES pivotal/${f} DESTINATION ${PIVOTAL_PYTHON_INSTALL_DIR}/pivotal)
endforeach()
install(TARGETS pivotal_python LIBRARY DESTINATION ${PIVOTAL_PYTHON_INSTALL_DIR}/pivotal)

if(PIVOTAL_BUILD_TESTS)
  # The pytest suite, one CTest test; it skips (exit 77) without python3-pytest.
  add_test(NAME Python.Pytest COMMAND ${CMAKE_COMMAND} -E env
    PYTHONPATH=${CMAKE_BINARY_DIR}/python
    PIVOTAL_SHARED_DATA=${PIVOTAL_SHARED_DATA}
    PIVOTAL_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    PIVOTAL_BINARY=$<TARGET_FILE:pivotal>
    ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/run_pytest.py ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.Pytest PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
