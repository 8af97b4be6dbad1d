#!/usr/bin/env bash
# Set-up shared by the README's two commands: Debian's packages, then a virtual environment
# (.venv, or $NLHINF_VENV) with nlhinf built from this checkout. Argument: the pip extras to add,
# comma-separated ("test" for the test suite, which also brings the C++ test and benchmark
# frameworks; "urdf" for the URDF part with Pinocchio; none for the study, which needs Eigen
# only). "urdf" first installs Pinocchio from PyPI (pin, with the urdfdom headers) into the
# environment and builds nlhinf against it (no build isolation, so the build sees it) with the
# module nlhinf._urdf. "test" also builds the C++ tests and benchmarks in the same CMake build as
# the extension (build/ext: each translation unit compiled once), through ccache when present.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

debs=(libeigen3-dev)  # Eigen 3.4, the core's one C++ dependency
if [[ ",${1:-}," == *",test,"* ]]; then debs+=(libgtest-dev libbenchmark-dev ccache clang-format); fi
missing=()
for deb in "${debs[@]}"; do
  dpkg-query -W -f='${Status}' "$deb" 2>/dev/null | grep -q "install ok installed" || missing+=("$deb")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "== installing Debian's ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

VENV="${NLHINF_VENV:-.venv}"
if [ ! -x "$VENV/bin/python" ]; then
  echo "== creating the virtual environment $VENV"
  python3 -m venv "$VENV"
fi
TARGET="."
if [ -n "${1:-}" ]; then TARGET=".[$1]"; fi
PIP=("$VENV/bin/python" -m pip install -q --disable-pip-version-check)
BUILD=()
if [[ ",${1:-}," == *",urdf,"* ]]; then
  echo "== installing Pinocchio (pin, urdfdom headers) and the build tools into $VENV"
  "${PIP[@]}" pin "cmeel-urdfdom[build]" example-robot-data "scikit-build-core>=0.10" "pybind11>=2.12" cmake ninja
  BUILD=(--no-build-isolation --config-settings=cmake.define.NLHINF_PINOCCHIO=ON)
fi
if [[ ",${1:-}," == *",test,"* ]]; then
  # One build for the extension, the C++ tests and the benchmarks: scripts/test.sh runs ctest in it.
  BUILD+=(--config-settings=build-dir=build/ext --config-settings=cmake.define.NLHINF_TESTS=ON
          --config-settings=cmake.define.NLHINF_BENCH=ON --config-settings=cmake.define.NLHINF_WARNINGS_AS_ERRORS=ON
          --config-settings=cmake.define.NLHINF_BENCH_URDF=OFF)  # its Pinocchio TU: ~2 CPU-min for a benchmark
  if command -v ccache >/dev/null 2>&1; then
    BUILD+=(--config-settings=cmake.define.CMAKE_CXX_COMPILER_LAUNCHER=ccache)
  fi
fi
echo "== building and installing nlhinf$([ -n "${1:-}" ] && echo " with [$1]") into $VENV"
"${PIP[@]}" "${BUILD[@]}" "$TARGET"
