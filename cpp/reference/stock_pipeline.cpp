// SPDX-License-Identifier: BSD-3-Clause
#include "stock_pipeline.hpp"

#include <pcl/common/centroid.h>
#include <pcl/common/pca.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <cmath>
#include <stdexcept>
#include <string>

namespace catmanip::reference {

StockPipelineResult stock_pcl_pipeline(const PointsView& points, const StockPipelineParams& params) {
  if (!(params.leaf_size >= 1e-4 && params.distance_threshold > 0.0 && params.cluster_tolerance > 0.0 &&
        std::isfinite(params.min_height) && params.min_points >= 1 && params.max_iterations >= 1)) {
    throw std::invalid_argument(
        "stock_pcl_pipeline: expected leaf_size >= 1e-4, positive thresholds, min_points >= 1 and max_iterations >= 1");
  }
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(static_cast<std::size_t>(points.rows()));
  for (long i = 0; i < points.rows(); ++i) {
    if (points.row(i).allFinite()) cloud->push_back(pcl::PointXYZ(points(i, 0), points(i, 1), points(i, 2)));
  }
  auto voxels = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(cloud);
  const auto leaf = static_cast<float>(params.leaf_size);
  vg.setLeafSize(leaf, leaf, leaf);
  vg.filter(*voxels);

  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  sac.setModelType(pcl::SACMODEL_PLANE);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(params.distance_threshold);
  sac.setMaxIterations(params.max_iterations);
  sac.setInputCloud(voxels);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coeffs;
  sac.segment(inliers, coeffs);
  if (inliers.indices.empty() || coeffs.values.size() != 4) {
    throw std::runtime_error("stock_pcl_pipeline: SACSegmentation found no plane");
  }
  Eigen::Vector4d plane(coeffs.values[0], coeffs.values[1], coeffs.values[2], coeffs.values[3]);
  plane /= plane.head<3>().norm();
  if (plane[3] < 0) plane = -plane;

  // Keep what lies above the plane (not the plane, not what is behind it).
  auto above = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : voxels->points) {
    const double h = plane.head<3>().dot(p.getVector3fMap().cast<double>()) + plane[3];
    if (h > params.min_height) above->push_back(p);
  }
  StockPipelineResult out;
  out.plane = plane;
  if (above->empty()) return out;
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(above);
  std::vector<pcl::PointIndices> clusters;
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(params.cluster_tolerance);
  ec.setMinClusterSize(params.min_points);
  ec.setMaxClusterSize(params.max_points);
  ec.setSearchMethod(tree);
  ec.setInputCloud(above);
  ec.extract(clusters);
  for (const auto& c : clusters) {
    pcl::PCA<pcl::PointXYZ> pca;
    pca.setInputCloud(above);
    pca.setIndices(std::make_shared<pcl::Indices>(c.indices));
    const Eigen::Vector4f mean = pca.getMean();
    (void)pca.getEigenVectors();
    out.centroids.emplace_back(mean.head<3>().cast<double>());
    out.sizes.push_back(static_cast<int>(c.indices.size()));
  }
  return out;
}

}  // namespace catmanip::reference
