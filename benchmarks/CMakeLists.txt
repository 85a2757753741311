# Each benchmarks/*.cpp is one Google Benchmark program, bench_<file>.
find_package(benchmark REQUIRED)

# bench_nn_kernels compares the networks with libtorch's C++ API where Debian's libtorch-dev
# is installed (scripts/install-deps.sh installs it with the benchmark dependencies).
option(MIQD_BENCH_LIBTORCH "Add libtorch's columns to bench_nn_kernels when libtorch is found" ON)
if(MIQD_BENCH_LIBTORCH)
  find_package(Torch QUIET)
  if(Torch_FOUND)
    message(STATUS "miqd: bench_nn_kernels with libtorch ${Torch_VERSION}")
  else()
    message(STATUS "miqd: libtorch not found; bench_nn_kernels without its columns")
  endif()
endif()

file(GLOB miqd_benchmarks CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# mpi_*.cpp run under mpirun and need MPI (MIQD_WITH_MPI).
if(NOT MIQD_WITH_MPI)
  list(FILTER miqd_benchmarks EXCLUDE REGEX "/mpi_[^/]*\\.cpp$")
endif()
foreach(src IN LISTS miqd_benchmarks)
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_link_libraries(bench_${name} PRIVATE miqd::miqd miqd_dev_flags miqd_native_flags
                        benchmark::benchmark)
  target_include_directories(bench_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(MIQD_WITH_MUJOCO)
    target_link_libraries(bench_${name} PRIVATE miqd::mujoco)
  endif()
  if(name STREQUAL "nn_kernels" AND MIQD_BENCH_LIBTORCH AND Torch_FOUND)
    target_link_libraries(bench_${name} PRIVATE torch ${CMAKE_DL_LIBS})
    target_compile_definitions(bench_${name} PRIVATE MIQD_BENCH_WITH_TORCH=1)
  endif()
  # bench_peak_memory runs miqd-run and evaluates its memory model (examples/run/memory.hpp).
  if(name STREQUAL "peak_memory")
    target_include_directories(bench_${name} PRIVATE ${PROJECT_SOURCE_DIR}/examples)
    if(TARGET miqd-run)
      add_dependencies(bench_${name} miqd-run)
    endif()
  endif()
  if(name MATCHES "^mpi_")
    target_link_libraries(bench_${name} PRIVATE miqd::mpi)
  endif()
endforeach()
