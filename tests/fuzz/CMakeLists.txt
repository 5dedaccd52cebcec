# The harnesses of the C++ entry points, one per fuzz_*.cpp (docs/reliability.md).
file(GLOB NAPOSE_FUZZ_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp")

# NAPOSE_BUILD_TESTS: ctest replays the inputs saved in regressions/<harness>/ (the findings of
# earlier runs), each harness linked with replay_main.cpp instead of libFuzzer (any compiler).
if(NAPOSE_BUILD_TESTS)
  foreach(source ${NAPOSE_FUZZ_SOURCES})
    get_filename_component(name "${source}" NAME_WE)
    file(GLOB inputs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}/*")
    if(inputs)
      add_executable(replay_${name} "${source}" replay_main.cpp)
      target_link_libraries(replay_${name} PRIVATE napose::napose)
      if(NOT MSVC)
        target_compile_options(replay_${name} PRIVATE -Wall -Wextra)
      endif()
      add_test(NAME ${name}_regressions COMMAND replay_${name} ${inputs})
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
