# SPDX-License-Identifier: BSD-3-Clause
# A standalone project that uses the installed catmanip perception package, the way a downstream user would:
#   cmake -S tests/cmake_consumer -B build-consumer -DCMAKE_PREFIX_PATH=<install prefix>
#   cmake --build build-consumer && ctest --test-dir build-consumer   (or run build-consumer/catmanip_consumer)
cmake_minimum_required(VERSION 3.20)
project(catmanip_consumer LANGUAGES C CXX)

find_package(catmanip_perception 0.1 REQUIRED)

add_executable(catmanip_consumer main.cpp)
target_link_libraries(catmanip_consumer PRIVATE catmanip::perception)
set_target_properties(catmanip_consumer PROPERTIES CXX_EXTENSIONS OFF)

enable_testing()
add_test(NAME catmanip_consumer COMMAND catmanip_consumer)
