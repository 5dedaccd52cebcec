# C++ tests of napose: one doctest executable from every source in this folder and the replays of
# the fuzzers' saved findings (../fuzz/replay.cpp), run by ctest.
find_package(doctest REQUIRED)

file(GLOB NAPOSE_CPP_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp")
list(APPEND NAPOSE_CPP_TEST_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/../fuzz/replay.cpp")
add_executable(napose_cpp_tests main.cpp ${NAPOSE_CPP_TEST_SOURCES})
target_link_libraries(napose_cpp_tests PRIVATE napose::napose doctest::doctest)
napose_share_eigen_instances(napose_cpp_tests)
# test_no_heap.cpp forbids Eigen's heap allocations around the solvers; Eigen checks that with an
# eigen_assert, so the tests keep assertions on in every build type.
target_compile_definitions(napose_cpp_tests PRIVATE EIGEN_RUNTIME_NO_MALLOC
  NAPOSE_FUZZ_REGRESSIONS="${PROJECT_SOURCE_DIR}/tests/fuzz/regressions")
if(MSVC)
  target_compile_options(napose_cpp_tests PRIVATE /UNDEBUG /W4)
else()
  target_compile_options(napose_cpp_tests PRIVATE -UNDEBUG -Wall -Wextra)
endif()
# Build time: every unit that includes the solvers' headers spends minutes instantiating Eigen's
# templates, whatever it calls, so the sources are compiled as two unity units (one per core of a
# small machine; each file's names are in its own namespace napose_test::<file>), main.cpp
# (doctest's runner) and the shared Eigen instances on their own.
list(LENGTH NAPOSE_CPP_TEST_SOURCES napose_cpp_test_count)
math(EXPR napose_cpp_test_batch "(${napose_cpp_test_count} + 1) / 2")
set_target_properties(napose_cpp_tests PROPERTIES UNITY_BUILD ON
                                                  UNITY_BUILD_BATCH_SIZE ${napose_cpp_test_batch})
set_source_files_properties(main.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

# The replays (suite "fuzz regressions") have their own ctest tests (tests/fuzz/CMakeLists.txt).
add_test(NAME napose_cpp_tests COMMAND napose_cpp_tests "--test-suite-exclude=fuzz regressions")
