# SPDX-License-Identifier: BSD-3-Clause
# catmanip perception core: a standalone CMake project (library, CLI tool, GoogleTest tests, exported
# package). The top-level CMakeLists.txt adds it for the Python build.
cmake_minimum_required(VERSION 3.20)
project(catmanip_perception VERSION 0.1.0 LANGUAGES C CXX)  # C too: PCL's VTK config needs MPI::MPI_C

option(CATMANIP_BUILD_TESTS "Build the GoogleTest tests" ${PROJECT_IS_TOP_LEVEL})
option(CATMANIP_BUILD_TOOLS "Build the catmanip-segment command-line tool" ${PROJECT_IS_TOP_LEVEL})
option(BUILD_SHARED_LIBS "Build a shared library" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Warnings only: the optimisation level is the build type's (-O3 in Release, -O0 in Debug).
set(CATMANIP_WARNINGS "$<$<CXX_COMPILER_ID:GNU,Clang>:-Wall;-Wextra>")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PCL 1.10 REQUIRED COMPONENTS common io sample_consensus search kdtree filters segmentation)

add_library(catmanip_perception
  src/types.cpp
  src/depth.cpp
  src/voxel_grid.cpp
  src/plane.cpp
  src/segmentation.cpp
  src/knn.cpp
  src/pca_frame.cpp
  src/resample.cpp
  src/pcd_io.cpp
  src/scene.cpp
)
add_library(catmanip::perception ALIAS catmanip_perception)
set_target_properties(catmanip_perception PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  CXX_EXTENSIONS OFF
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME perception)
target_compile_features(catmanip_perception PUBLIC cxx_std_17)
target_compile_options(catmanip_perception PRIVATE ${CATMANIP_WARNINGS})
target_include_directories(catmanip_perception PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(catmanip_perception PUBLIC Eigen3::Eigen PRIVATE ${PCL_LIBRARIES})
target_include_directories(catmanip_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(catmanip_perception PRIVATE ${PCL_DEFINITIONS})

# The stock PCL pipeline, the reference of benchmarks/bench_perception.py: a private target that the
# Python module links (catmanip._perception.stock_pcl_pipeline) and that is neither installed nor exported.
add_library(catmanip_stock_pipeline STATIC EXCLUDE_FROM_ALL reference/stock_pipeline.cpp)
add_library(catmanip::stock_pipeline ALIAS catmanip_stock_pipeline)
set_target_properties(catmanip_stock_pipeline PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_EXTENSIONS OFF)
target_compile_options(catmanip_stock_pipeline PRIVATE ${CATMANIP_WARNINGS})
target_include_directories(catmanip_stock_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/reference)
target_link_libraries(catmanip_stock_pipeline PUBLIC catmanip::perception PRIVATE ${PCL_LIBRARIES})
target_include_directories(catmanip_stock_pipeline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(catmanip_stock_pipeline PRIVATE ${PCL_DEFINITIONS})

if(CATMANIP_BUILD_TOOLS)
  add_executable(catmanip-segment tools/catmanip_segment.cpp)
  target_link_libraries(catmanip-segment PRIVATE catmanip::perception)
  set_target_properties(catmanip-segment PROPERTIES CXX_EXTENSIONS OFF)
endif()

if(CATMANIP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Install: headers, library, tool and an exported package (find_package(catmanip_perception)).
set(CATMANIP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/catmanip_perception)
install(TARGETS catmanip_perception EXPORT catmanip_perception_targets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT perception_dev
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT perception
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT perception)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT perception_dev)
if(CATMANIP_BUILD_TOOLS)
  install(TARGETS catmanip-segment RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT perception)
endif()
install(EXPORT catmanip_perception_targets NAMESPACE catmanip:: FILE catmanip_perceptionTargets.cmake
  DESTINATION ${CATMANIP_CMAKE_DIR} COMPONENT perception_dev)
configure_package_config_file(cmake/catmanip_perceptionConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/catmanip_perceptionConfig.cmake INSTALL_DESTINATION ${CATMANIP_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/catmanip_perceptionConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/catmanip_perceptionConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/catmanip_perceptionConfigVersion.cmake
  DESTINATION ${CATMANIP_CMAKE_DIR} COMPONENT perception_dev)
