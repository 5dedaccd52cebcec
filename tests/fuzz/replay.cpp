// The replays of the fuzzers' saved findings, part of the doctest executable napose_cpp_tests
// (NAPOSE_BUILD_TESTS, any compiler): every harness of this folder is compiled in here with its
// LLVMFuzzerTestOneInput renamed, and the test case <harness>_regressions runs it once on each file
// of regressions/<harness>/ (ctest runs each such case on its own, tests/fuzz/CMakeLists.txt). A
// violated property aborts (NAPOSE_FUZZ_CHECK, fuzz_input.hpp); a file that cannot be read fails.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#define LLVMFuzzerTestOneInput replay_fuzz_camera
#include "fuzz_camera.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput replay_fuzz_estimate
#include "fuzz_estimate.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput replay_fuzz_ml_refine
#include "fuzz_ml_refine.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput replay_fuzz_solve
#include "fuzz_solve.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput replay_fuzz_solve_bearings
#include "fuzz_solve_bearings.cpp"
#undef LLVMFuzzerTestOneInput

namespace napose_test::fuzz_replay {

using Harness = int (*)(const std::uint8_t* data, std::size_t size);

// Runs the harness on every file of regressions/<harness>/, in name order (none: nothing to do).
void replay(const char* harness, Harness test_one_input) {
  const std::filesystem::path regressions(NAPOSE_FUZZ_REGRESSIONS);
  REQUIRE_MESSAGE(std::filesystem::is_directory(regressions), "no folder ", regressions.string());
  std::vector<std::filesystem::path> inputs;
  if (std::filesystem::is_directory(regressions / harness)) {
    for (const auto& entry : std::filesystem::directory_iterator(regressions / harness)) {
      inputs.push_back(entry.path());
    }
  }
  std::sort(inputs.begin(), inputs.end());
  for (const std::filesystem::path& input : inputs) {
    std::ifstream file(input, std::ios::binary);
    REQUIRE_MESSAGE(file, "replay: cannot read ", input.string());
    const std::vector<char> bytes((std::istreambuf_iterator<char>(file)),
                                  std::istreambuf_iterator<char>());
    // Printed first: a violated property aborts the process with this input the last one named.
    std::printf("replay: %s\n", input.string().c_str());
    std::fflush(stdout);
    test_one_input(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
}

TEST_SUITE("fuzz regressions") {
  TEST_CASE("fuzz_camera_regressions") { replay("fuzz_camera", fuzz_camera::replay_fuzz_camera); }
  TEST_CASE("fuzz_estimate_regressions") {
    replay("fuzz_estimate", fuzz_estimate::replay_fuzz_estimate);
  }
  TEST_CASE("fuzz_ml_refine_regressions") {
    replay("fuzz_ml_refine", fuzz_ml_refine::replay_fuzz_ml_refine);
  }
  TEST_CASE("fuzz_solve_regressions") { replay("fuzz_solve", fuzz_solve::replay_fuzz_solve); }
  TEST_CASE("fuzz_solve_bearings_regressions") {
    replay("fuzz_solve_bearings", fuzz_solve_bearings::replay_fuzz_solve_bearings);
  }
}

}  // namespace napose_test::fuzz_replay
