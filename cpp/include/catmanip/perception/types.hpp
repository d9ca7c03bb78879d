// SPDX-License-Identifier: BSD-3-Clause
/// \file types.hpp
/// \brief Basic array types and the camera model shared by the perception core.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

namespace catmanip::perception {

/// \brief Row-major (N, 3) float32 points, metres, in the frame of the sensor that saw them.
using Points = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// \brief Row-major (N, 3) uint8 RGB colours, one row per point.
using Colors = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// \brief Read-only view of (N, 3) float32 points.
using PointsView = Eigen::Map<const Points>;
/// \brief Read-only view of (N, 3) uint8 colours.
using ColorsView = Eigen::Map<const Colors>;
/// \brief Plane coefficients (a, b, c, d) with a*x + b*y + c*z + d = 0 and a unit normal (a, b, c).
using Plane = Eigen::Vector4d;

/// \brief Pinhole camera intrinsics (OpenCV convention: x right, y down, z forward; pixel centres at
/// integer coordinates, u the column and v the row).
struct CameraIntrinsics {
  int width = 0;    ///< image width in pixels
  int height = 0;   ///< image height in pixels
  double fx = 0.0;  ///< focal length along u, pixels
  double fy = 0.0;  ///< focal length along v, pixels
  double cx = 0.0;  ///< principal point u, pixels
  double cy = 0.0;  ///< principal point v, pixels

  /// \brief Throws std::invalid_argument unless sizes are positive and focal lengths finite and > 0.
  void validate() const;
  /// \brief Throws std::invalid_argument unless an image of `image_width` x `image_height` pixels has
  /// the size these intrinsics are for; `what` names the image in the message.
  void check_image_size(long image_width, long image_height, const std::string& what = "image") const;
};

/// \brief An organized cloud: one point per pixel in row-major order (row v, column u at v*width+u),
/// NaN coordinates for pixels without a valid measurement.
struct OrganizedCloud {
  int width = 0;   ///< columns
  int height = 0;  ///< rows
  Points points;   ///< (height*width, 3) float32, metres, camera frame; NaN where invalid
  Colors colors;   ///< (height*width, 3) uint8 RGB, or 0 rows when the source had no colour
  bool has_colors() const { return colors.rows() == points.rows() && points.rows() > 0; }
};

/// \brief "expected ..., got ..." helper for error messages.
std::string shape_string(long rows, long cols);

}  // namespace catmanip::perception
