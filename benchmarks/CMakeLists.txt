# Each benchmarks/*.cpp is one Google Benchmark program, bench_<file>.
find_package(benchmark REQUIRED)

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
  if(name MATCHES "^mpi_")
    target_link_libraries(bench_${name} PRIVATE miqd::mpi)
  endif()
endforeach()
