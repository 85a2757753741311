# One doctest runner per family: tests/<family>/*.cpp -> test_<family>. The tree mirrors
# include/miqd (tests/env/mujoco tests include/miqd/env/mujoco). A family folder is picked up
# automatically, so adding a folder of tests needs no edit here.
# tests/fuzz holds libFuzzer targets instead (root option MIQD_FUZZ).
find_package(doctest REQUIRED)

set(MIQD_TEST_ARGS "" CACHE STRING "Extra arguments passed to every doctest runner (e.g. -tse=slow)")
separate_arguments(miqd_test_args UNIX_COMMAND "${MIQD_TEST_ARGS}")

add_library(miqd_test_main OBJECT main.cpp)
target_link_libraries(miqd_test_main PUBLIC miqd::miqd doctest::doctest miqd_dev_flags)
target_include_directories(miqd_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

file(GLOB miqd_test_families LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT miqd_test_families)
foreach(family IN LISTS miqd_test_families)
  if(NOT IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${family}
     OR family STREQUAL "support" OR family STREQUAL "consumer" OR family STREQUAL "conformance"
     OR family STREQUAL "fuzz" OR family STREQUAL "mpi" OR family STREQUAL "compile_fail"
     OR family STREQUAL "render")
    continue()
  endif()
  file(GLOB_RECURSE sources RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS
       ${CMAKE_CURRENT_SOURCE_DIR}/${family}/*.cpp)
  # A family's mujoco/ folder (tests/env/mujoco) needs the engine: it is a runner of its own,
  # test_<family>_mujoco, built only when miqd has MuJoCo, so that test_<family> is the same
  # runner with or without MuJoCo and a build without it names the tests it lacks.
  set(mujoco_sources ${sources})
  list(FILTER mujoco_sources INCLUDE REGEX "^${family}/mujoco/")
  list(FILTER sources EXCLUDE REGEX "^${family}/mujoco/")
  if(mujoco_sources AND MIQD_WITH_MUJOCO)
    add_executable(test_${family}_mujoco ${mujoco_sources})
    target_link_libraries(test_${family}_mujoco PRIVATE miqd_test_main miqd::mujoco)
    add_test(NAME ${family}_mujoco COMMAND test_${family}_mujoco ${miqd_test_args})
  endif()
  if(NOT sources)
    continue()
  endif()
  add_executable(test_${family} ${sources})
  target_link_libraries(test_${family} PRIVATE miqd_test_main)
  # The allocation tests replace the global operator new and delete to count calls. That
  # replacement lives in this one executable, so that every other one keeps the sanitizers'
  # new/delete checks; its MuJoCo tests are compiled when miqd has MuJoCo.
  if(family STREQUAL "allocations")
    target_sources(test_${family} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support/counting_allocator.cpp)
  endif()
  if(family STREQUAL "algorithm" OR family STREQUAL "allocations")
    if(MIQD_WITH_MUJOCO)
      target_link_libraries(test_${family} PRIVATE miqd::mujoco)
    endif()
  endif()
  # The algorithm family checks docs/pages/algorithms.md against the code.
  if(family STREQUAL "algorithm")
    target_compile_definitions(test_${family} PRIVATE MIQD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
  add_test(NAME ${family} COMMAND test_${family} ${miqd_test_args})
endforeach()

# The renderer (miqd::render) against MuJoCo's own rendering through Mesa, and its videos
# read back with ffprobe. Not in the sanitizer builds: Mesa's software rasteriser is not
# instrumented, and its own allocations would read as leaks.
if(MIQD_HAS_RENDER AND NOT MIQD_SANITIZE AND NOT MIQD_SANITIZE_THREAD)
  file(GLOB miqd_render_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/render/*.cpp)
  add_executable(test_render ${miqd_render_sources})
  target_link_libraries(test_render PRIVATE miqd_test_main miqd::render)
  add_test(NAME render COMMAND test_render ${miqd_test_args})
  # The same with OSMesa, the backend of machines without EGL (a process renders with one).
  add_test(NAME render_osmesa COMMAND test_render ${miqd_test_args})
  set_tests_properties(render_osmesa PROPERTIES ENVIRONMENT "MIQD_GL=osmesa")
endif()

# The network tests again, built for this machine's full instruction set (MIQD_NATIVE, as
# the examples and benchmarks are): where that is AVX-512, the batch passes go through the
# packed matrix-product kernel (include/miqd/nn/detail/gemm_kernel.hpp), which the baseline
# build above never compiles. Its gradients then meet the same finite differences.
if(MIQD_NATIVE)
  file(GLOB miqd_nn_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nn/*.cpp)
  # The optimisers' tests multiply no matrices, and GCC 12's -Warray-bounds misfires in
  # avx512fintrin.h on their 3-element vectors of doubles.
  list(FILTER miqd_nn_sources EXCLUDE REGEX "/optim[.]cpp$")
  add_executable(test_nn_native ${miqd_nn_sources})
  target_link_libraries(test_nn_native PRIVATE miqd_test_main miqd_native_flags)
  # GCC 12 reports -Wuninitialized inside avx512fintrin.h (_mm512_undefined_epi32, reached
  # from Eigen's vectorised sine in the fitting test): a false positive in the compiler's
  # own header, as for -Wmaybe-uninitialized in miqd_native_flags.
  target_compile_options(test_nn_native PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-uninitialized>)
  add_test(NAME nn_native COMMAND test_nn_native ${miqd_test_args})
endif()

# ThreadSanitizer (MIQD_SANITIZE_THREAD): the tests that run work on several threads (the
# pool, the evaluator, the PG operator, every algorithm alias on 1 and 2 threads), in one
# runner so that the rest of their families is not built twice; scripts/test.sh picks the
# multi-threaded test cases with a filter.
if(MIQD_SANITIZE_THREAD)
  add_executable(test_threads
    parallel/thread_pool.cpp parallel/evaluator.cpp variation/policy_gradient.cpp
    algorithm/map_elites.cpp algorithm/pga_map_elites.cpp algorithm/qd_pg.cpp algorithm/miqd.cpp
    algorithm/dcg_map_elites.cpp algorithm/gradient_emitters.cpp)
  target_link_libraries(test_threads PRIVATE miqd_test_main)
  if(MIQD_WITH_MUJOCO)
    target_link_libraries(test_threads PRIVATE miqd::mujoco)
  endif()
endif()

# Every header of include/miqd compiles on its own, and twice in one translation unit
# (its include guard works): one generated source per header, compiled by the test itself
# so that the default build does not pay for it. The sanitizer builds skip it (same code).
if(NOT MIQD_SANITIZE AND NOT MIQD_SANITIZE_THREAD)
  file(GLOB_RECURSE miqd_headers RELATIVE ${PROJECT_SOURCE_DIR}/include CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/include/miqd/*.hpp)
  set(miqd_header_sources)
  foreach(header IN LISTS miqd_headers)
    if(NOT MIQD_WITH_MUJOCO AND header MATCHES "^miqd/(env/mujoco/|mujoco[.]hpp)")
      continue()
    endif()
    if(NOT MIQD_WITH_MPI AND header MATCHES "^miqd/parallel/mpi_")
      continue()
    endif()
    if(NOT MIQD_HAS_RENDER AND header MATCHES "^miqd/render/")
      continue()
    endif()
    string(MAKE_C_IDENTIFIER ${header} id)
    set(source ${CMAKE_CURRENT_BINARY_DIR}/headers_alone/${id}.cpp)
    file(CONFIGURE OUTPUT ${source} CONTENT "#include <${header}>\n#include <${header}>\n")
    list(APPEND miqd_header_sources ${source})
  endforeach()
  add_library(miqd_headers_alone OBJECT EXCLUDE_FROM_ALL ${miqd_header_sources})
  target_link_libraries(miqd_headers_alone PRIVATE miqd::miqd miqd_dev_flags)
  if(MIQD_WITH_MUJOCO)
    target_link_libraries(miqd_headers_alone PRIVATE miqd::mujoco)
  endif()
  if(MIQD_WITH_MPI)
    target_link_libraries(miqd_headers_alone PRIVATE miqd::mpi)
  endif()
  if(MIQD_HAS_RENDER)
    target_link_libraries(miqd_headers_alone PRIVATE miqd::render)
  endif()
  add_test(NAME headers_alone
    COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target miqd_headers_alone)
endif()

# Compositions the library refuses at compile time (tests/compile_fail/*.cpp): each source
# must fail to compile with the message in its first line's "// expect: ..." comment. Each
# is an object library outside `all`, built by its test, which passes when the compiler's
# output holds the message (the exit code is ignored: the build is meant to fail).
file(GLOB miqd_compile_fail_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/*.cpp)
foreach(source IN LISTS miqd_compile_fail_sources)
  get_filename_component(name ${source} NAME_WE)
  file(STRINGS ${source} expect_line LIMIT_COUNT 1 REGEX "^// expect: ")
  string(REGEX REPLACE "^// expect: " "" expect "${expect_line}")
  add_library(compile_fail_${name} OBJECT EXCLUDE_FROM_ALL ${source})
  target_link_libraries(compile_fail_${name} PRIVATE miqd::miqd)
  add_test(NAME compile_fail_${name}
    COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target compile_fail_${name})
  set_tests_properties(compile_fail_${name} PROPERTIES PASS_REGULAR_EXPRESSION "${expect}")
endforeach()

# The QD loop over MPI (parallel::MpiEvaluator): on 1, 2 and 3 processes, rank 0's run of
# MAP-Elites (MA) and PGA-ME (MA) saves the same state as the same run in one process.
if(MIQD_WITH_MPI)
  add_executable(mpi_loop_check mpi/loop_check.cpp)
  target_link_libraries(mpi_loop_check PRIVATE miqd::mpi miqd_dev_flags)
  foreach(ranks 1 2 3)
    add_test(NAME mpi_loop_${ranks}
      COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe ${MPIEXEC_NUMPROC_FLAG} ${ranks}
        $<TARGET_FILE:mpi_loop_check>)
    # Open MPI refuses to run as root unless told (CI machines run as root).
    set_tests_properties(mpi_loop_${ranks} PROPERTIES
      ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
  endforeach()
endif()

# A downstream project builds against an installed miqd via find_package.
add_test(NAME consumer_install
  COMMAND ${CMAKE_COMMAND}
    -DMIQD_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
    -DMIQD_WITH_MUJOCO=${MIQD_WITH_MUJOCO}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)

# The program a user runs: exact resume, refused corrupt checkpoints, refused bad flags.
if(MIQD_BUILD_EXAMPLES)
  # A component of the user's own plugged into MIQD by one template argument.
  add_test(NAME example_custom_part COMMAND $<TARGET_FILE:custom-part>)
  # The three programs of docs/pages/compose.md: MIQD with the BD-distance reward, MAP-Elites
  # with Gaussian mutation, a task of one's own under PGA-ME.
  add_test(NAME example_compose_miqd_bd COMMAND $<TARGET_FILE:compose-miqd-bd>)
  add_test(NAME example_compose_gaussian COMMAND $<TARGET_FILE:compose-gaussian>)
  add_test(NAME example_compose_own_task COMMAND $<TARGET_FILE:compose-own-task>)
  # PGA-ME trains its critic for 300 steps per iteration: fewer iterations keep it short.
  set(miqd_run_iterations_map-elites 30 17)
  set(miqd_run_iterations_pga-me 7 5)
  set(miqd_run_iterations_qd-pg 7 5)
  set(miqd_run_iterations_miqd 7 5)
  foreach(algo map-elites pga-me qd-pg miqd)
    list(GET miqd_run_iterations_${algo} 0 total)
    list(GET miqd_run_iterations_${algo} 1 split)
    add_test(NAME miqd_run_${algo}
      COMMAND ${CMAKE_COMMAND} -DMIQD_RUN=$<TARGET_FILE:miqd-run> -DALGO=${algo}
        -DTOTAL=${total} -DSPLIT=${split}
        -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/miqd_run_${algo}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_miqd_run.cmake)
  endforeach()
  # Faults and bad input (docs/pages/reliability.md): an unwritable or busy --out, kill -9
  # and signals mid-run, special files in place of checkpoints, bad config values.
  foreach(group folder lock kill signals exit config)
    add_test(NAME miqd_run_${group}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/miqd_run_faults.sh ${group}
        $<TARGET_FILE:miqd-run> ${CMAKE_CURRENT_BINARY_DIR}/miqd_run_${group})
  endforeach()
  # The command line (examples/run/cli.hpp): --help, --version, the nearest flag, --list;
  # --resume from the folder's config.json, the default folder; miqd-run evaluate.
  set(miqd_run_cli_groups help resume evaluate)
  # evaluate --video (examples/run/video.hpp), where miqd-run has the renderer.
  if(MIQD_HAS_RENDER AND MIQD_WITH_MUJOCO)
    list(APPEND miqd_run_cli_groups video)
  endif()
  foreach(group IN LISTS miqd_run_cli_groups)
    add_test(NAME miqd_run_cli_${group}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/miqd_run_cli.sh ${group}
        $<TARGET_FILE:miqd-run> ${CMAKE_CURRENT_BINARY_DIR}/miqd_run_cli_${group})
  endforeach()
  # miqd-run-mpi under mpirun (docs/pages/cluster.md): the same run folder as one process on
  # 1, 2 and 3 ranks; a worker killed or hung mid-run ends the job naming it, and --resume
  # on another number of ranks ends exactly as the uninterrupted run.
  if(MIQD_WITH_MPI)
    foreach(group same kill hang signal)
      add_test(NAME miqd_run_mpi_${group}
        COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/miqd_run_mpi.sh ${group}
          $<TARGET_FILE:miqd-run> $<TARGET_FILE:miqd-run-mpi> ${MPIEXEC_EXECUTABLE}
          ${CMAKE_CURRENT_BINARY_DIR}/miqd_run_mpi_${group})
    endforeach()
  endif()
endif()

# The archive files read by numpy (docs/pages/formats.md): the page's example computes the
# same actions as nn::TeamPolicy. Debian's interpreter by default (python3-numpy).
if(EXISTS /usr/bin/python3)
  set(miqd_python_default /usr/bin/python3)
else()
  set(miqd_python_default python3)
endif()
set(MIQD_PYTHON ${miqd_python_default} CACHE STRING "Python 3 with numpy (and matplotlib) for the file-format tests")
add_test(NAME archive_numpy
  COMMAND ${MIQD_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/check_archive_numpy.py $<TARGET_FILE:test_io>
    ${CMAKE_CURRENT_BINARY_DIR}/archive_numpy)
set_tests_properties(archive_numpy PROPERTIES SKIP_RETURN_CODE 77)

# The pictures (scripts/miqd_plot.py, matplotlib) of miqd-run folders: grid, CVT, nested
# 4-D, and mean and band over two seeds.
if(MIQD_BUILD_EXAMPLES)
  add_test(NAME miqd_plot
    COMMAND ${MIQD_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/check_plot.py $<TARGET_FILE:miqd-run>
      ${CMAKE_CURRENT_BINARY_DIR}/miqd_plot)
  set_tests_properties(miqd_plot PROPERTIES SKIP_RETURN_CODE 77)
  # The study runner (scripts/miqd_study.py, docs/pages/study.md) on its smoke budget: every
  # run's row and the figures, finished runs skipped, a killed run resumed, a failed run reported.
  add_test(NAME miqd_study
    COMMAND ${MIQD_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/check_study.py $<TARGET_FILE:miqd-run>
      ${CMAKE_CURRENT_BINARY_DIR}/miqd_study)
  set_tests_properties(miqd_study PROPERTIES SKIP_RETURN_CODE 77)
endif()
# scripts/miqd_report.py in headless Chromium (Selenium): one element per elite, hover,
# click-to-play, a screenshot that is not blank (skipped, exit 77, without the browser).
if(MIQD_HAS_RENDER AND MIQD_BUILD_EXAMPLES AND NOT MIQD_SANITIZE AND NOT MIQD_SANITIZE_THREAD)
  add_test(NAME report_browser
    COMMAND ${MIQD_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/report/check_report.py
      $<TARGET_FILE:miqd-run> ${CMAKE_CURRENT_BINARY_DIR}/report_browser)
  set_tests_properties(report_browser PROPERTIES SKIP_RETURN_CODE 77)
endif()
