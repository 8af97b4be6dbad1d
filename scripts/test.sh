#!/usr/bin/env bash
# The whole test suite: set up everything, then lint and type checks, the C++ tests (ctest, also
# under AddressSanitizer + UndefinedBehaviorSanitizer) and the pytest suites.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/bootstrap.sh test,urdf  # urdf: Pinocchio and nlhinf._urdf, so the URDF path is tested too
VENV="${NLHINF_VENV:-.venv}"
export PATH="$PWD/$VENV/bin:$PATH"  # cmake, ninja, ruff and mypy come with the test extras

echo "== lint and format (ruff), types (mypy)"
ruff check python tests bench
ruff format --check python tests bench
mypy

echo "== C++ tests (plain CMake build, no Python; benchmarks and examples are built too)"
cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release -DNLHINF_PINOCCHIO=ON >/dev/null
cmake --build build/cpp
(cd build/cpp && ctest --output-on-failure)

echo "== C++ tests under AddressSanitizer + UndefinedBehaviorSanitizer"
cmake -S . -B build/cpp-sanitize -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DNLHINF_SANITIZE=ON -DNLHINF_BENCH=OFF >/dev/null
cmake --build build/cpp-sanitize
(cd build/cpp-sanitize && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure)

echo "== Python tests"
# Run from tests/ against the installed package, not the source tree.
# NLHINF_REQUIRE_URDF=1: the URDF tests fail instead of skipping if nlhinf._urdf is missing.
NLHINF_REQUIRE_URDF=1 "$VENV/bin/python" -m pytest -q -p no:cacheprovider tests
