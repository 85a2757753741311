# End-to-end check of the miqd-run program on the cheap task:
#  1. a run of TOTAL iterations, and a run stopped at SPLIT then resumed to TOTAL, write the same
#     metrics.csv (all columns but the timings) and all the output files;
#  2. a resume from a corrupted checkpoint (both copies) is refused with a message, and the
#     files are left as they were;
#  3. bad flags are refused with exit code 2.
file(REMOVE_RECURSE ${WORK_DIR})
set(common --task coop-point --algo ${ALGO} --seed 3 --batch 8 --init-teams 16
    --episode-length 30 --archive grid:8x8 --threads 2 --checkpoint-every 5)
function(run_ok)
  execute_process(COMMAND ${MIQD_RUN} ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "miqd-run ${ARGV} failed (${rc}):\n${out}\n${err}")
  endif()
endfunction()
# The rows of a metrics.csv without its timing columns (from the first time_ column on),
# which vary from run to run.
function(strip_timings path outvar)
  file(STRINGS ${path} lines)
  list(GET lines 0 header)
  string(REPLACE "," ";" columns "${header}")
  list(FIND columns time_evaluation first)
  if(first EQUAL -1)
    message(FATAL_ERROR "${path} has no time_evaluation column: ${header}")
  endif()
  set(result "")
  foreach(line IN LISTS lines)
    string(REPLACE "," ";" fields "${line}")
    list(SUBLIST fields 0 ${first} kept)
    string(JOIN "," line ${kept})
    string(APPEND result "${line}\n")
  endforeach()
  set(${outvar} "${result}" PARENT_SCOPE)
endfunction()

run_ok(${common} --iterations ${TOTAL} --out ${WORK_DIR}/full)
run_ok(${common} --iterations ${SPLIT} --out ${WORK_DIR}/split)
run_ok(${common} --iterations ${TOTAL} --out ${WORK_DIR}/split --resume)
foreach(f config.json metrics.csv checkpoint.bin checkpoint.bin.prev archive.png curves.png
          archive/archive.json archive/fitnesses.npy archive/descriptors.npy archive/cells.npy
          archive/solutions.npy archive/centroids.npy)
  if(NOT EXISTS ${WORK_DIR}/split/${f})
    message(FATAL_ERROR "miqd-run did not write ${f}")
  endif()
endforeach()
strip_timings(${WORK_DIR}/full/metrics.csv full)
strip_timings(${WORK_DIR}/split/metrics.csv split)
if(NOT full STREQUAL split)
  message(FATAL_ERROR "resumed run differs from the uninterrupted one:\n${full}\n---\n${split}")
endif()

# Corrupt both checkpoints: resume must refuse and overwrite nothing.
foreach(f checkpoint.bin checkpoint.bin.prev)
  file(READ ${WORK_DIR}/split/${f} bytes HEX)
  string(SUBSTRING "${bytes}" 0 200 head)
  file(WRITE ${WORK_DIR}/split/${f} "${head}")
endforeach()
file(SHA256 ${WORK_DIR}/split/metrics.csv before)
execute_process(COMMAND ${MIQD_RUN} ${common} --iterations 100 --out ${WORK_DIR}/split --resume
                RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
if(rc EQUAL 0 OR NOT err MATCHES "checkpoint")
  message(FATAL_ERROR "resume from a corrupted checkpoint was not refused clearly (${rc}): ${err}")
endif()
file(SHA256 ${WORK_DIR}/split/metrics.csv after)
if(NOT before STREQUAL after)
  message(FATAL_ERROR "a refused resume modified metrics.csv")
endif()

execute_process(COMMAND ${MIQD_RUN} --archive grid:0x4 --task coop-point RESULT_VARIABLE rc
                ERROR_VARIABLE err OUTPUT_QUIET)
if(NOT rc EQUAL 2 OR NOT err MATCHES "--archive")
  message(FATAL_ERROR "a bad --archive was not refused with exit code 2 (${rc}): ${err}")
endif()
message(STATUS "miqd-run (${ALGO}): resume is exact, corrupted checkpoints are refused")
