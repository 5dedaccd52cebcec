cmake_minimum_required(VERSION 3.26...4.4)

project(napose VERSION 0.1.0 LANGUAGES CXX)

option(NAPOSE_BUILD_TESTS "Build the C++ doctest tests in tests/cpp and the replays of tests/fuzz/regressions (run them with ctest)" OFF)
option(NAPOSE_BUILD_BENCHMARKS "Build the C++ benchmarks in bench/cpp (not tests)" OFF)
option(NAPOSE_BUILD_FUZZERS "Build the libFuzzer harnesses in tests/fuzz (Clang only; scripts/fuzz_cpp.sh)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Eigen 3.4. The Python build ships it as the PyPI package cmeel-eigen, whose CMake config lies in
# <site-packages>/cmeel.prefix/share/eigen3/cmake. Ask the Python of this build for every such
# prefix on its sys.path (pip's isolated build environment included) and hand them to
# find_package as hints; a system Eigen is still found when there is none.
if(SKBUILD)
  find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
else()
  find_package(Python 3.11 COMPONENTS Interpreter)
endif()

set(NAPOSE_CMEEL_PREFIXES "")
if(Python_Interpreter_FOUND)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import os, sys; print(';'.join(dict.fromkeys(p for p in (os.path.join(d or os.curdir, 'cmeel.prefix') for d in sys.path) if os.path.isdir(p))))"
    OUTPUT_VARIABLE NAPOSE_CMEEL_PREFIXES
    OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE napose_cmeel_result)
  if(NOT napose_cmeel_result EQUAL 0)
    set(NAPOSE_CMEEL_PREFIXES "")
  endif()
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE HINTS ${NAPOSE_CMEEL_PREFIXES})
message(STATUS "napose: Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")

# The C++ core: header-only; napose/batch.hpp runs std::threads.
find_package(Threads REQUIRED)
add_library(napose INTERFACE)
add_library(napose::napose ALIAS napose)
target_include_directories(napose INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(napose INTERFACE Eigen3::Eigen Threads::Threads)
target_compile_features(napose INTERFACE cxx_std_17)

# Compile time: the targets built here (the Python extension, the C++ tests) instantiate the Eigen
# decompositions that the solvers use once, in src/eigen_instances.cpp compiled with the target's
# flags, instead of in every unit (include/napose/detail/eigen_instances.hpp).
function(napose_share_eigen_instances target)
  set(source "${PROJECT_SOURCE_DIR}/src/eigen_instances.cpp")
  target_sources(${target} PRIVATE "${source}")
  set_source_files_properties("${source}" PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
  target_compile_definitions(${target} PRIVATE NAPOSE_EXTERN_EIGEN_INSTANCES)
endfunction()

# cmake --install: the headers and the CMake package napose (not part of the Python wheel).
if(NOT SKBUILD)
  include(cmake/install.cmake)
endif()

# The Python extension napose._core (built by scikit-build-core, see pyproject.toml).
if(SKBUILD)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
    OUTPUT_VARIABLE NAPOSE_NANOBIND_DIR
    OUTPUT_STRIP_TRAILING_WHITESPACE
    COMMAND_ERROR_IS_FATAL ANY)
  find_package(nanobind CONFIG REQUIRED HINTS "${NAPOSE_NANOBIND_DIR}")

  file(GLOB NAPOSE_BINDING_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/bindings/*.cpp")
  # NOMINSIZE: the solvers are compiled into the module; keep -O3 instead of nanobind's -Os.
  nanobind_add_module(_core NB_STATIC NOMINSIZE ${NAPOSE_BINDING_SOURCES})
  target_include_directories(_core PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src/bindings")
  target_link_libraries(_core PRIVATE napose::napose)
  napose_share_eigen_instances(_core)
  install(TARGETS _core LIBRARY DESTINATION napose)

  # Type stubs, generated from the built module and installed next to it.
  nanobind_add_stub(_core_stub
    MODULE _core
    OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/_core.pyi"
    PYTHON_PATH $<TARGET_FILE_DIR:_core>
    DEPENDS _core)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/_core.pyi" DESTINATION napose)
endif()

if(NAPOSE_BUILD_TESTS)
  enable_testing()
  if(NOT EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/CMakeLists.txt")
    message(FATAL_ERROR "NAPOSE_BUILD_TESTS=ON but tests/cpp/CMakeLists.txt does not exist")
  endif()
  add_subdirectory(tests/cpp)
endif()

if(NAPOSE_BUILD_BENCHMARKS)
  add_subdirectory(bench/cpp)
endif()

if(NAPOSE_BUILD_TESTS OR NAPOSE_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
