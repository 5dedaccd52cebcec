#!/usr/bin/env bash
# Set up the development environment, idempotently: a virtual environment .venv in the repository
# (made if missing), napose built and installed into it with the given extras, and, for the test
# extra, Debian's doctest-dev for the C++ tests.
#
# Usage: bash scripts/bootstrap.sh [EXTRAS]      e.g. "test" or "cli,peers,plot" (default: none)
# Environment: PYTHON, the interpreter that makes the venv (default python3).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

extras="${1:-}"

if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv"
  "${PYTHON:-python3}" -m venv .venv
fi
venv_python=.venv/bin/python

"$venv_python" -m pip install --quiet --upgrade pip

# The build runs in .venv itself (no isolated build environment), so that build/{wheel_tag}
# stays valid and rebuilds are incremental. Its requirements are read from pyproject.toml, plus
# CMake and Ninja from PyPI (the machine's own are not relied on).
mapfile -t build_requires < <("$venv_python" -c '
import tomllib
with open("pyproject.toml", "rb") as f:
    print("\n".join(tomllib.load(f)["build-system"]["requires"]))
')
"$venv_python" -m pip install --quiet "${build_requires[@]}" "cmake>=3.26" ninja

target="."
if [ -n "$extras" ]; then
  target=".[$extras]"
fi
echo "bootstrap: building and installing napose ($target)"
"$venv_python" -m pip install --no-build-isolation "$target"

if [[ ",$extras," == *",test,"* ]]; then
  have_doctest=0
  if [ -f /usr/include/doctest/doctest.h ]; then
    for config in /usr/lib/cmake/doctest/doctestConfig.cmake \
                  /usr/share/doctest/cmake/doctestConfig.cmake \
                  /usr/lib/*/cmake/doctest/doctestConfig.cmake; do
      if [ -f "$config" ]; then
        have_doctest=1
      fi
    done
  fi
  if [ "$have_doctest" -eq 0 ]; then
    echo "bootstrap: installing Debian's doctest-dev"
    bash scripts/apt_install.sh doctest-dev
  fi
fi
