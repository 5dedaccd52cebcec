// main() of a fuzz harness built without libFuzzer (tests/fuzz/CMakeLists.txt, NAPOSE_BUILD_TESTS):
// runs LLVMFuzzerTestOneInput once on each file named on the command line, the saved inputs of
// tests/fuzz/regressions/<harness>/, so that ctest replays them with any compiler. A violated
// property aborts (NAPOSE_FUZZ_CHECK, fuzz_input.hpp); a file that cannot be read fails the run.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    std::ifstream file(argv[i], std::ios::binary);
    if (!file) {
      std::fprintf(stderr, "replay: cannot read %s\n", argv[i]);
      return 1;
    }
    const std::vector<char> bytes((std::istreambuf_iterator<char>(file)),
                                  std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    std::printf("replay: %s: every property holds\n", argv[i]);
  }
  return argc > 1 ? 0 : 1;
}
