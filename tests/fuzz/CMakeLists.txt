# The harnesses of the C++ entry points, one per fuzz_*.cpp (docs/reliability.md).
file(GLOB NAPOSE_FUZZ_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp")

# NAPOSE_BUILD_TESTS: ctest replays the inputs saved in regressions/<harness>/ (the findings of
# earlier runs): replay.cpp, compiled into the doctest executable napose_cpp_tests
# (tests/cpp/CMakeLists.txt), has a test case <harness>_regressions for every harness, run on its
# own by the ctest test of that name for every harness that has saved inputs.
if(NAPOSE_BUILD_TESTS)
  file(READ "${CMAKE_CURRENT_SOURCE_DIR}/replay.cpp" napose_replay_source)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS replay.cpp)
  foreach(source ${NAPOSE_FUZZ_SOURCES})
    get_filename_component(name "${source}" NAME_WE)
    string(FIND "${napose_replay_source}" "TEST_CASE(\"${name}_regressions\")" napose_replay_case)
    if(napose_replay_case EQUAL -1)
      message(FATAL_ERROR "tests/fuzz/replay.cpp has no test case ${name}_regressions")
    endif()
    file(GLOB inputs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}/*")
    if(inputs)
      add_test(NAME ${name}_regressions COMMAND napose_cpp_tests --test-case=${name}_regressions)
    endif()
  endforeach()
endif()

# NAPOSE_BUILD_FUZZERS (scripts/fuzz_cpp.sh): libFuzzer executables built with Clang's
# -fsanitize=fuzzer,address,undefined, any sanitizer report fatal.
if(NAPOSE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "NAPOSE_BUILD_FUZZERS=ON needs Clang (libFuzzer), got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  foreach(source ${NAPOSE_FUZZ_SOURCES})
    get_filename_component(name "${source}" NAME_WE)
    add_executable(${name} "${source}")
    target_link_libraries(${name} PRIVATE napose::napose)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
                                           -fno-omit-frame-pointer -UNDEBUG -Wall -Wextra)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()
