// SPDX-License-Identifier: BSD-3-Clause
/// \file pca_frame.hpp
/// \brief Object frames from principal component analysis, with a deterministic sign rule.
#pragma once

#include <optional>

#include "catmanip/perception/types.hpp"

namespace catmanip::perception {

/// \brief Parameters of the sign rule (see pca_frame()).
struct PcaParams {
  std::optional<Eigen::Matrix3d> reference_axes;  ///< axes (columns x, y, z, sensor frame) of the same
                                                  ///< object in the previous frame of a video, if known
  std::optional<Eigen::Vector3d> up;  ///< support-plane normal, if known (sensor frame)
  double reference_threshold = 0.5;   ///< |cos| to the reference axis above which the reference decides
  double up_threshold = 0.5;          ///< |cos| to `up` above which `up` decides
  double skew_threshold = 0.15;       ///< |standardized third moment| above which skewness decides
  double view_threshold = 0.25;       ///< |cos| to the view direction above which it decides
};

/// \brief A PCA frame.
struct PcaFrame {
  Eigen::Matrix4d T_camera_object;  ///< object frame in the camera (sensor) frame: origin = centroid,
                                    ///< columns 0..2 = axes by decreasing variance
  Eigen::Vector3d eigenvalues;      ///< variances along the axes, decreasing, m^2
  Eigen::Vector3d extents;          ///< max - min of the points along each axis, metres
  Eigen::Vector3d box_center;       ///< centre of that bounding box in the object frame, metres
  int num_points = 0;
};

/// \brief PCA frame of a point set.
///
/// Axes x, y are the eigenvectors of the covariance with the largest and second largest eigenvalue;
/// z = x cross y, so the frame is right-handed. The sign of x and of y is chosen per axis by the first
/// rule that applies:
///  0. continuity: if `reference_axes` is given and |axis . ref| >= reference_threshold for the same
///     column of the reference, the axis keeps the reference's sense (a tracked object does not flip);
///  1. up: if `up` is given and |axis . up| >= up_threshold, the axis points up (axis . up > 0): an
///     upright bottle's axis points to its opening, a box's vertical axis to its top;
///  2. skewness: if |m3| / m2^1.5 >= skew_threshold (m_k the k-th central moment of the projections),
///     the axis points toward the long, thin tail (m3 > 0): a lying bottle's axis points to its neck;
///  3. view: if |axis . v| >= view_threshold with v the unit vector from the centroid to the sensor
///     origin, the axis points toward the sensor;
///  4. otherwise the axis has a positive component along the sensor's x axis (ties: along y, then z).
/// The rule uses only order-independent statistics, so it does not depend on the order of the points.
/// \param[in] points (N, 3) float32, metres, finite.
/// \throws std::invalid_argument if N < 3, a point is not finite, the points are (nearly) coincident
///         or collinear (second eigenvalue below 1e-10 of the first), or a parameter is invalid.
PcaFrame pca_frame(const PointsView& points, const PcaParams& params = {});

}  // namespace catmanip::perception
