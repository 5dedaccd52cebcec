#!/usr/bin/env bash
# libFuzzer runs of the C++ entry points (tests/fuzz, docs/reliability.md): each harness built with
# Clang's -fsanitize=fuzzer,address,undefined (CMake option NAPOSE_BUILD_FUZZERS) in build/fuzz-cpp,
# then run for the given time (or number of inputs) on its corpus, which is kept between runs in
# build/fuzz-cpp/corpus/<target>. A crash, a sanitizer report, a violated property (the harness
# aborts), a hang (an input slower than 10 s) or a leak stops that fuzzer with the input saved in
# build/fuzz-cpp/artifacts/<target>/.
#
# Usage: bash scripts/fuzz_cpp.sh [SECONDS_PER_TARGET] [TARGET ...]
#   SECONDS_PER_TARGET: default 60. RUNS=N instead runs N inputs per target (no time limit).
#   TARGET: fuzz_solve fuzz_solve_bearings fuzz_camera fuzz_estimate fuzz_ml_refine (default: all).
# Installs Debian's clang and libclang-rt-dev (libFuzzer's runtime) when no Clang with libFuzzer is
# found, and makes .venv with scripts/bootstrap.sh when it is missing (CMake, Ninja and Eigen come
# from there). Prints one line per target and exits non-zero if any fuzzer found something.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

seconds="${1:-60}"
shift || true
targets=("$@")
if [ "${#targets[@]}" -eq 0 ]; then
  targets=(fuzz_solve fuzz_solve_bearings fuzz_camera fuzz_estimate fuzz_ml_refine)
fi

# A Clang that links libFuzzer: clang++, or Debian's versioned clang++-N.
find_clang() {
  local probe candidate
  probe="$(mktemp -d)"
  printf 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }\n' \
    > "$probe/probe.cpp"
  for candidate in clang++ $(compgen -c clang++- | sort -t- -k2 -rn | uniq); do
    if command -v "$candidate" > /dev/null &&
       "$candidate" -fsanitize=fuzzer "$probe/probe.cpp" -o "$probe/probe" 2> /dev/null; then
      command -v "$candidate"
      rm -rf "$probe"
      return 0
    fi
  done
  rm -rf "$probe"
  return 1
}

if ! cxx="$(find_clang)"; then
  echo "fuzz_cpp: installing Debian's clang and libclang-rt-dev (libFuzzer)"
  bash scripts/apt_install.sh clang libclang-rt-dev
  cxx="$(find_clang)"
fi
echo "fuzz_cpp: $("$cxx" --version | head -1)"

if [ ! -x .venv/bin/python ]; then
  bash scripts/bootstrap.sh
fi

build=build/fuzz-cpp
mkdir -p "$build"
.venv/bin/cmake -S . -B "$build" -G Ninja \
  -DCMAKE_MAKE_PROGRAM="$PWD/.venv/bin/ninja" \
  -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
  -DNAPOSE_BUILD_FUZZERS=ON \
  -DPython_EXECUTABLE="$PWD/.venv/bin/python" > "$build/configure.log"
.venv/bin/cmake --build "$build" --parallel "${JOBS:-2}" --target "${targets[@]}"

export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
if [ -n "${RUNS:-}" ]; then
  limit=(-runs="$RUNS")
else
  limit=(-max_total_time="$seconds")
fi

status=0
for target in "${targets[@]}"; do
  corpus="$build/corpus/$target"
  artifacts="$build/artifacts/$target/"
  log="$build/$target.log"
  mkdir -p "$corpus" "$artifacts"
  start=$(date +%s)
  outcome=clean
  # Inputs up to 1 kB from the start (-len_control=0): a scene of 24 points reads about 500 bytes.
  "$build/tests/fuzz/$target" "${limit[@]}" -max_len=1024 -len_control=0 -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$artifacts" "$corpus" > "$log" 2>&1 || outcome="FOUND (exit $?)"
  runs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  echo "fuzz_cpp: $target: ${runs:-?} inputs in $(($(date +%s) - start)) s, corpus $(find "$corpus" -type f | wc -l) inputs: $outcome"
  if [ "$outcome" != clean ]; then
    status=1
    tail -n 40 "$log"
    ls "$artifacts"
  fi
done
exit "$status"
