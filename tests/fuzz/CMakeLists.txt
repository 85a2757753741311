# libFuzzer targets for the readers of untrusted files (MIQD_FUZZ=ON; needs clang). Each
# fuzz_<target> is run on its seed corpus corpus/<target>/ by scripts/test.sh; see
# docs/pages/reliability.md for longer runs.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "MIQD_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
find_package(nlohmann_json 3 REQUIRED)

set(miqd_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
foreach(target checkpoint archive network config)
  add_executable(fuzz_${target} ${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE miqd::miqd miqd_dev_flags)
  target_compile_options(fuzz_${target} PRIVATE ${miqd_fuzz_flags})
  target_link_options(fuzz_${target} PRIVATE ${miqd_fuzz_flags})
endforeach()
# The config target parses as miqd-run does: with JSON support and the run/ headers.
target_link_libraries(fuzz_config PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(fuzz_config PRIVATE MIQD_EXAMPLES_HAVE_JSON=1)
target_include_directories(fuzz_config PRIVATE ${PROJECT_SOURCE_DIR}/examples)

# Regenerates the seed corpus from the library's writers (not run by the tests).
add_executable(fuzz_make_corpus make_corpus.cpp)
target_link_libraries(fuzz_make_corpus PRIVATE miqd::miqd miqd_dev_flags)
