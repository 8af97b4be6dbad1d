#!/usr/bin/env bash
# Set-up shared by the README's two commands: Debian's Eigen 3.4, then a virtual environment
# (.venv, or $NLHINF_VENV) with nlhinf built from this checkout. Argument: the pip extras to add
# ("test" for the test suite; none for the study).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

if ! dpkg-query -W -f='${Status}' libeigen3-dev 2>/dev/null | grep -q "install ok installed"; then
  echo "== installing Debian's libeigen3-dev (Eigen 3.4)"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libeigen3-dev >/dev/null
fi

VENV="${NLHINF_VENV:-.venv}"
if [ ! -x "$VENV/bin/python" ]; then
  echo "== creating the virtual environment $VENV"
  python3 -m venv "$VENV"
fi
TARGET="."
if [ -n "${1:-}" ]; then TARGET=".[$1]"; fi
echo "== building and installing nlhinf$([ -n "${1:-}" ] && echo " with [$1]") into $VENV"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check "$TARGET"
