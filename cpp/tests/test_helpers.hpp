// SPDX-License-Identifier: BSD-3-Clause
/// \file test_helpers.hpp
/// \brief Synthetic data shared by the perception tests: a ray-cast table scene seen by a pinhole camera,
/// reference statistics computed from the ray-cast hits, and small Eigen helpers.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "catmanip/perception/types.hpp"

namespace catmanip::test {

using perception::CameraIntrinsics;
using perception::Colors;
using perception::OrganizedCloud;
using perception::Plane;
using perception::Points;
using perception::PointsView;

inline PointsView view(const Points& p) { return PointsView(p.data(), p.rows(), 3); }

inline constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// 640x480 pinhole camera with fx = fy = 615 and the principal point at the image centre.
inline CameraIntrinsics pinhole_615() {
  CameraIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = 615.0;
  K.fy = 615.0;
  K.cx = 319.5;
  K.cy = 239.5;
  return K;
}

/// A box standing on the table (world frame: table z = 0, z up), rotated by `yaw` about the world z axis.
struct Box {
  Eigen::Vector2d center;  ///< centre of the footprint on the table, metres
  double yaw = 0.0;        ///< radians
  Eigen::Vector3d size;    ///< edge lengths along the box's own x, y, z, metres
  /// Rotation box -> world.
  Eigen::Matrix3d rotation() const { return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
  /// Centre of the box in the world frame.
  Eigen::Vector3d centre() const { return Eigen::Vector3d(center.x(), center.y(), 0.5 * size.z()); }
};

/// What the camera sees: an organized cloud plus, per pixel, which surface the ray hit.
struct RenderedScene {
  OrganizedCloud cloud;
  std::vector<int> hit;      ///< per pixel: -2 nothing, -1 table, k box k
  Plane plane;               ///< the table plane in the camera frame, normal toward the camera (d > 0)
  Eigen::Matrix3d R_cw;      ///< world -> camera rotation
  Eigen::Vector3d eye;       ///< camera centre in the world frame
};

/// Camera looking from `eye` at `target` (world frame, z up), OpenCV axes (x right, y down, z forward).
inline Eigen::Matrix3d look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  return R;
}

/// Ray parameter of the first intersection of o + t d (t > 0) with an oriented box, or +inf.
inline double ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Box& box) {
  const Eigen::Matrix3d R = box.rotation();
  const Eigen::Vector3d ol = R.transpose() * (o - box.centre());
  const Eigen::Vector3d dl = R.transpose() * d;
  const Eigen::Vector3d half = 0.5 * box.size;
  double t0 = -std::numeric_limits<double>::infinity(), t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(dl[a]) < 1e-15) {
      if (std::fabs(ol[a]) > half[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double ta = (-half[a] - ol[a]) / dl[a], tb = (half[a] - ol[a]) / dl[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t1 <= 0.0) return std::numeric_limits<double>::infinity();
  return t0 > 0.0 ? t0 : std::numeric_limits<double>::infinity();
}

/// Ray-casts a rectangular table [x0, x1] x [y0, y1] (world z = 0) with boxes on it, seen by a pinhole
/// camera at `eye` looking at `target`. Pixels that hit nothing are NaN. Points are the exact hit points
/// t * ((u - cx) / fx, (v - cy) / fy, 1) in the camera frame, rounded to float.
inline RenderedScene render_table_scene(const std::vector<Box>& boxes, const CameraIntrinsics& K = pinhole_615(),
                                        const Eigen::Vector3d& eye = Eigen::Vector3d(0.0, -0.55, 0.6),
                                        const Eigen::Vector3d& target = Eigen::Vector3d(0.0, 0.1, 0.0),
                                        const Eigen::Vector4d& table = Eigen::Vector4d(-0.5, 0.5, -0.35, 0.45)) {
  RenderedScene s;
  s.eye = eye;
  s.R_cw = look_at(eye, target);
  const Eigen::Matrix3d R_wc = s.R_cw.transpose();
  s.cloud.width = K.width;
  s.cloud.height = K.height;
  const long n = static_cast<long>(K.width) * K.height;
  s.cloud.points.resize(n, 3);
  s.hit.assign(static_cast<std::size_t>(n), -2);
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const long i = static_cast<long>(v) * K.width + u;
      const Eigen::Vector3d dc((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const Eigen::Vector3d dw = R_wc * dc;
      double best = std::numeric_limits<double>::infinity();
      int what = -2;
      if (dw.z() < 0.0) {
        const double t = -eye.z() / dw.z();
        const Eigen::Vector3d p = eye + t * dw;
        if (p.x() >= table[0] && p.x() <= table[1] && p.y() >= table[2] && p.y() <= table[3]) {
          best = t;
          what = -1;
        }
      }
      for (std::size_t k = 0; k < boxes.size(); ++k) {
        const double t = ray_box(eye, dw, boxes[k]);
        if (t < best) {
          best = t;
          what = static_cast<int>(k);
        }
      }
      s.hit[static_cast<std::size_t>(i)] = what;
      if (what == -2) {
        s.cloud.points.row(i).setConstant(kNaN);
      } else {
        s.cloud.points.row(i) = (best * dc).cast<float>().transpose();
      }
    }
  }
  // Table plane z_w = 0 in the camera frame: n_c = R_cw e_z, d = e_z . eye (> 0 for a camera above it).
  s.plane.head<3>() = s.R_cw * Eigen::Vector3d::UnitZ();
  s.plane[3] = eye.z();
  return s;
}

/// The three boxes of the standard test scene, well apart from each other.
inline std::vector<Box> three_boxes() {
  return {
      Box{Eigen::Vector2d(-0.20, 0.00), 0.4, Eigen::Vector3d(0.08, 0.06, 0.15)},
      Box{Eigen::Vector2d(0.00, 0.20), -0.3, Eigen::Vector3d(0.12, 0.09, 0.06)},
      Box{Eigen::Vector2d(0.20, 0.02), 1.1, Eigen::Vector3d(0.06, 0.06, 0.10)},
  };
}

/// Height of a float point above `plane`, computed exactly like the library's candidate test (float).
inline float height_above(const Plane& plane, const float* q) {
  return static_cast<float>(plane[0]) * q[0] + static_cast<float>(plane[1]) * q[1] +
         static_cast<float>(plane[2]) * q[2] + static_cast<float>(plane[3]);
}

/// Pixels of box `k` that lie in the object band (min_height, max_height] above the table: the visible
/// surface of the box that a segmentation can see (the lowest `min_height` of each side is table clutter).
inline std::vector<long> visible_box_pixels(const RenderedScene& s, int k, double min_height = 0.01,
                                            double max_height = 1.0) {
  std::vector<long> out;
  for (long i = 0; i < static_cast<long>(s.hit.size()); ++i) {
    if (s.hit[static_cast<std::size_t>(i)] != k) continue;
    const float h = height_above(s.plane, s.cloud.points.data() + 3 * i);
    if (h > static_cast<float>(min_height) && h <= static_cast<float>(max_height)) out.push_back(i);
  }
  return out;
}

/// Mean (double) of the rows `idx` of `pts`.
template <typename Index>
Eigen::Vector3d mean_of(const Points& pts, const std::vector<Index>& idx) {
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto i : idx) m += pts.row(static_cast<long>(i)).template cast<double>().transpose();
  return m / static_cast<double>(idx.size());
}

/// Indices of the points with label `label`.
inline std::vector<long> with_label(const std::vector<std::int32_t>& labels, int label) {
  std::vector<long> out;
  for (long i = 0; i < static_cast<long>(labels.size()); ++i) {
    if (labels[static_cast<std::size_t>(i)] == label) out.push_back(i);
  }
  return out;
}

/// Number of finite rows.
inline long count_finite(const Points& p) {
  long c = 0;
  for (long i = 0; i < p.rows(); ++i) c += p.row(i).allFinite() ? 1 : 0;
  return c;
}

/// Angle in degrees between two directions.
inline double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

/// A random rotation from a seeded generator.
inline Eigen::Matrix3d random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  return q.normalized().toRotationMatrix();
}

/// Adds isotropic gaussian noise of standard deviation `sigma` metres.
inline Points add_noise(const Points& p, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.f, static_cast<float>(sigma));
  Points out = p;
  for (long i = 0; i < out.rows(); ++i) {
    for (int a = 0; a < 3; ++a) out(i, a) += g(rng);
  }
  return out;
}

/// Rows of `p` selected by `idx`.
template <typename Index>
Points take_rows(const Points& p, const std::vector<Index>& idx) {
  Points out(static_cast<long>(idx.size()), 3);
  for (std::size_t j = 0; j < idx.size(); ++j) out.row(static_cast<long>(j)) = p.row(static_cast<long>(idx[j]));
  return out;
}

/// Path of a file in the shared data folder.
inline std::string shared_data(const std::string& rel) {
#ifdef CATMANIP_SHARED_DATA
  return std::string(CATMANIP_SHARED_DATA) + "/" + rel;
#else
  return rel;
#endif
}

}  // namespace catmanip::test
