// SPDX-License-Identifier: BSD-3-Clause
/// \file stock_pipeline.hpp
/// \brief The stock PCL pipeline (VoxelGrid + SACSegmentation + EuclideanClusterExtraction + PCA), the
/// reference that benchmarks/bench_perception.py compares segment_scene() with. It is not part of the
/// library: the private target catmanip_stock_pipeline is neither installed nor exported.
#pragma once

#include <vector>

#include "catmanip/perception/types.hpp"

namespace catmanip::reference {

using perception::PointsView;

/// \brief Parameters of the stock pipeline.
struct StockPipelineParams {
  double leaf_size = 0.005;          ///< VoxelGrid leaf, metres
  double distance_threshold = 0.01;  ///< SACSegmentation inlier distance
  int max_iterations = 200;
  double min_height = 0.01;          ///< objects start this far above the plane
  double cluster_tolerance = 0.02;
  int min_points = 20;               ///< on the voxelized cloud
  int max_points = 10000000;
};

/// \brief What the stock pipeline found.
struct StockPipelineResult {
  Eigen::Vector4d plane;                  ///< normal toward the origin
  std::vector<Eigen::Vector3d> centroids; ///< one per cluster, sensor frame
  std::vector<int> sizes;                 ///< voxelized points per cluster
};

/// \brief Runs pcl::VoxelGrid, pcl::SACSegmentation (plane, RANSAC), keeps the voxels above the plane and
/// runs pcl::EuclideanClusterExtraction on a pcl::search::KdTree, then a PCA per cluster.
/// \throws std::runtime_error when SACSegmentation finds no plane.
StockPipelineResult stock_pcl_pipeline(const PointsView& points, const StockPipelineParams& params = {});

}  // namespace catmanip::reference
