#!/usr/bin/env bash
# The whole test suite: set up everything, then lint and type checks, the C++ tests (ctest, also
# under AddressSanitizer + UndefinedBehaviorSanitizer) and the pytest suites.
#
#   bash scripts/test.sh           everything (what .ci/run runs)
#   bash scripts/test.sh --quick   a developer's check in about two minutes after a first full run:
#                                  the incremental rebuild, lint, types, the C++ tests, the Python
#                                  suite without the tests marked slow, no sanitizer build. CI
#                                  never uses it: it is no substitute for the whole suite.
#
# Each C++ translation unit is compiled once per configuration: the extension, the C++ tests and
# the benchmarks share one CMake build (build/ext, made by pip through scripts/bootstrap.sh); the
# sanitizer build (build/cpp-sanitize) compiles only the core's C++ tests. ccache, when present,
# makes a second run cheap (CCACHE_BASEDIR: hits across clones of the repository).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
QUICK=0
case "${1:-}" in
  "") ;;
  --quick) QUICK=1 ;;
  *) echo "usage: bash scripts/test.sh [--quick]" >&2; exit 2 ;;
esac
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
SECONDS=0
section() { echo "== [${SECONDS} s] $*"; }

VENV="${NLHINF_VENV:-.venv}"
section "set-up (incremental after the first run: build/ext is kept)"
bash scripts/bootstrap.sh test,urdf  # urdf: Pinocchio and nlhinf._urdf, so the URDF path is tested too
export PATH="$PWD/$VENV/bin:$PATH"  # cmake, ninja, ruff and mypy come with the test extras

section "lint and format (ruff, clang-format), types (mypy)"
ruff check python tests bench
ruff format --check python tests bench
# C++: clang-format 14 (Debian's) with .clang-format; the generated reference values are not ours to format
git ls-files 'cpp/*.hpp' 'cpp/*.cpp' 'tests/cpp/*.hpp' 'tests/cpp/*.cpp' 'bench/*.hpp' 'bench/*.cpp' |
  grep -v '^tests/cpp/reference_values.hpp$' | xargs clang-format --dry-run --Werror
mypy
# the .pyi stubs of nlhinf._core and nlhinf._urdf are generated from the built modules: committed = generated
python scripts/stubs.py --check

section "C++ tests (in the extension's build, build/ext; benchmarks and examples are built there too)"
ctest --test-dir build/ext --output-on-failure -j 2

if [ "$QUICK" = 0 ]; then
  section "C++ tests of the core under AddressSanitizer + UndefinedBehaviorSanitizer"
  # -O1 -g1 as the sanitizers' documentation advises: quick to compile, line numbers in reports.
  # The URDF arm's test is not rebuilt here: one more Pinocchio translation unit (minutes) for a
  # thin adapter whose steps the Release build already checks for allocations.
  launcher=()
  if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
  cmake -S . -B build/cpp-sanitize -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" \
    -DNLHINF_SANITIZE=ON -DNLHINF_BENCH=OFF -DNLHINF_PINOCCHIO=OFF -DNLHINF_WARNINGS_AS_ERRORS=ON "${launcher[@]}" >/dev/null
  cmake --build build/cpp-sanitize
  (cd build/cpp-sanitize && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j 2)
fi

section "Python tests"
# Run from tests/ against the installed package, not the source tree; two processes (pytest-xdist),
# one test file per process at a time so that a file's module fixtures are computed once.
# NLHINF_REQUIRE_URDF=1: the URDF tests fail instead of skipping if nlhinf._urdf is missing.
marks=()
if [ "$QUICK" = 1 ]; then marks=(-m "not slow"); fi
NLHINF_REQUIRE_URDF=1 "$VENV/bin/python" -m pytest -q -p no:cacheprovider -n 2 --dist loadfile "${marks[@]}" tests
section "done"
