# Each examples/*.cpp is one program named after its file (miqd-run.cpp -> miqd-run).
find_package(nlohmann_json 3 QUIET)
# miqd-run's command line (Debian: libcli11-dev, header-only). Without its CMake package
# the headers are looked for on the include path.
find_package(CLI11 CONFIG QUIET)
if(NOT CLI11_FOUND)
  find_path(MIQD_CLI11_INCLUDE_DIR CLI/CLI.hpp)
  if(NOT MIQD_CLI11_INCLUDE_DIR)
    message(FATAL_ERROR "miqd-run needs CLI11 (Debian: apt-get install libcli11-dev, or scripts/install-deps.sh)")
  endif()
endif()

# The commit the examples are built from, for the archive.json that miqd-run writes (read
# when CMake configures; "unknown" outside a git checkout).
find_package(Git QUIET)
set(miqd_git_commit "unknown")
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE miqd_git_head OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE miqd_git_rc
                  ERROR_QUIET)
  if(miqd_git_rc EQUAL 0 AND miqd_git_head MATCHES "^[0-9a-f]+$")
    set(miqd_git_commit "${miqd_git_head}")
  endif()
endif()

# miqd-run draws archive.png and curves.png with scripts/miqd_plot.py, run by Debian's
# interpreter (python3-matplotlib) where present; both can be overridden at run time
# (MIQD_PYTHON, MIQD_PLOT_SCRIPT in the environment).
find_program(MIQD_PLOT_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT MIQD_PLOT_PYTHON)
  set(MIQD_PLOT_PYTHON python3)
endif()

# One program from one source file, with what the examples link.
function(miqd_example name src)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE miqd::miqd miqd_dev_flags miqd_native_flags)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE MIQD_GIT_COMMIT="${miqd_git_commit}"
    MIQD_PYTHON="${MIQD_PLOT_PYTHON}" MIQD_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/miqd_plot.py")
  if(MIQD_WITH_MUJOCO)
    target_link_libraries(${name} PRIVATE miqd::mujoco)
  endif()
  if(name MATCHES "^miqd-run")
    # evaluate --video (run/video.hpp)
    if(MIQD_HAS_RENDER)
      target_link_libraries(${name} PRIVATE miqd::render)
    endif()
    if(CLI11_FOUND)
      target_link_libraries(${name} PRIVATE CLI11::CLI11)
    else()
      target_include_directories(${name} SYSTEM PRIVATE ${MIQD_CLI11_INCLUDE_DIR})
    endif()
  endif()
  if(nlohmann_json_FOUND)
    target_link_libraries(${name} PRIVATE nlohmann_json::nlohmann_json)
    target_compile_definitions(${name} PRIVATE MIQD_EXAMPLES_HAVE_JSON=1)
  endif()
endfunction()

# What miqd-run's program (examples/run) is compiled with, for the Python module that
# builds the same program (python/CMakeLists.txt).
set(miqd_run_definitions MIQD_GIT_COMMIT="${miqd_git_commit}" MIQD_PYTHON="${MIQD_PLOT_PYTHON}"
    MIQD_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/miqd_plot.py")
set(miqd_run_libraries "")
set(miqd_run_include_dirs "")
if(MIQD_WITH_MUJOCO)
  list(APPEND miqd_run_libraries miqd::mujoco)
endif()
if(MIQD_HAS_RENDER)
  list(APPEND miqd_run_libraries miqd::render)
endif()
if(CLI11_FOUND)
  list(APPEND miqd_run_libraries CLI11::CLI11)
else()
  list(APPEND miqd_run_include_dirs ${MIQD_CLI11_INCLUDE_DIR})
endif()
if(nlohmann_json_FOUND)
  list(APPEND miqd_run_libraries nlohmann_json::nlohmann_json)
  list(APPEND miqd_run_definitions MIQD_EXAMPLES_HAVE_JSON=1)
endif()
set(MIQD_RUN_DEFINITIONS ${miqd_run_definitions} PARENT_SCOPE)
set(MIQD_RUN_HAS_JSON ${nlohmann_json_FOUND} PARENT_SCOPE)
set(MIQD_RUN_LIBRARIES ${miqd_run_libraries} PARENT_SCOPE)
set(MIQD_RUN_INCLUDE_DIRS ${miqd_run_include_dirs} PARENT_SCOPE)

file(GLOB miqd_examples CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src IN LISTS miqd_examples)
  get_filename_component(name ${src} NAME_WE)
  miqd_example(${name} ${src})
endforeach()

# miqd-run-mpi: miqd-run with each batch spread over the processes of an MPI job (rank 0
# runs the loop and writes the run folder; docs/pages/cluster.md).
if(MIQD_WITH_MPI)
  miqd_example(miqd-run-mpi ${CMAKE_CURRENT_SOURCE_DIR}/miqd-run.cpp)
  target_link_libraries(miqd-run-mpi PRIVATE miqd::mpi)
  target_compile_definitions(miqd-run-mpi PRIVATE MIQD_RUN_MPI=1)
endif()
