#!/usr/bin/env bash
# The whole test suite: set up everything, then the C++ tests (ctest) and the pytest suites.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/bootstrap.sh test
VENV="${NLHINF_VENV:-.venv}"

echo "== C++ tests (plain CMake build, no Python)"
export PATH="$PWD/$VENV/bin:$PATH"  # cmake and ninja come with the test extras
cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/cpp
(cd build/cpp && ctest --output-on-failure)

echo "== C++ tests under AddressSanitizer + UndefinedBehaviorSanitizer"
cmake -S . -B build/cpp-sanitize -G Ninja -DCMAKE_BUILD_TYPE=Debug -DNLHINF_SANITIZE=ON -DNLHINF_BENCH=OFF >/dev/null
cmake --build build/cpp-sanitize
(cd build/cpp-sanitize && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure)

echo "== Python tests"
# Run from tests/ against the installed package, not the source tree.
"$VENV/bin/python" -m pytest -q -p no:cacheprovider tests
