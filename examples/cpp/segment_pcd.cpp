// SPDX-License-Identifier: BSD-3-Clause
// Segments an organized PCD file (a RealSense or Kinect frame) with catmanip's perception library and prints
// the support plane and one line per object: its points, centroid, height above the plane and main axis.
//   segment_pcd FILE.pcd [MAX_DEPTH_M]
#include <catmanip/perception/pcd_io.hpp>
#include <catmanip/perception/scene.hpp>

#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <string>

namespace cp = catmanip::perception;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s FILE.pcd [MAX_DEPTH_M]\n", argv[0]);
    return 2;
  }
  try {
    cp::OrganizedCloud cloud = cp::read_pcd(argv[1]);
    if (argc > 2) {  // drop what lies beyond the table (the far wall of a room)
      const float max_depth = std::strtof(argv[2], nullptr);
      for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
        if (cloud.points(i, 2) > max_depth) cloud.points.row(i).setConstant(std::nanf(""));
      }
    }
    const cp::SceneSegmentation scene = cp::segment_scene(cloud);
    const auto& c = scene.plane.coefficients;
    std::printf("%s: %dx%d points, plane [%.3f %.3f %.3f %.3f], %zu objects\n", argv[1], cloud.width,
                cloud.height, c[0], c[1], c[2], c[3], scene.objects.size());
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
      const cp::SceneObject& o = scene.objects[i];
      const auto& T = o.frame.T_camera_object;
      std::printf("object %zu: %zu points, centroid [%.3f %.3f %.3f], height %.3f m, main axis [%.3f %.3f %.3f]\n", i,
                  o.indices.size(), T(0, 3), T(1, 3), T(2, 3), o.max_height, T(0, 0), T(1, 0), T(2, 0));
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "segment_pcd: error: %s\n", e.what());
    return 1;
  }
}
