# C++ benchmarks of napose (not tests: run them by hand, see docs/performance.md).
add_executable(napose_bench_kernels bench_kernels.cpp)
# scene.hpp: the random scenes of the C++ tests.
target_include_directories(napose_bench_kernels PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../../tests/cpp")
target_link_libraries(napose_bench_kernels PRIVATE napose::napose)
