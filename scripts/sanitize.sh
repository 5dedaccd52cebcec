#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer runs of napose (docs/reliability.md).
#
# Usage: bash scripts/sanitize.sh [cpp|python|all]      (default: all)
#   cpp:    the C++ doctest tests built with -fsanitize=address,undefined in build/sanitize-cpp and
#           run by ctest; any report stops the test with a failure (halt_on_error, no recovery).
#   python: the extension napose._core built with the same flags into build/sanitize-python (the
#           regular .venv install is left alone), then the Python tests run against it with
#           libasan preloaded into the (uninstrumented) Python interpreter.
# Needs what scripts/test.sh needs (it runs scripts/bootstrap.sh test first). Exits non-zero on any
# sanitizer report or test failure.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

part="${1:-all}"
case "$part" in
  cpp | python | all) ;;
  *)
    echo "sanitize.sh: unknown part '$part' (expected cpp, python or all)" >&2
    exit 2
    ;;
esac

if [ "${NAPOSE_SKIP_BOOTSTRAP:-0}" != 1 ]; then
  bash scripts/bootstrap.sh test
fi

sanitize_flags="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
# UBSan's report lines name the check and the source line; print_stacktrace adds the calls.
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"

if [ "$part" = cpp ] || [ "$part" = all ]; then
  .venv/bin/cmake -S . -B build/sanitize-cpp -G Ninja \
    -DCMAKE_MAKE_PROGRAM="$PWD/.venv/bin/ninja" \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DCMAKE_CXX_FLAGS="$sanitize_flags" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DNAPOSE_BUILD_TESTS=ON \
    -DPython_EXECUTABLE="$PWD/.venv/bin/python"
  .venv/bin/cmake --build build/sanitize-cpp --parallel 2
  ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1" \
    .venv/bin/ctest --test-dir build/sanitize-cpp --output-on-failure --no-tests=error
fi

if [ "$part" = python ] || [ "$part" = all ]; then
  # The extension is built by pip (scikit-build-core) into its own target folder, which goes first
  # on PYTHONPATH: the tests import this napose, not the one in .venv.
  site=build/sanitize-python/site
  rm -rf "$site"
  libasan="$(${CXX:-c++} -print-file-name=libasan.so)"
  libstdcxx="$(${CXX:-c++} -print-file-name=libstdc++.so)"
  for lib in "$libasan" "$libstdcxx"; do
    if [ ! -f "$lib" ]; then
      echo "sanitize.sh: $lib not found (${CXX:-c++} -print-file-name)" >&2
      exit 1
    fi
  done
  # libstdc++ is preloaded after the runtime, or ASan cannot find the __cxa_throw it intercepts
  # (python itself does not link libstdc++) and aborts at the first C++ exception.
  preload="$libasan:$libstdcxx"
  # The build imports the instrumented module to generate its stubs: the runtime goes first there
  # too. The interpreter itself is not instrumented: its allocations at exit are no leaks of
  # napose's, so leak detection is off in this part (the C++ run above keeps it on).
  export ASAN_OPTIONS="halt_on_error=1:detect_leaks=0"
  LD_PRELOAD="$preload" .venv/bin/python -m pip install --quiet --no-build-isolation --no-deps --target "$site" \
    -C build-dir=build/sanitize-python/build \
    -C cmake.build-type=RelWithDebInfo \
    -C "cmake.define.CMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g" \
    -C "cmake.define.CMAKE_CXX_FLAGS=$sanitize_flags" \
    -C "cmake.define.CMAKE_SHARED_LINKER_FLAGS=-fsanitize=address,undefined" \
    -C "cmake.define.CMAKE_MODULE_LINKER_FLAGS=-fsanitize=address,undefined" \
    .
  LD_PRELOAD="$preload" PYTHONPATH="$site" \
    .venv/bin/python -m pytest tests/python -q -p no:cacheprovider
fi
