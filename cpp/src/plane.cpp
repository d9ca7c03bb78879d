// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/plane.hpp"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_perpendicular_plane.h>
#include <pcl/sample_consensus/sac_model_plane.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

namespace catmanip::perception {
namespace {

/// PCL seeds its sampler with a constant or the clock; this subclass makes the seed a parameter.
template <typename Model>
class SeededModel : public Model {
 public:
  SeededModel(const typename Model::PointCloudConstPtr& cloud, unsigned seed) : Model(cloud, false) {
    this->rng_alg_.seed(seed);
  }
};

void check_params(const PlaneFitParams& p) {
  if (!(std::isfinite(p.distance_threshold) && p.distance_threshold > 0.0)) {
    throw std::invalid_argument("fit_plane: expected distance_threshold > 0 metres, got " +
                                std::to_string(p.distance_threshold));
  }
  if (p.max_iterations < 1) {
    throw std::invalid_argument("fit_plane: expected max_iterations >= 1, got " +
                                std::to_string(p.max_iterations));
  }
  if (p.max_samples < 3) {
    throw std::invalid_argument("fit_plane: expected max_samples >= 3, got " + std::to_string(p.max_samples));
  }
  if (!(p.min_inlier_fraction >= 0.0 && p.min_inlier_fraction <= 1.0)) {
    throw std::invalid_argument("fit_plane: expected min_inlier_fraction in [0, 1], got " +
                                std::to_string(p.min_inlier_fraction));
  }
  if (p.axis) {
    if (!p.axis->allFinite() || p.axis->norm() < 1e-9) {
      throw std::invalid_argument("fit_plane: expected a finite, non-zero axis");
    }
    if (!(p.eps_angle > 0.0 && p.eps_angle <= M_PI / 2)) {
      throw std::invalid_argument("fit_plane: expected 0 < eps_angle <= pi/2 radians, got " +
                                  std::to_string(p.eps_angle));
    }
  }
}

/// Marks inliers of `plane` among all finite points and returns their count.
long mark_inliers(const PointsView& pts, const Eigen::Vector4d& plane, double threshold,
                  std::vector<std::uint8_t>& mask) {
  const float a = static_cast<float>(plane[0]), b = static_cast<float>(plane[1]);
  const float c = static_cast<float>(plane[2]), d = static_cast<float>(plane[3]);
  const float t = static_cast<float>(threshold);
  long count = 0;
  const long n = pts.rows();
  const float* p = pts.data();
  std::uint8_t* m = mask.data();
  for (long i = 0; i < n; ++i, p += 3) {
    const float dist = std::fabs(a * p[0] + b * p[1] + c * p[2] + d);  // NaN compares false
    const std::uint8_t in = dist <= t ? 1 : 0;
    m[i] = in;
    count += in;
  }
  return count;
}

/// Least-squares plane through the masked points (smallest eigenvector of their covariance); `rms` is
/// the RMS distance of those points to it.
Eigen::Vector4d refit(const PointsView& pts, const std::vector<std::uint8_t>& mask, double& rms) {
  // Sums relative to a reference point keep the single-pass covariance well conditioned.
  const float* p = pts.data();
  const long n = pts.rows();
  long first = 0;
  while (first < n && !mask[first]) ++first;
  const double rx = p[3 * first], ry = p[3 * first + 1], rz = p[3 * first + 2];
  double sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
  long count = 0;
  for (long i = first; i < n; ++i) {
    if (!mask[i]) continue;
    const double x = p[3 * i] - rx, y = p[3 * i + 1] - ry, z = p[3 * i + 2] - rz;
    sx += x;
    sy += y;
    sz += z;
    sxx += x * x;
    sxy += x * y;
    sxz += x * z;
    syy += y * y;
    syz += y * z;
    szz += z * z;
    ++count;
  }
  const double inv = 1.0 / static_cast<double>(count);
  const Eigen::Vector3d mean(sx * inv, sy * inv, sz * inv);
  Eigen::Matrix3d cov;
  cov << sxx * inv, sxy * inv, sxz * inv, sxy * inv, syy * inv, syz * inv, sxz * inv, syz * inv, szz * inv;
  cov -= mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d normal = eig.eigenvectors().col(0).normalized();
  rms = std::sqrt(std::max(0.0, eig.eigenvalues()[0]));
  const Eigen::Vector3d centre = mean + Eigen::Vector3d(rx, ry, rz);
  Eigen::Vector4d plane;
  plane << normal, -normal.dot(centre);
  return plane;
}

}  // namespace

PlaneFit fit_plane(const PointsView& points, const PlaneFitParams& params) {
  check_params(params);
  const long n = points.rows();
  const float* P = points.data();
  auto is_finite = [P](long i) {
    const float* q = P + 3 * i;
    return std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2]);
  };
  long finite = 0;
  for (long i = 0; i < n; ++i) finite += is_finite(i) ? 1 : 0;
  // RANSAC on an evenly strided subset of the finite points.
  const long stride = std::max<long>(1, (finite + params.max_samples - 1) / params.max_samples);
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(static_cast<std::size_t>(finite / stride + 1));
  for (long i = 0, k = 0; i < n; ++i) {
    if (!is_finite(i)) continue;
    if (k++ % stride == 0) cloud->push_back(pcl::PointXYZ(P[3 * i], P[3 * i + 1], P[3 * i + 2]));
  }
  if (finite < 3) {
    throw std::invalid_argument("fit_plane: expected at least 3 finite points, got " + std::to_string(finite));
  }
  pcl::SampleConsensusModelPlane<pcl::PointXYZ>::Ptr model;
  if (params.axis) {
    auto perp = std::make_shared<SeededModel<pcl::SampleConsensusModelPerpendicularPlane<pcl::PointXYZ>>>(
        cloud, params.seed);
    perp->setAxis(params.axis->normalized().cast<float>());
    perp->setEpsAngle(params.eps_angle);
    model = perp;
  } else {
    model = std::make_shared<SeededModel<pcl::SampleConsensusModelPlane<pcl::PointXYZ>>>(cloud, params.seed);
  }
  pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, params.distance_threshold);
  ransac.setMaxIterations(params.max_iterations);
  ransac.setProbability(0.99);
  const bool found = ransac.computeModel();
  Eigen::VectorXf coeffs;
  ransac.getModelCoefficients(coeffs);
  const auto min_inliers =
      std::max<long>(3, static_cast<long>(std::ceil(params.min_inlier_fraction * static_cast<double>(finite))));
  auto no_plane = [&](const std::string& why) {
    return std::runtime_error("fit_plane: no plane found (" + why + ") among " + std::to_string(finite) +
                              " finite points with distance_threshold " +
                              std::to_string(params.distance_threshold) +
                              " m; expected a support surface covering at least " +
                              std::to_string(min_inliers) +
                              " points: check that the table is in view, or raise distance_threshold");
  };
  if (!found || coeffs.size() != 4 || !coeffs.allFinite()) throw no_plane("RANSAC found no model");

  PlaneFit fit;
  Eigen::Vector4d plane = coeffs.cast<double>();
  plane /= plane.head<3>().norm();
  // Least-squares refinement (two rounds) on the subset's inliers, then one pass over all points.
  Points sub_xyz(static_cast<long>(cloud->size()), 3);
  for (std::size_t j = 0; j < cloud->size(); ++j) sub_xyz.row(static_cast<long>(j)) = (*cloud)[j].getVector3fMap().transpose();
  const PointsView subset(sub_xyz.data(), sub_xyz.rows(), 3);
  std::vector<std::uint8_t> sub_mask(static_cast<std::size_t>(subset.rows()), 0);
  long sub_count = mark_inliers(subset, plane, params.distance_threshold, sub_mask);
  for (int round = 0; round < 2 && sub_count >= 3; ++round) {
    double rms = 0.0;
    const Eigen::Vector4d refined = refit(subset, sub_mask, rms);
    if (!refined.allFinite()) break;
    if (params.axis) {
      const double cosang = std::fabs(refined.head<3>().dot(params.axis->normalized()));
      if (cosang < std::cos(params.eps_angle)) break;  // keep the constrained RANSAC plane
    }
    plane = refined;
    fit.rms = rms;
    sub_count = mark_inliers(subset, plane, params.distance_threshold, sub_mask);
  }
  fit.inliers.resize(static_cast<std::size_t>(n));
  const long count = mark_inliers(points, plane, params.distance_threshold, fit.inliers);
  if (count < min_inliers) {
    throw no_plane("best plane has only " + std::to_string(count) + " inliers");
  }
  if (plane[3] < 0.0) plane = -plane;  // normal toward the sensor at the origin
  fit.coefficients = plane;
  fit.num_inliers = count;
  return fit;
}

}  // namespace catmanip::perception
