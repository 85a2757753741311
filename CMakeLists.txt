cmake_minimum_required(VERSION 3.21)
project(miqd VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Quality-diversity multi-agent reinforcement learning (MIQD and baselines)")

option(MIQD_BUILD_TESTS      "Build the doctest unit tests"                 ${PROJECT_IS_TOP_LEVEL})
option(MIQD_BUILD_EXAMPLES   "Build the example programs"                   ${PROJECT_IS_TOP_LEVEL})
option(MIQD_BUILD_BENCHMARKS "Build the Google Benchmark programs"          OFF)
option(MIQD_BUILD_DOCS       "Add the Doxygen 'docs' target"                ${PROJECT_IS_TOP_LEVEL})
option(MIQD_WITH_MUJOCO      "Provide the miqd::mujoco target (MaMuJoCo tasks)" ON)
option(MIQD_SANITIZE         "Build our own targets with AddressSanitizer + UBSan" OFF)
option(MIQD_NATIVE           "Build examples and benchmarks with -march=native" ON)
option(MIQD_FUZZ             "Build the libFuzzer targets tests/fuzz (clang only)" OFF)
option(MIQD_SANITIZE_THREAD  "Build our own targets with ThreadSanitizer" OFF)
option(MIQD_BUILD_PYTHON     "Build the Python package miqd (pybind11; needs the examples)" OFF)
option(MIQD_WITH_MPI         "Provide the miqd::mpi target (parallel::MpiEvaluator, Open MPI)" OFF)
option(MIQD_WITH_RENDER      "Provide the miqd::render target (MuJoCo's renderer without a display) when its headers are found" ON)

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

# The core library: headers only, C++20, Eigen and threads.
add_library(miqd INTERFACE)
add_library(miqd::miqd ALIAS miqd)
target_compile_features(miqd INTERFACE cxx_std_20)
target_include_directories(miqd INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(miqd INTERFACE Eigen3::Eigen Threads::Threads)
set(miqd_export_targets miqd)

# MuJoCo is only needed by include/miqd/env/mujoco/*; it lives behind its own target.
if(MIQD_WITH_MUJOCO)
  find_package(mujoco 2.2 REQUIRED)
  add_library(miqd_mujoco INTERFACE)
  add_library(miqd::mujoco ALIAS miqd_mujoco)
  set_target_properties(miqd_mujoco PROPERTIES EXPORT_NAME mujoco)
  target_link_libraries(miqd_mujoco INTERFACE miqd mujoco::mujoco)
  target_compile_definitions(miqd_mujoco INTERFACE MIQD_HAS_MUJOCO=1)
  list(APPEND miqd_export_targets miqd_mujoco)
endif()

# Rendering (include/miqd/render/*) needs MuJoCo and, to build, the EGL and OSMesa headers
# (Debian's libegl-dev, libosmesa6-dev); their libraries are opened at run time (dlopen), so
# nothing GL is linked and a program that never renders never loads it.
set(MIQD_HAS_RENDER OFF)
if(MIQD_WITH_RENDER AND MIQD_WITH_MUJOCO)
  find_path(MIQD_EGL_INCLUDE_DIR EGL/egl.h)
  find_path(MIQD_OSMESA_INCLUDE_DIR GL/osmesa.h)
  if(MIQD_EGL_INCLUDE_DIR AND MIQD_OSMESA_INCLUDE_DIR)
    add_library(miqd_render INTERFACE)
    add_library(miqd::render ALIAS miqd_render)
    set_target_properties(miqd_render PROPERTIES EXPORT_NAME render)
    target_link_libraries(miqd_render INTERFACE miqd_mujoco ${CMAKE_DL_LIBS})
    target_compile_definitions(miqd_render INTERFACE MIQD_HAS_RENDER=1)
    list(APPEND miqd_export_targets miqd_render)
    set(MIQD_HAS_RENDER ON)
  else()
    message(STATUS "miqd: no EGL/egl.h or GL/osmesa.h (libegl-dev, libosmesa6-dev): no miqd::render")
  endif()
endif()

# MPI is only needed by include/miqd/parallel/mpi_evaluator.hpp; it lives behind its own target.
if(MIQD_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  add_library(miqd_mpi INTERFACE)
  add_library(miqd::mpi ALIAS miqd_mpi)
  set_target_properties(miqd_mpi PROPERTIES EXPORT_NAME mpi)
  target_link_libraries(miqd_mpi INTERFACE miqd MPI::MPI_CXX)
  target_compile_definitions(miqd_mpi INTERFACE MIQD_HAS_MPI=1)
  list(APPEND miqd_export_targets miqd_mpi)
endif()

# Flags for the project's own targets only; never propagated to consumers.
add_library(miqd_dev_flags INTERFACE)
target_compile_options(miqd_dev_flags INTERFACE -Wall -Wextra -Wpedantic -Werror)
if(MIQD_SANITIZE)
  target_compile_options(miqd_dev_flags INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(miqd_dev_flags INTERFACE -fsanitize=address,undefined)
endif()
if(MIQD_SANITIZE_THREAD)
  if(MIQD_SANITIZE)
    message(FATAL_ERROR "MIQD_SANITIZE and MIQD_SANITIZE_THREAD exclude each other")
  endif()
  # GCC 12's -Wstringop-overflow misfires on std::vector::insert of bytes once TSan
  # instruments it ("writing 1 or more bytes into a region of size 0", in stl_algobase.h
  # for miqd::intrinsic's record writer); ASan and the release build see no such overflow.
  target_compile_options(miqd_dev_flags INTERFACE -fsanitize=thread -fno-omit-frame-pointer
    $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overflow>)
  target_link_options(miqd_dev_flags INTERFACE -fsanitize=thread)
endif()
# Examples and benchmarks: full vector width on the machine they are built on.
add_library(miqd_native_flags INTERFACE)
if(MIQD_NATIVE)
  # GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsics headers for
  # Eigen's vectorised min/max (a false positive in avx512fintrin.h, not in our code).
  # -ffp-contract=off: GCC's default for GNU C++ fuses a * b + c into one FMA wherever it
  # finds the pattern, even across statements, once -march=native offers FMA. The results
  # then differ in the last bits from the baseline build's (which has no FMA), from numpy's
  # and from any other compiler's: Rng::uniform(lo, hi), the action noise and the tasks'
  # arithmetic would depend on the build. Off, every scalar operation is rounded as written,
  # so a native build computes what the tests' baseline build and a numpy re-implementation
  # compute. The kernels that want FMA (nn/detail/gemm_kernel.hpp, Eigen's products) call
  # the FMA instructions explicitly and keep them.
  target_compile_options(miqd_native_flags INTERFACE -march=native $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>
    $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(MIQD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MIQD_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(MIQD_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(MIQD_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(MIQD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(MIQD_BUILD_DOCS)
  find_package(Doxygen)
  if(DOXYGEN_FOUND)
    add_custom_target(docs
      COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/docs
      COMMAND ${CMAKE_COMMAND} -E env MIQD_DOCS_OUT=${PROJECT_BINARY_DIR}/docs
              ${DOXYGEN_EXECUTABLE} ${PROJECT_SOURCE_DIR}/Doxyfile
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
      COMMENT "Doxygen: include/miqd and docs/pages (warnings are errors)"
      VERBATIM)
  endif()
endif()

# Install and export: find_package(miqd CONFIG REQUIRED) + miqd::miqd / miqd::mujoco.
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS ${miqd_export_targets} EXPORT miqdTargets)
install(EXPORT miqdTargets NAMESPACE miqd::
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/miqd)
include(CMakePackageConfigHelpers)
set(MIQD_EXPORTS_MUJOCO ${MIQD_WITH_MUJOCO})
set(MIQD_EXPORTS_MPI ${MIQD_WITH_MPI})
configure_package_config_file(cmake/miqdConfig.cmake.in
  ${PROJECT_BINARY_DIR}/miqdConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/miqd)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/miqdConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/miqdConfig.cmake
              ${PROJECT_BINARY_DIR}/miqdConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/miqd)
