// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/pca_frame.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace catmanip::perception {
namespace {

/// Sign (+1 or -1) that orients `axis` (column `col` of the frame) by the documented rule.
double orient(const Eigen::Vector3d& axis, int col, double m2, double m3, const Eigen::Vector3d& centroid,
              const PcaParams& p) {
  if (p.reference_axes) {
    const double c = axis.dot(p.reference_axes->col(col).normalized());
    if (std::fabs(c) >= p.reference_threshold) return c > 0.0 ? 1.0 : -1.0;
  }
  if (p.up) {
    const double c = axis.dot(p.up->normalized());
    if (std::fabs(c) >= p.up_threshold) return c > 0.0 ? 1.0 : -1.0;
  }
  if (m2 > 0.0) {
    const double skew = m3 / std::pow(m2, 1.5);
    if (std::fabs(skew) >= p.skew_threshold) return skew > 0.0 ? 1.0 : -1.0;
  }
  const double dist = centroid.norm();
  if (dist > 0.0) {
    const double c = axis.dot(-centroid / dist);
    if (std::fabs(c) >= p.view_threshold) return c > 0.0 ? 1.0 : -1.0;
  }
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(axis[a]) > 1e-9) return axis[a] > 0.0 ? 1.0 : -1.0;
  }
  return 1.0;
}

}  // namespace

PcaFrame pca_frame(const PointsView& points, const PcaParams& params) {
  const long n = points.rows();
  if (n < 3) {
    throw std::invalid_argument("pca_frame: expected at least 3 points, got " + std::to_string(n));
  }
  if (!(params.skew_threshold > 0.0 && params.up_threshold > 0.0 && params.up_threshold <= 1.0 &&
        params.view_threshold > 0.0 && params.view_threshold <= 1.0 && params.reference_threshold > 0.0 &&
        params.reference_threshold <= 1.0)) {
    throw std::invalid_argument(
        "pca_frame: expected skew_threshold > 0 and reference/up/view thresholds in (0, 1]");
  }
  if (params.reference_axes) {
    const Eigen::Matrix3d& R = *params.reference_axes;
    if (!R.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3) {
      throw std::invalid_argument("pca_frame: expected reference_axes with orthonormal columns (a rotation matrix)");
    }
  }
  if (params.up && (!params.up->allFinite() || params.up->norm() < 1e-9)) {
    throw std::invalid_argument("pca_frame: expected a finite, non-zero `up` vector");
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d p = points.row(i).cast<double>().transpose();
    if (!p.allFinite()) {
      throw std::invalid_argument("pca_frame: expected finite points, got a non-finite value in row " +
                                  std::to_string(i));
    }
    centroid += p;
  }
  centroid /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d d = points.row(i).cast<double>().transpose() - centroid;
    cov.noalias() += d * d.transpose();
  }
  cov /= static_cast<double>(n);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d ev = eig.eigenvalues();  // ascending
  if (!(ev[2] > 1e-14) || !(ev[1] > 1e-10 * ev[2])) {
    throw std::invalid_argument("pca_frame: expected points spanning at least a plane, got " +
                                std::string(ev[2] > 1e-14 ? "collinear" : "coincident") + " points (variances " +
                                std::to_string(ev[2]) + ", " + std::to_string(ev[1]) + ", " +
                                std::to_string(ev[0]) + " m^2)");
  }
  const Eigen::Vector3d x0 = eig.eigenvectors().col(2).normalized();
  const Eigen::Vector3d y0 = eig.eigenvectors().col(1).normalized();
  const Eigen::Vector3d z0 = x0.cross(y0);
  // One pass: central moments along x0, y0 (skewness rule) and the bounding box in the (x0, y0, z0) frame.
  double m2x = 0, m3x = 0, m2y = 0, m3y = 0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d d = points.row(i).cast<double>().transpose() - centroid;
    const Eigen::Vector3d t(d.dot(x0), d.dot(y0), d.dot(z0));
    m2x += t[0] * t[0];
    m3x += t[0] * t[0] * t[0];
    m2y += t[1] * t[1];
    m3y += t[1] * t[1] * t[1];
    lo = lo.cwiseMin(t);
    hi = hi.cwiseMax(t);
  }
  const double inv_n = 1.0 / static_cast<double>(n);
  const double sx = orient(x0, 0, m2x * inv_n, m3x * inv_n, centroid, params);
  const double sy = orient(y0, 1, m2y * inv_n, m3y * inv_n, centroid, params);
  const Eigen::Vector3d signs(sx, sy, sx * sy);  // z = x cross y flips with either
  PcaFrame f;
  f.T_camera_object.setIdentity();
  f.T_camera_object.block<3, 1>(0, 0) = sx * x0;
  f.T_camera_object.block<3, 1>(0, 1) = sy * y0;
  f.T_camera_object.block<3, 1>(0, 2) = signs[2] * z0;
  f.T_camera_object.block<3, 1>(0, 3) = centroid;
  f.eigenvalues << ev[2], ev[1], ev[0];
  for (int a = 0; a < 3; ++a) {
    if (signs[a] < 0) {
      const double l = lo[a];
      lo[a] = -hi[a];
      hi[a] = -l;
    }
  }
  f.extents = hi - lo;
  f.box_center = 0.5 * (hi + lo);
  f.num_points = static_cast<int>(n);
  return f;
}

}  // namespace catmanip::perception
