#!/usr/bin/env bash
# Mutation testing (issue #14; tests/MUTATION.md): the C++ mutants (C++ tests, then the Python
# suite for the ones the C++ tests miss), mutmut on the Python modules, then the report.
# Hours on 2 cores: run by hand, never in CI. Arguments go to every step, e.g. nothing, or
#   scripts/mutation.sh cpp --only rk4.1     (one step only, with its own options)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
PY="${NLHINF_MUTATION_PYTHON:-$PWD/${NLHINF_VENV:-.venv}/bin/python}"
"$PY" -c "import mutmut, pytest, hypothesis" 2>/dev/null || {
  echo "the venv $PY needs the test extras and mutmut (pip install -e '.[test]' mutmut, or see the notes)" >&2; exit 2; }
export NLHINF_MUTATION_PYTHON="$PY"
if [ $# -gt 0 ]; then
  exec "$PY" scripts/mutation.py "$@"
fi
"$PY" scripts/mutation.py cpp
"$PY" scripts/mutation.py python
"$PY" scripts/mutation.py report
