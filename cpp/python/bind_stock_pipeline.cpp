// SPDX-License-Identifier: BSD-3-Clause
#include "stock_pipeline.hpp"

#include "common.hpp"

namespace catmanip::bindings {

void bind_stock_pipeline(py::module_& m) {
  m.def(
      "stock_pcl_pipeline",
      [](const py::object& points, double leaf_size, double distance_threshold, double min_height,
         double cluster_tolerance, int min_points) {
        const PointsArg p = points_arg(points, "points", true);
        reference::StockPipelineParams params;
        params.leaf_size = leaf_size;
        params.distance_threshold = distance_threshold;
        params.min_height = min_height;
        params.cluster_tolerance = cluster_tolerance;
        params.min_points = min_points;
        reference::StockPipelineResult r;
        {
          py::gil_scoped_release release;
          r = reference::stock_pcl_pipeline(p.view(), params);
        }
        Eigen::MatrixXd centroids(static_cast<long>(r.centroids.size()), 3);
        for (std::size_t i = 0; i < r.centroids.size(); ++i) centroids.row(static_cast<long>(i)) = r.centroids[i];
        return py::make_tuple(r.plane, centroids, r.sizes);
      },
      py::arg("points"), py::arg("leaf_size"), py::arg("distance_threshold"), py::arg("min_height"),
      py::arg("cluster_tolerance"), py::arg("min_points"),
      "Reference: stock PCL VoxelGrid + SACSegmentation + EuclideanClusterExtraction + PCA.");
}

}  // namespace catmanip::bindings
