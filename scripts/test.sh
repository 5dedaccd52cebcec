#!/usr/bin/env bash
# Install everything needed and run every test: the C++ doctest tests and the replays of the C++
# fuzzers' saved findings (CMake + ctest), the C++ example built against the installed CMake
# package, and the Python tests (pytest). Exits non-zero if anything fails. Prints the wall time of
# each stage and the total at the end.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

timings=()
stage_start=$SECONDS
# Ends the current stage: records its name and wall time, and starts the next one.
stage_done() {
  timings+=("$(printf '%-44s %5d s' "$1" $((SECONDS - stage_start)))")
  stage_start=$SECONDS
}
report() {
  local line
  echo "test.sh: wall time per stage"
  for line in "${timings[@]}"; do
    echo "  $line"
  done
  printf '  %-44s %5d s\n' "total" "$SECONDS"
}
trap report EXIT

bash scripts/bootstrap.sh test
stage_done "bootstrap (venv, package build)"

if [ ! -f tests/cpp/CMakeLists.txt ]; then
  echo "test.sh: tests/cpp/CMakeLists.txt is missing: the C++ tests cannot be built" >&2
  exit 1
fi
if [ ! -d tests/python ]; then
  echo "test.sh: tests/python is missing" >&2
  exit 1
fi

# Eigen comes from the venv's cmeel-eigen: CMakeLists.txt asks this Python for its cmeel.prefix.
# The tests at -O1: they compile in a fraction of -O3's time and run in seconds (the extension keeps
# -O3; the example below is built as a user builds it, Release).
.venv/bin/cmake -S . -B build/cpp -G Ninja \
  -DCMAKE_MAKE_PROGRAM="$PWD/.venv/bin/ninja" \
  -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_FLAGS_RELEASE=-O1 \
  -DNAPOSE_BUILD_TESTS=ON \
  -DPython_EXECUTABLE="$PWD/.venv/bin/python"

# The C++ library on its own: `cmake --install` into a prefix inside build/ (headers only: nothing
# to build first), then examples/cpp built against that prefix alone with find_package(napose)
# (Eigen from the venv's cmeel-eigen). The example (one unit) is built in the background while the
# tests build, its output in build/example-cpp.log, shown if it fails.
install_prefix="$PWD/build/cpp-install"
rm -rf "$install_prefix"
.venv/bin/cmake --install build/cpp --prefix "$install_prefix"
eigen_prefix="$(.venv/bin/python -c 'import os, sysconfig; print(os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix"))')"
.venv/bin/cmake -S examples/cpp -B build/example-cpp -G Ninja \
  -DCMAKE_MAKE_PROGRAM="$PWD/.venv/bin/ninja" \
  -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$install_prefix;$eigen_prefix"
.venv/bin/cmake --build build/example-cpp > build/example-cpp.log 2>&1 &
example_build=$!
if ! .venv/bin/cmake --build build/cpp --parallel 2; then
  kill "$example_build" 2> /dev/null || true
  wait "$example_build" || true
  exit 1
fi
status=0
example_built=1
if ! wait "$example_build"; then
  cat build/example-cpp.log
  echo "test.sh: building examples/cpp failed" >&2
  status=1
  example_built=0
fi
stage_done "C++ build: tests and example (in parallel)"

.venv/bin/ctest --test-dir build/cpp --output-on-failure --no-tests=error --parallel 2 || status=1
stage_done "C++ tests: ctest"

if [ "$example_built" -eq 1 ]; then
  build/example-cpp/solve_pose || { echo "test.sh: examples/cpp/solve_pose failed" >&2; status=1; }
fi
stage_done "C++ example: run"

.venv/bin/python -m pytest tests/python -q || status=1
stage_done "pytest"

if [ "$status" -ne 0 ]; then
  echo "test.sh: FAILED" >&2
fi
exit "$status"
