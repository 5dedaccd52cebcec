# libFuzzer harnesses of the C++ entry points (NAPOSE_BUILD_FUZZERS=ON; run by scripts/fuzz_cpp.sh,
# see docs/reliability.md): one executable per fuzz_*.cpp, built with Clang's
# -fsanitize=fuzzer,address,undefined, any sanitizer report fatal.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "NAPOSE_BUILD_FUZZERS=ON needs Clang (libFuzzer), got ${CMAKE_CXX_COMPILER_ID}")
endif()

file(GLOB NAPOSE_FUZZ_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp")
foreach(source ${NAPOSE_FUZZ_SOURCES})
  get_filename_component(name "${source}" NAME_WE)
  add_executable(${name} "${source}")
  target_link_libraries(${name} PRIVATE napose::napose)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
                                         -fno-omit-frame-pointer -UNDEBUG -Wall -Wextra)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
