# SPDX-License-Identifier: BSD-3-Clause
find_package(GTest REQUIRED)
add_executable(catmanip_perception_tests
  test_depth.cpp test_plane.cpp test_segmentation.cpp test_knn.cpp test_pca_frame.cpp test_resample.cpp
  test_voxel_grid.cpp test_pcd_io.cpp test_scene.cpp)
target_link_libraries(catmanip_perception_tests PRIVATE catmanip::perception GTest::gtest GTest::gtest_main)
set_target_properties(catmanip_perception_tests PROPERTIES CXX_EXTENSIONS OFF)
target_compile_definitions(catmanip_perception_tests PRIVATE
  CATMANIP_SHARED_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../../../shared/data")
include(GoogleTest)
gtest_discover_tests(catmanip_perception_tests DISCOVERY_TIMEOUT 60)
if(CATMANIP_BUILD_TOOLS)
  add_test(NAME catmanip_segment_help COMMAND catmanip-segment --help)
  add_test(NAME catmanip_segment_missing_file COMMAND catmanip-segment /nonexistent.pcd)
  set_tests_properties(catmanip_segment_missing_file PROPERTIES WILL_FAIL TRUE)
endif()
