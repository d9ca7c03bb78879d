// SPDX-License-Identifier: BSD-3-Clause
/// \file scene.hpp
/// \brief The whole frame: cloud -> support plane -> objects -> PCA frames.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "catmanip/perception/pca_frame.hpp"
#include "catmanip/perception/plane.hpp"
#include "catmanip/perception/segmentation.hpp"

namespace catmanip::perception {

/// \brief Parameters of segment_scene().
struct SceneParams {
  PlaneFitParams plane;
  SegmentationParams segmentation;
  PcaParams pca;  ///< `up` is set to the fitted plane normal
};

/// \brief One object of a segmented frame.
struct SceneObject {
  std::vector<std::int32_t> indices;  ///< point (pixel) indices into the input cloud, increasing
  PcaFrame frame;                     ///< PCA frame in the sensor frame
  std::array<int, 4> bbox{0, 0, 0, 0};  ///< organized input: u_min, v_min, u_max, v_max (inclusive);
                                        ///< zeros for unorganized input
  double min_height = 0.0;  ///< lowest point above the plane, metres
  double max_height = 0.0;  ///< highest point above the plane, metres
};

/// \brief A segmented frame.
struct SceneSegmentation {
  PlaneFit plane;
  Segmentation segmentation;         ///< labels per input point
  std::vector<SceneObject> objects;  ///< objects[i] has label i
  std::map<std::string, double> timings_ms;  ///< "plane", "segmentation", "frames", "total"
};

/// \brief Segments one frame. Organized clouds (height > 1) use the pixel-grid path, unorganized ones
/// PCL Euclidean clustering. A frame without objects gives an empty list.
/// \throws std::runtime_error when no support plane is found; std::invalid_argument for bad parameters;
///         Cancelled when `cancel` (checked between the stages and inside the segmentation) says so.
SceneSegmentation segment_scene(const OrganizedCloud& cloud, const SceneParams& params = {},
                                const CancelCheck& cancel = {});
/// \brief Same on a (height*width, 3) view; height 1 means unorganized.
SceneSegmentation segment_scene(const PointsView& points, int width, int height, const SceneParams& params = {},
                                const CancelCheck& cancel = {});

/// \brief JSON text of a segmentation: {"plane", "num_plane_inliers", "objects": [{"id", "num_points",
/// "centroid", "T_camera_object", "extents", "eigenvalues", "bbox", "min_height", "max_height"}],
/// "timings_ms"}; camera frame, metres.
std::string to_json(const SceneSegmentation& scene, int indent = 2);

}  // namespace catmanip::perception
