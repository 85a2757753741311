#!/usr/bin/env bash
# The whole test suite, from a fresh Debian machine:
#   1. installs what is missing (scripts/install-deps.sh);
#   2. builds everything (library tests, examples, benchmarks) in Release with -Werror and
#      runs the tests with CTest;
#   3. builds the Doxygen documentation of include/ (warnings are errors);
#   4. builds the unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer and
#      runs them, skipping the test suite named "slow".
# Build trees: build/release and build/asan (override the root with MIQD_BUILD_ROOT).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
root=${MIQD_BUILD_ROOT:-$here/build}
jobs=${MIQD_JOBS:-$(nproc)}

"$here/scripts/install-deps.sh"

echo "== release build and tests"
cmake -S "$here" -B "$root/release" -DCMAKE_BUILD_TYPE=Release \
  -DMIQD_BUILD_TESTS=ON -DMIQD_BUILD_EXAMPLES=ON -DMIQD_BUILD_BENCHMARKS=ON -DMIQD_BUILD_DOCS=ON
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

echo "== all tests passed"
