# The Python package `miqd`: the extension module _miqd (pybind11) over the same headers and
# the same run program as miqd-run, beside the package's pure-Python files. Built into
# <build>/python/miqd, installed where Debian's python3 finds it
# (<prefix>/lib/python3.X/dist-packages/miqd, the prefix /usr/local by default).
# Debian's interpreter, the one whose dist-packages the install targets, unless told otherwise.
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 3.9 COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG)
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(FATAL_ERROR "MIQD_BUILD_PYTHON needs Python 3 headers and pybind11 (Debian: apt-get install "
                      "python3-dev pybind11-dev, or scripts/install-deps.sh), or -DMIQD_BUILD_PYTHON=OFF")
endif()
if(NOT MIQD_BUILD_EXAMPLES)
  message(FATAL_ERROR "MIQD_BUILD_PYTHON builds miqd-run's program into the module: it needs MIQD_BUILD_EXAMPLES=ON")
endif()

if(NOT MIQD_RUN_HAS_JSON)
  message(FATAL_ERROR "MIQD_BUILD_PYTHON reads and writes configs as JSON: it needs nlohmann-json (Debian: nlohmann-json3-dev)")
endif()

# The run program's packages again: imported targets are visible only in the folder that
# found them (examples/).
find_package(nlohmann_json 3 QUIET)
find_package(CLI11 CONFIG QUIET)

set(miqd_python_package ${PROJECT_BINARY_DIR}/python/miqd)

# NO_EXTRAS: no link-time optimisation and no stripping, so that the module's code is
# compiled exactly as miqd-run's (same flags, -march=native included): miqd.run() gives the
# bit-for-bit results of miqd-run.
pybind11_add_module(_miqd MODULE NO_EXTRAS
  src/module.cpp src/rng.cpp src/tasks.cpp src/archives.cpp src/algorithms.cpp)
target_link_libraries(_miqd PRIVATE miqd::miqd miqd_dev_flags miqd_native_flags)
target_include_directories(_miqd PRIVATE ${PROJECT_SOURCE_DIR}/examples ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(_miqd PRIVATE ${MIQD_RUN_DEFINITIONS})
target_link_libraries(_miqd PRIVATE ${MIQD_RUN_LIBRARIES})
if(MIQD_RUN_INCLUDE_DIRS)
  target_include_directories(_miqd SYSTEM PRIVATE ${MIQD_RUN_INCLUDE_DIRS})
endif()
set_target_properties(_miqd PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${miqd_python_package})

# The pure-Python files, copied beside the module (a change re-runs the copy).
file(GLOB miqd_python_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/miqd/*.py)
foreach(f IN LISTS miqd_python_files)
  get_filename_component(name ${f} NAME)
  configure_file(${f} ${miqd_python_package}/${name} COPYONLY)
endforeach()

set(MIQD_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages" CACHE STRING
    "Where `cmake --install` puts the miqd package, relative to the prefix (Debian's python3 searches /usr/local/lib/python3.X/dist-packages)")
install(TARGETS _miqd LIBRARY DESTINATION ${MIQD_PYTHON_INSTALL_DIR}/miqd COMPONENT python)
install(FILES ${miqd_python_files} DESTINATION ${MIQD_PYTHON_INSTALL_DIR}/miqd COMPONENT python)

# The package's tests (tests/python/test_*.py, pytest from Debian's python3-pytest) against
# this build's module and miqd-run.
if(MIQD_BUILD_TESTS)
  add_test(NAME python_package
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tests/python)
  set_tests_properties(python_package PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;MIQD_RUN=$<TARGET_FILE:miqd-run>")
endif()
