#!/usr/bin/env bash
# Builds the examples and runs the main one on a small default budget.
# Extra arguments are passed to the example.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
root=${MIQD_BUILD_ROOT:-$here/build}
"$here/scripts/install-deps.sh"
cmake -S "$here" -B "$root/release" -DCMAKE_BUILD_TYPE=Release -DMIQD_BUILD_EXAMPLES=ON >/dev/null
cmake --build "$root/release" -j "${MIQD_JOBS:-$(nproc)}" --target fit-sine
exec "$root/release/examples/fit-sine" "$@"
