// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/depth.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace catmanip::perception {
namespace {

void check_range(double depth_scale, double min_depth, double max_depth) {
  if (!(std::isfinite(depth_scale) && depth_scale > 0.0)) {
    throw std::invalid_argument("depth_to_cloud: expected depth_scale > 0 (units per metre), got " +
                                std::to_string(depth_scale));
  }
  if (!(min_depth >= 0.0 && max_depth > min_depth)) {
    throw std::invalid_argument("depth_to_cloud: expected 0 <= min_depth < max_depth, got [" +
                                std::to_string(min_depth) + ", " + std::to_string(max_depth) + "]");
  }
}

template <typename T>
OrganizedCloud back_project(const T* depth, const CameraIntrinsics& K, double depth_scale, double min_depth,
                            double max_depth) {
  K.validate();
  check_range(depth_scale, min_depth, max_depth);
  OrganizedCloud cloud;
  cloud.width = K.width;
  cloud.height = K.height;
  const long n = static_cast<long>(K.width) * K.height;
  cloud.points.resize(n, 3);
  // Per-column and per-row ray factors, computed once.
  std::vector<float> xr(K.width), yr(K.height);
  for (int u = 0; u < K.width; ++u) xr[u] = static_cast<float>((u - K.cx) / K.fx);
  for (int v = 0; v < K.height; ++v) yr[v] = static_cast<float>((v - K.cy) / K.fy);
  const float zmin = static_cast<float>(min_depth), zmax = static_cast<float>(max_depth);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  float* out = cloud.points.data();
  for (int v = 0; v < K.height; ++v) {
    const T* row = depth + static_cast<long>(v) * K.width;
    for (int u = 0; u < K.width; ++u, out += 3) {
      const float z = static_cast<float>(static_cast<double>(row[u]) / depth_scale);
      if (std::isfinite(z) && z > 0.f && z >= zmin && z <= zmax) {
        out[0] = xr[u] * z;
        out[1] = yr[v] * z;
        out[2] = z;
      } else {
        out[0] = out[1] = out[2] = nan;
      }
    }
  }
  return cloud;
}

}  // namespace

OrganizedCloud depth_to_cloud(const std::uint16_t* depth, const CameraIntrinsics& intrinsics,
                              double depth_scale, double min_depth, double max_depth) {
  return back_project(depth, intrinsics, depth_scale, min_depth, max_depth);
}

OrganizedCloud depth_to_cloud(const float* depth, const CameraIntrinsics& intrinsics, double depth_scale,
                              double min_depth, double max_depth) {
  return back_project(depth, intrinsics, depth_scale, min_depth, max_depth);
}

}  // namespace catmanip::perception
