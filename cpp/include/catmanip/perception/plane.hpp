// SPDX-License-Identifier: BSD-3-Clause
/// \file plane.hpp
/// \brief RANSAC support-plane fit on PCL's sample consensus.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "catmanip/perception/types.hpp"

namespace catmanip::perception {

/// \brief Parameters of fit_plane().
struct PlaneFitParams {
  double distance_threshold = 0.01;  ///< inlier distance, metres
  int max_iterations = 200;          ///< RANSAC iterations (PCL stops earlier once 99% confident)
  unsigned seed = 0;                 ///< seed of the RANSAC sampler: same seed, same plane
  int max_samples = 5000;  ///< RANSAC and the least-squares refinement run on this many evenly strided
                           ///< finite points (all of them if fewer); the final inliers are marked among
                           ///< all points
  double min_inlier_fraction = 0.1;  ///< fewer inliers than this fraction of finite points: no plane
  std::optional<Eigen::Vector3d> axis;  ///< if set, the normal must be within eps_angle of +-axis
  double eps_angle = 0.2;               ///< radians, used with `axis`
};

/// \brief A fitted plane.
struct PlaneFit {
  Plane coefficients;              ///< (a, b, c, d), unit normal pointing toward the origin (d >= 0)
  std::vector<std::uint8_t> inliers;  ///< (N,) 1 for inliers, 0 otherwise (NaN points are 0)
  long num_inliers = 0;            ///< number of inliers
  double rms = 0.0;                ///< RMS distance of the (subsampled) inliers to the plane, metres
};

/// \brief Fits the dominant plane with RANSAC (pcl::RandomSampleConsensus over
/// pcl::SampleConsensusModelPlane, or SampleConsensusModelPerpendicularPlane with an axis) on up to
/// max_samples strided points, refines it by least squares on their inliers, then marks the inliers
/// among all points. The normal is oriented toward the sensor at the origin.
/// \param[in] points (N, 3) float32, metres; NaN rows are ignored.
/// \throws std::invalid_argument on bad parameters or fewer than 3 finite points.
/// \throws std::runtime_error ("no plane") when no plane with enough inliers exists.
PlaneFit fit_plane(const PointsView& points, const PlaneFitParams& params = {});

}  // namespace catmanip::perception
