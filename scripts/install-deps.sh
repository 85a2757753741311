#!/usr/bin/env bash
# Installs the Debian packages miqd needs to build, test, document and benchmark.
# Idempotent: installs only what is missing, and says what it installed.
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  libeigen3-dev      # networks, archives (core dependency)
  libmujoco-dev      # MaMuJoCo tasks (miqd::mujoco)
  doctest-dev        # unit tests
  libbenchmark-dev   # microbenchmarks
  libtorch-dev       # bench_nn_kernels' libtorch columns (benchmarks only, never the library)
  libopenblas0-pthread # the BLAS libtorch calls there (Debian's reference BLAS otherwise)
  doxygen            # API documentation
  nlohmann-json3-dev # examples: config files
  libcli11-dev       # examples: miqd-run's command line
  libopenmpi-dev     # parallel::MpiEvaluator (miqd::mpi) and its tests
  openmpi-bin        # mpirun for those tests
  python3-numpy      # tests and docs: the archive files read by numpy
  python3-matplotlib # miqd-run's pictures (scripts/miqd_plot.py)
  python3-dev        # the Python package miqd (python/): the interpreter's headers
  pybind11-dev       # the Python package's bindings
  python3-pytest     # the Python package's tests (tests/python)
  python3-pandas     # Run.dataframe() and its test (optional for users)
  libegl-dev         # miqd::render: EGL's headers (the library is opened at run time)
  libosmesa6-dev     # miqd::render: OSMesa's headers and library (rendering without any device)
  libegl-mesa0       # miqd::render: Mesa's EGL, which renders in software where there is no GPU
  libgl1-mesa-dri    # miqd::render: Mesa's drivers (llvmpipe) behind it
  ffmpeg             # miqd-run evaluate --video: encoding; ffprobe in the video tests
  chromium           # scripts/miqd_report.py's browser test (headless)
  chromium-driver    # ... driven through WebDriver
  python3-selenium   # ... by Selenium
  clang              # fuzz targets (libFuzzer) and the ThreadSanitizer build
  libclang-rt-14-dev # clang's sanitizer and libFuzzer runtimes (-fsanitize=fuzzer,address)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: installed ${missing[*]}"
