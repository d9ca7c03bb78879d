# SPDX-License-Identifier: BSD-3-Clause
# The C++ perception library from your own CMake project: segment an organized PCD file.
#   cmake -S examples/cpp -B build/example-cpp -DCMAKE_PREFIX_PATH=<catmanip install prefix>
#   cmake --build build/example-cpp && build/example-cpp/segment_pcd FILE.pcd
cmake_minimum_required(VERSION 3.20)
project(catmanip_example_segment LANGUAGES C CXX)

find_package(catmanip_perception 0.1 REQUIRED)

add_executable(segment_pcd segment_pcd.cpp)
target_link_libraries(segment_pcd PRIVATE catmanip::perception)
set_target_properties(segment_pcd PROPERTIES CXX_STANDARD 17 CXX_EXTENSIONS OFF)
