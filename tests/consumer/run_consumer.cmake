# Installs miqd into a scratch prefix, then configures, builds and runs tests/consumer/app
# against it with find_package(miqd CONFIG REQUIRED): the path a downstream user takes.
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGV}\n${out}\n${err}")
  endif()
endfunction()
run(${CMAKE_COMMAND} -S ${MIQD_SOURCE_DIR} -B ${WORK_DIR}/miqd-build
    -DMIQD_BUILD_TESTS=OFF -DMIQD_BUILD_EXAMPLES=OFF -DMIQD_BUILD_BENCHMARKS=OFF
    -DMIQD_BUILD_DOCS=OFF -DMIQD_WITH_MUJOCO=${MIQD_WITH_MUJOCO}
    -DCMAKE_INSTALL_PREFIX=${prefix})
run(${CMAKE_COMMAND} --install ${WORK_DIR}/miqd-build)
run(${CMAKE_COMMAND} -S ${MIQD_SOURCE_DIR}/tests/consumer/app -B ${WORK_DIR}/app-build
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build ${WORK_DIR}/app-build --parallel 2)
execute_process(COMMAND ${WORK_DIR}/app-build/consumer_app RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "consumer_app:\n${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer_app failed (${rc})")
endif()
message(STATUS "consumer app built and ran against ${prefix}")
