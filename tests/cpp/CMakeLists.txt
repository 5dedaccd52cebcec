# C++ tests of napose: one doctest executable from every source in this folder, run by ctest.
find_package(doctest REQUIRED)

file(GLOB NAPOSE_CPP_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_executable(napose_cpp_tests ${NAPOSE_CPP_TEST_SOURCES})
target_link_libraries(napose_cpp_tests PRIVATE napose::napose doctest::doctest)
# test_no_heap.cpp forbids Eigen's heap allocations around the solvers; Eigen checks that with an
# eigen_assert, so the tests keep assertions on in every build type.
target_compile_definitions(napose_cpp_tests PRIVATE EIGEN_RUNTIME_NO_MALLOC)
if(MSVC)
  target_compile_options(napose_cpp_tests PRIVATE /UNDEBUG /W4)
else()
  target_compile_options(napose_cpp_tests PRIVATE -UNDEBUG -Wall -Wextra)
endif()

add_test(NAME napose_cpp_tests COMMAND napose_cpp_tests)
