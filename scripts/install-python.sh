#!/usr/bin/env bash
# Builds the Python package miqd (python/) in build/release and installs it where Debian's
# python3 finds it (/usr/local/lib/python3.X/dist-packages/miqd), so that `import miqd`
# works from any folder with no PYTHONPATH. Installs the Debian packages it needs first.
#   scripts/install-python.sh            # then: python3 -c "import miqd; print(miqd.__version__)"
# MIQD_PYTHON_PREFIX overrides the prefix (e.g. $HOME/.local: lib/python3.X/dist-packages
# under it, which Python finds for that user).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${MIQD_BUILD_ROOT:-$here/build}/release
prefix=${MIQD_PYTHON_PREFIX:-/usr/local}

"$here/scripts/install-deps.sh"
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release -DMIQD_BUILD_EXAMPLES=ON -DMIQD_BUILD_PYTHON=ON >/dev/null
cmake --build "$build" -j "${MIQD_JOBS:-$(nproc)}" --target _miqd miqd-run
SUDO=""
if [ ! -w "$prefix" ] && [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO cmake --install "$build" --component python --prefix "$prefix"
echo "install-python: miqd installed under $prefix; try: /usr/bin/python3 -c 'import miqd; print(miqd.__version__)'"
