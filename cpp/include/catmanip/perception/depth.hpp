// SPDX-License-Identifier: BSD-3-Clause
/// \file depth.hpp
/// \brief Depth image to organized point cloud.
#pragma once

#include <cstdint>

#include "catmanip/perception/types.hpp"

namespace catmanip::perception {

/// \brief Back-projects a uint16 depth image into an organized cloud.
/// \param[in] depth (height, width) row-major uint16 depth, `depth_scale` units per metre (1000 for
///            millimetres); 0 means no measurement.
/// \param[in] intrinsics pinhole model whose width/height must match the image.
/// \param[in] depth_scale units per metre, > 0.
/// \param[in] min_depth, max_depth valid range in metres; pixels outside become NaN.
/// \return organized cloud in the camera frame, NaN where invalid, no colours.
/// \throws std::invalid_argument on a bad scale, range or intrinsics.
OrganizedCloud depth_to_cloud(const std::uint16_t* depth, const CameraIntrinsics& intrinsics,
                              double depth_scale, double min_depth = 0.0, double max_depth = 1e9);

/// \brief Same for a float32 depth image in `1/depth_scale` metres (depth_scale 1 for metres);
/// 0, negative and non-finite values mean no measurement.
OrganizedCloud depth_to_cloud(const float* depth, const CameraIntrinsics& intrinsics, double depth_scale,
                              double min_depth = 0.0, double max_depth = 1e9);

}  // namespace catmanip::perception
