# SPDX-License-Identifier: BSD-3-Clause
# Top level: the C++ perception core (cpp/) and, under scikit-build-core, its private Python module.
cmake_minimum_required(VERSION 3.20)
if(SKBUILD)
  project(${SKBUILD_PROJECT_NAME} VERSION ${SKBUILD_PROJECT_VERSION} LANGUAGES C CXX)
else()
  project(catmanip LANGUAGES C CXX)
endif()

option(CATMANIP_BUILD_PYTHON "Build the catmanip._perception module" ${SKBUILD})

set(CATMANIP_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(CATMANIP_BUILD_TOOLS OFF CACHE BOOL "" FORCE)
add_subdirectory(cpp)

if(SKBUILD OR CATMANIP_BUILD_PYTHON)
  find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  python_add_library(_perception MODULE
    cpp/python/module.cpp
    cpp/python/common.cpp
    cpp/python/bind_depth.cpp
    cpp/python/bind_voxel_grid.cpp
    cpp/python/bind_plane.cpp
    cpp/python/bind_segmentation.cpp
    cpp/python/bind_knn.cpp
    cpp/python/bind_pca_frame.cpp
    cpp/python/bind_resample.cpp
    cpp/python/bind_pcd_io.cpp
    cpp/python/bind_scene.cpp
    cpp/python/bind_stock_pipeline.cpp
    WITH_SOABI)
  target_link_libraries(_perception PRIVATE catmanip::perception catmanip::stock_pipeline pybind11::headers)
  set_target_properties(_perception PROPERTIES CXX_EXTENSIONS OFF CXX_VISIBILITY_PRESET hidden)
  install(TARGETS _perception LIBRARY DESTINATION catmanip COMPONENT python)
  # the robot descriptions travel in the wheel (catmanip/robots); an editable install reads the repository's
  install(DIRECTORY robots/ DESTINATION catmanip/robots COMPONENT python PATTERN "__pycache__" EXCLUDE)
endif()
