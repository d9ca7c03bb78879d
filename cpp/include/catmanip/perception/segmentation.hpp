// SPDX-License-Identifier: BSD-3-Clause
/// \file segmentation.hpp
/// \brief Separating what stands on a support plane into objects.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "catmanip/perception/cancel.hpp"
#include "catmanip/perception/types.hpp"

namespace catmanip::perception {

/// \brief Parameters shared by both segmentation paths.
struct SegmentationParams {
  double min_height = 0.01;        ///< points closer to the plane than this (metres) are not objects
  double max_height = 1.0;         ///< points higher above the plane than this are ignored
  double cluster_tolerance = 0.025;///< neighbours closer than this (metres) join the same object
  int min_points = 200;            ///< smaller clusters are dropped
  int max_points = 10000000;       ///< larger clusters are dropped
  double max_extent = 1.0;         ///< clusters whose bounding box diagonal exceeds this (m) are dropped
  int max_pixel_gap = 2;  ///< organized path: neighbours up to this many pixels apart are compared,
                          ///< so that a missing pixel does not split an object (1..4)
  int bridge_radius = 6;  ///< organized path: pixels on an object's border are also compared with every
                          ///< candidate in a (2r+1)^2 window, which joins parts separated by a band of
                          ///< missing depth (a handle behind its shadow); 0 turns it off (0..16)
  double max_depth = std::numeric_limits<double>::infinity();  ///< points farther than this from the
                                                               ///< sensor (metres) are ignored
};

/// \brief Checks the parameters; throws std::invalid_argument naming the bad one.
void validate(const SegmentationParams& params);

/// \brief Labels per point: -1 for "no object", 0..K-1 for objects.
struct Segmentation {
  std::vector<std::int32_t> labels;  ///< (N,) one label per input point / pixel
  int num_objects = 0;               ///< K
};

/// \brief Fast path for organized clouds: connected components over the pixel grid, where two pixels
/// join if both are object candidates (above the plane within [min_height, max_height]) and their 3D
/// distance is below cluster_tolerance. Objects are numbered in the row-major order of their first
/// pixel.
/// \param[in] cloud organized cloud (height*width points).
/// \param[in] plane (a, b, c, d) with the normal pointing to the side the objects are on.
/// \param[in] cancel checked every 2^16 candidate pixels; Cancelled is thrown when it says so.
Segmentation segment_organized(const OrganizedCloud& cloud, const Plane& plane,
                               const SegmentationParams& params = {}, const CancelCheck& cancel = {});
/// \brief Same on a (height*width, 3) view of an organized cloud.
Segmentation segment_organized(const PointsView& points, int width, int height, const Plane& plane,
                               const SegmentationParams& params = {}, const CancelCheck& cancel = {});

/// \brief Unorganized path: PCL Euclidean clustering (pcl::EuclideanClusterExtraction on a kd-tree) of
/// the points above the plane. If `plane` is all zeros every finite point is a candidate. Objects are
/// numbered by decreasing size.
/// \param[in] points (N, 3) float32, metres.
/// \param[in] cancel checked before and after PCL's clustering (which cannot be stopped inside).
Segmentation euclidean_clusters(const PointsView& points, const Plane& plane,
                                const SegmentationParams& params = {}, const CancelCheck& cancel = {});

}  // namespace catmanip::perception
