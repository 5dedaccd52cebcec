# A C++ program that uses an installed napose: configure with the install prefix of napose (and
# of Eigen 3.4, if it is not on the system) on CMAKE_PREFIX_PATH, e.g.
#   cmake -S examples/cpp -B build/example -DCMAKE_PREFIX_PATH="<napose prefix>;<eigen prefix>"
#   cmake --build build/example && build/example/solve_pose
cmake_minimum_required(VERSION 3.16)

project(napose_example LANGUAGES CXX)

find_package(napose 0.1 REQUIRED)

add_executable(solve_pose solve_pose.cpp)
target_link_libraries(solve_pose PRIVATE napose::napose)
