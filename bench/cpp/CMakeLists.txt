# C++ benchmarks of napose (not tests: run them by hand, see docs/performance.md).
add_executable(napose_bench_kernels bench_kernels.cpp)
# scene.hpp: the random scenes of the C++ tests.
target_include_directories(napose_bench_kernels PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../../tests/cpp")
target_link_libraries(napose_bench_kernels PRIVATE napose::napose)

# Compares kAuto's results with another build's (see the comment at the top of compare_auto.cpp).
add_executable(napose_compare_auto compare_auto.cpp)
target_include_directories(napose_compare_auto PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../../tests/cpp")
target_link_libraries(napose_compare_auto PRIVATE napose::napose)

# napose::estimate() at high outlier ratios, pinhole and radial-tangential (bench_robust.cpp).
add_executable(napose_bench_robust bench_robust.cpp)
target_include_directories(napose_bench_robust PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../../tests/cpp")
target_link_libraries(napose_bench_robust PRIVATE napose::napose)

# The P4Pf minimal solver (unknown focal length) per call (bench_p4pf.cpp).
add_executable(napose_bench_p4pf bench_p4pf.cpp)
target_include_directories(napose_bench_p4pf PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../../tests/cpp")
target_link_libraries(napose_bench_p4pf PRIVATE napose::napose)
