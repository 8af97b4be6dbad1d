#!/usr/bin/env bash
# The main job: set up everything, then reproduce the paper's study (figure 1 and report).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/bootstrap.sh
VENV="${NLHINF_VENV:-.venv}"
"$VENV/bin/nlhinf" reproduce --out "${1:-results/paper}"
