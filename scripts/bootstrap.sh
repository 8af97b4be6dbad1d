#!/usr/bin/env bash
# Set-up shared by the README's two commands: Debian's Eigen 3.4, then a virtual environment
# (.venv, or $NLHINF_VENV) with nlhinf and its test dependencies built from this checkout.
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
echo "== building and installing nlhinf into $VENV"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check ".[test]"
