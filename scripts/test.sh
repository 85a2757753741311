#!/usr/bin/env bash
# The whole test suite, from a fresh Debian machine:
#   1. installs what is missing (scripts/install-deps.sh);
#   2. builds everything (library tests, examples, benchmarks, the MPI evaluator, the Python
#      package) in Release with -Werror and runs the tests with CTest (the MPI ones under
#      mpirun on 1-3 processes, the Python package's with pytest);
#   3. builds the Doxygen documentation of include/ (warnings are errors);
#   4. builds the unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer and
#      runs them, skipping the test suite named "slow";
#   5. builds the multi-threaded tests under ThreadSanitizer and runs their threaded cases;
#   6. builds the libFuzzer targets (tests/fuzz, clang) and runs each on its seed corpus for
#      MIQD_FUZZ_SECONDS (default 15) seconds.
# Build trees: build/release, build/asan, build/tsan and build/fuzz (override the root with
# MIQD_BUILD_ROOT).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
root=${MIQD_BUILD_ROOT:-$here/build}
jobs=${MIQD_JOBS:-$(nproc)}

"$here/scripts/install-deps.sh"

echo "== release build and tests"
cmake -S "$here" -B "$root/release" -DCMAKE_BUILD_TYPE=Release \
  -DMIQD_BUILD_TESTS=ON -DMIQD_BUILD_EXAMPLES=ON -DMIQD_BUILD_BENCHMARKS=ON -DMIQD_BUILD_DOCS=ON \
  -DMIQD_WITH_MPI=ON -DMIQD_BUILD_PYTHON=ON
cmake --build "$root/release" -j "$jobs"
ctest --test-dir "$root/release" --output-on-failure -j "$jobs"

echo "== documentation (Doxygen, warnings are errors)"
cmake --build "$root/release" --target docs

echo "== unit tests under AddressSanitizer + UndefinedBehaviorSanitizer"
cmake -S "$here" -B "$root/asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMIQD_SANITIZE=ON \
  -DMIQD_BUILD_TESTS=ON -DMIQD_BUILD_EXAMPLES=OFF -DMIQD_BUILD_BENCHMARKS=OFF \
  -DMIQD_BUILD_DOCS=OFF -DMIQD_TEST_ARGS=-tse=slow
cmake --build "$root/asan" -j "$jobs"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir "$root/asan" --output-on-failure -j "$jobs" -E consumer_install

echo "== multi-threaded tests under ThreadSanitizer"
cmake -S "$here" -B "$root/tsan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMIQD_SANITIZE_THREAD=ON \
  -DMIQD_BUILD_TESTS=ON -DMIQD_BUILD_EXAMPLES=OFF -DMIQD_BUILD_BENCHMARKS=OFF -DMIQD_BUILD_DOCS=OFF
cmake --build "$root/tsan" -j "$jobs" --target test_threads
# The pool and evaluator tests, the PG operator's, and every algorithm alias on 1 and 2
# threads (each "thread count" case also resumes from a checkpoint).
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" "$root/tsan/tests/test_threads" \
  -tc="ThreadPool*,Evaluator*,PolicyGradient*,*thread count*,MapElitesMA: the same seed gives the same archive for 1 and 2 threads"

echo "== fuzzing the file readers (libFuzzer + ASan + UBSan, clang)"
fuzz_seconds=${MIQD_FUZZ_SECONDS:-15}
fuzz_targets=(checkpoint archive network config)
cmake -S "$here" -B "$root/fuzz" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMIQD_FUZZ=ON -DMIQD_BUILD_TESTS=OFF -DMIQD_BUILD_EXAMPLES=OFF -DMIQD_BUILD_BENCHMARKS=OFF \
  -DMIQD_BUILD_DOCS=OFF -DMIQD_WITH_MUJOCO=OFF
cmake --build "$root/fuzz" -j "$jobs" --target "${fuzz_targets[@]/#/fuzz_}"
for t in "${fuzz_targets[@]}"; do
  # New inputs go to the scratch folder (the first one), never into the committed corpus.
  work="$root/fuzz/scratch/$t"
  rm -rf "$work" && mkdir -p "$work/new"
  if ! ASAN_OPTIONS=detect_leaks=1 "$root/fuzz/tests/fuzz/fuzz_$t" -max_total_time="$fuzz_seconds" \
       -timeout=5 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$work/" \
       "$work/new" "$here/tests/fuzz/corpus/$t" >"$work/log" 2>&1; then
    tail -n 60 "$work/log"
    echo "fuzz_$t failed; the input is in $work/ (add it to tests/fuzz/corpus/$t once fixed)"
    exit 1
  fi
  echo "fuzz_$t: $(grep -E '^stat::number_of_executed_units' "$work/log" | awk '{print $2}') inputs in ${fuzz_seconds}s, no failure"
done

echo "== all tests passed"
