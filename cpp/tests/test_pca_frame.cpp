// SPDX-License-Identifier: BSD-3-Clause
// pca_frame(): analytic axes of boxes and cones, the documented sign rule, its stability, degenerate input.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "catmanip/perception/pca_frame.hpp"
#include "test_helpers.hpp"

namespace {

using catmanip::perception::pca_frame;
using catmanip::perception::PcaFrame;
using catmanip::perception::PcaParams;
using catmanip::test::Points;
using catmanip::test::view;

Eigen::Matrix3d axes(const PcaFrame& f) { return f.T_camera_object.block<3, 3>(0, 0); }
Eigen::Vector3d origin(const PcaFrame& f) { return f.T_camera_object.block<3, 1>(0, 3); }

void expect_proper_frame(const PcaFrame& f) {
  const Eigen::Matrix3d R = axes(f);
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
  EXPECT_EQ(f.T_camera_object.row(3), Eigen::RowVector4d(0, 0, 0, 1));
  EXPECT_GE(f.eigenvalues[0], f.eigenvalues[1]);
  EXPECT_GE(f.eigenvalues[1], f.eigenvalues[2]);
  EXPECT_GE(f.eigenvalues[2], 0.0);
}

/// Standardized third moment of the projections of `pts` on `axis` about their mean (reference, double).
double skewness(const Points& pts, const Eigen::Vector3d& axis) {
  const long n = pts.rows();
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (long i = 0; i < n; ++i) c += pts.row(i).cast<double>().transpose();
  c /= static_cast<double>(n);
  double m2 = 0, m3 = 0;
  for (long i = 0; i < n; ++i) {
    const double t = (pts.row(i).cast<double>().transpose() - c).dot(axis);
    m2 += t * t;
    m3 += t * t * t;
  }
  m2 /= static_cast<double>(n);
  m3 /= static_cast<double>(n);
  return m3 / std::pow(m2, 1.5);
}

/// The documented sign rule applied to an unsigned axis. `margin` is how far the deciding quantity is
/// from the threshold at which an earlier rule would have taken over or this one would have let go.
double rule_sign(const Eigen::Vector3d& axis, double skew, const Eigen::Vector3d& centroid, const PcaParams& p,
                 int& rule, double& margin) {
  margin = 1.0;
  if (p.up) {
    const double c = axis.dot(p.up->normalized());
    margin = std::min(margin, std::fabs(std::fabs(c) - p.up_threshold));
    if (std::fabs(c) >= p.up_threshold) {
      rule = 1;
      return c > 0 ? 1.0 : -1.0;
    }
  }
  margin = std::min(margin, std::fabs(std::fabs(skew) - p.skew_threshold));
  if (std::fabs(skew) >= p.skew_threshold) {
    rule = 2;
    return skew > 0 ? 1.0 : -1.0;
  }
  const double c = axis.dot(-centroid.normalized());
  margin = std::min(margin, std::fabs(std::fabs(c) - p.view_threshold));
  if (std::fabs(c) >= p.view_threshold) {
    rule = 3;
    return c > 0 ? 1.0 : -1.0;
  }
  rule = 4;
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(axis[a]) > 1e-6) {
      margin = std::min(margin, std::fabs(axis[a]));
      return axis[a] > 0 ? 1.0 : -1.0;
    }
  }
  return 1.0;
}

/// Points on the surface of a box with edges `size` (sorted decreasing), on a grid of spacing `h` per face,
/// rotated by R and centred at c. The grid is symmetric, so the PCA axes are exactly R's columns.
Points box_surface(const Eigen::Vector3d& size, const Eigen::Matrix3d& R, const Eigen::Vector3d& c, double h = 0.01) {
  std::vector<Eigen::Vector3d> local;
  const Eigen::Vector3d half = 0.5 * size;
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, d = (a + 2) % 3;
    const int nb = static_cast<int>(std::lround(size[b] / h)), nd = static_cast<int>(std::lround(size[d] / h));
    for (int s = -1; s <= 1; s += 2) {
      for (int i = 0; i <= nb; ++i) {
        for (int j = 0; j <= nd; ++j) {
          Eigen::Vector3d p;
          p[a] = s * half[a];
          p[b] = -half[b] + size[b] * i / nb;
          p[d] = -half[d] + size[d] * j / nd;
          local.push_back(p);
        }
      }
    }
  }
  Points out(static_cast<long>(local.size()), 3);
  for (std::size_t i = 0; i < local.size(); ++i) {
    out.row(static_cast<long>(i)) = (R * local[i] + c).cast<float>().transpose();
  }
  return out;
}

/// Points on the lateral surface of a cone, uniform by area: apex `apex`, axis `a` from the apex toward the
/// base, height h, base radius r.
Points cone_surface(const Eigen::Vector3d& apex, const Eigen::Vector3d& a, double h, double r, long n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d ax = a.normalized(), e1 = ax.unitOrthogonal(), e2 = ax.cross(e1);
  Points out(n, 3);
  for (long i = 0; i < n; ++i) {
    const double t = h * std::sqrt(u(rng));  // density grows linearly away from the apex
    const double phi = 2.0 * M_PI * u(rng);
    const Eigen::Vector3d p = apex + t * ax + (r * t / h) * (std::cos(phi) * e1 + std::sin(phi) * e2);
    out.row(i) = p.cast<float>().transpose();
  }
  return out;
}

Points shuffled(const Points& p, unsigned seed) {
  std::vector<long> idx(static_cast<std::size_t>(p.rows()));
  std::iota(idx.begin(), idx.end(), 0L);
  std::mt19937 rng(seed);
  std::shuffle(idx.begin(), idx.end(), rng);
  return catmanip::test::take_rows(p, idx);
}

void expect_identical_frames(const PcaFrame& a, const PcaFrame& b, double tol = 1e-9) {
  EXPECT_LT((a.T_camera_object - b.T_camera_object).cwiseAbs().maxCoeff(), tol);
  EXPECT_LT((a.extents - b.extents).cwiseAbs().maxCoeff(), tol);
  EXPECT_LT((a.eigenvalues - b.eigenvalues).cwiseAbs().maxCoeff(), tol);
  EXPECT_EQ(a.num_points, b.num_points);
}

TEST(Pca, BoxSurfaceAxesExtentsAndSignRule) {
  const Eigen::Vector3d size(0.30, 0.20, 0.10);
  std::mt19937 rng(2024);
  int tested = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const Eigen::Matrix3d R = catmanip::test::random_rotation(rng);
    const Eigen::Vector3d c(0.15 * std::sin(trial), -0.1 + 0.02 * trial, 0.7 + 0.05 * trial);
    const Points pts = box_surface(size, R, c);
    const PcaParams params;
    // Expected signs by the documented rule (a symmetric surface has no skewness).
    Eigen::Matrix3d want = R;
    bool clear = true;
    for (int k = 0; k < 2; ++k) {
      int rule = 0;
      double margin = 0;
      want.col(k) *= rule_sign(R.col(k), 0.0, c, params, rule, margin);
      clear = clear && margin > 0.02;
    }
    want.col(2) = want.col(0).cross(want.col(1));
    if (!clear) continue;  // too close to a threshold for float input: not a known answer
    ++tested;
    SCOPED_TRACE("trial " + std::to_string(trial));
    const PcaFrame f = pca_frame(view(pts), params);
    expect_proper_frame(f);
    EXPECT_LT((axes(f) - want).cwiseAbs().maxCoeff(), 1e-5) << axes(f) << "\nvs\n" << want;
    EXPECT_LT((origin(f) - c).norm(), 1e-6);
    EXPECT_LT((f.extents - size).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_LT(f.box_center.cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_EQ(f.num_points, pts.rows());
    for (int k = 0; k < 3; ++k) {  // reference: the variance of the points along the analytic axis
      double var = 0;
      for (long i = 0; i < pts.rows(); ++i) {
        var += std::pow((pts.row(i).cast<double>().transpose() - c).dot(R.col(k)), 2);
      }
      var /= static_cast<double>(pts.rows());
      EXPECT_NEAR(f.eigenvalues[k], var, 1e-5 * var);
    }
    // Sign and values do not depend on the order of the points.
    expect_identical_frames(pca_frame(view(shuffled(pts, 7 + trial)), params), f);
  }
  EXPECT_GE(tested, 6);
}

TEST(Pca, UpDecidesBeforeTheViewDirection) {
  // Box axes: x = sensor x, y tilted 30 degrees from "up" (-y in camera coordinates) toward the sensor's
  // far side, so that "up" and "toward the sensor" disagree about y.
  const double th = 30.0 * M_PI / 180.0;
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(1, 0, 0);
  R.col(1) = Eigen::Vector3d(0, -std::cos(th), std::sin(th));
  R.col(2) = R.col(0).cross(R.col(1));
  const Eigen::Vector3d c(0.0, 0.0, 1.0);
  const Points pts = box_surface(Eigen::Vector3d(0.30, 0.20, 0.10), R, c);

  PcaParams with_up;
  with_up.up = Eigen::Vector3d(0, -2, 0);  // not normalised on purpose
  const PcaFrame up = pca_frame(view(pts), with_up);
  expect_proper_frame(up);
  EXPECT_GT(axes(up).col(0).dot(Eigen::Vector3d(1, 0, 0)), 1 - 1e-6);     // rule 4: +sensor x
  EXPECT_GT(axes(up).col(1).dot(R.col(1)), 1 - 1e-6);                     // rule 1: y . up = +0.87
  EXPECT_GT(axes(up).col(2).dot(R.col(2)), 1 - 1e-6);

  const PcaFrame view_only = pca_frame(view(pts));
  expect_proper_frame(view_only);
  EXPECT_GT(axes(view_only).col(0).dot(Eigen::Vector3d(1, 0, 0)), 1 - 1e-6);
  EXPECT_GT(axes(view_only).col(1).dot(-R.col(1)), 1 - 1e-6);             // rule 3: toward the sensor
  EXPECT_GT(axes(view_only).col(2).dot(-R.col(2)), 1 - 1e-6);
}

TEST(Pca, ConeAxisPointsToTheApexAndIsStable) {
  std::mt19937 rng(77);
  for (int trial = 0; trial < 5; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Eigen::Matrix3d R = catmanip::test::random_rotation(rng);
    const Eigen::Vector3d apex(0.05 * trial - 0.1, 0.03, 0.8);
    const Eigen::Vector3d to_base = R.col(0);
    const double h = 0.25, r = 0.04;
    const Points pts = cone_surface(apex, to_base, h, r, 6000, 300 + trial);
    const PcaFrame f = pca_frame(view(pts));
    expect_proper_frame(f);
    const Eigen::Vector3d x = axes(f).col(0);
    EXPECT_GT(x.dot(-to_base), 0.999);  // toward the apex, whatever the view direction says
    EXPECT_GT(skewness(pts, x), 0.5);    // the tail toward the apex: analytic 2*sqrt(2)/5 = 0.566
    EXPECT_NEAR(f.extents[0], h, 0.005);
    EXPECT_NEAR(f.eigenvalues[0], h * h / 18, 0.1 * h * h / 18);        // Var of t with density 2t/h^2
    EXPECT_NEAR(f.eigenvalues[1], r * r / 4, 0.1 * r * r / 4);
    // Mean at 2/3 of the height from the apex.
    EXPECT_LT((origin(f) - (apex + 2.0 / 3.0 * h * to_base)).norm(), 0.003);
    expect_identical_frames(pca_frame(view(shuffled(pts, 5))), f);
    for (unsigned s = 0; s < 4; ++s) {
      const PcaFrame g = pca_frame(view(catmanip::test::add_noise(pts, 0.001, 40 + s)));
      EXPECT_GT(axes(g).col(0).dot(x), 0.99);
      EXPECT_NEAR(axes(g).determinant(), 1.0, 1e-9);
    }
  }
}

TEST(Pca, BoxSeenFromACameraIsStableUnderShuffleAndNoise) {
  const auto scene = catmanip::test::render_table_scene(catmanip::test::three_boxes());
  const Eigen::Vector3d up = scene.plane.head<3>();
  for (int k = 0; k < 3; ++k) {
    const std::vector<long> idx = catmanip::test::visible_box_pixels(scene, k);
    const Points pts = catmanip::test::take_rows(scene.cloud.points, idx);
    for (int use_up = 0; use_up < 2; ++use_up) {
      SCOPED_TRACE("box " + std::to_string(k) + (use_up ? " with up" : " without up"));
      PcaParams params;
      if (use_up) params.up = up;
      const PcaFrame f = pca_frame(view(pts), params);
      expect_proper_frame(f);
      EXPECT_LT((origin(f) - catmanip::test::mean_of(scene.cloud.points, idx)).norm(), 1e-6);
      // The signs follow the documented rule, evaluated on the frame's own (unsigned) axes.
      for (int a = 0; a < 2; ++a) {
        const Eigen::Vector3d axis = axes(f).col(a);
        int rule = 0;
        double margin = 0;
        const double s = rule_sign(axis, skewness(pts, axis), origin(f), params, rule, margin);
        EXPECT_EQ(s, 1.0) << "axis " << a << " decided by rule " << rule << " (margin " << margin << ")";
        EXPECT_GT(margin, 0.02) << "axis " << a << " rule " << rule << ": too close to a threshold";
      }
      expect_identical_frames(pca_frame(view(shuffled(pts, 11)), params), f);
      for (unsigned s = 0; s < 5; ++s) {
        const PcaFrame g = pca_frame(view(catmanip::test::add_noise(pts, 0.001, 90 + s)), params);
        for (int a = 0; a < 3; ++a) {
          EXPECT_GT(axes(g).col(a).dot(axes(f).col(a)), 0.99) << "axis " << a << " noise seed " << s;
        }
      }
    }
  }
  // The tall box's long axis is the vertical, and with `up` it points up.
  const Points tall = catmanip::test::take_rows(scene.cloud.points, catmanip::test::visible_box_pixels(scene, 0));
  PcaParams params;
  params.up = up;
  const PcaFrame f = pca_frame(view(tall), params);
  EXPECT_GT(std::fabs(axes(f).col(0).dot(up)), 0.95);
}

TEST(Pca, DegenerateInputThrows) {
  Points two(2, 3);
  two << 0, 0, 1, 1, 0, 1;
  EXPECT_THROW(pca_frame(view(two)), std::invalid_argument);
  Points line(100, 3);
  for (long i = 0; i < line.rows(); ++i) line.row(i) << 0.01f * i, 0.02f * i, 1.f + 0.03f * i;
  EXPECT_THROW(pca_frame(view(line)), std::invalid_argument);
  const Points same = Points::Constant(20, 3, 0.5f);
  EXPECT_THROW(pca_frame(view(same)), std::invalid_argument);
  Points nan_pt = catmanip::test::add_noise(same, 0.01, 1);
  EXPECT_NO_THROW(pca_frame(view(nan_pt)));
  nan_pt(3, 2) = catmanip::test::kNaN;
  EXPECT_THROW(pca_frame(view(nan_pt)), std::invalid_argument);
  const Points ok = catmanip::test::add_noise(same, 0.01, 2);
  PcaParams bad;
  bad.skew_threshold = 0.0;
  EXPECT_THROW(pca_frame(view(ok), bad), std::invalid_argument);
  bad = PcaParams{};
  bad.up_threshold = 1.5;
  EXPECT_THROW(pca_frame(view(ok), bad), std::invalid_argument);
  bad = PcaParams{};
  bad.view_threshold = 0.0;
  EXPECT_THROW(pca_frame(view(ok), bad), std::invalid_argument);
  bad = PcaParams{};
  bad.up = Eigen::Vector3d::Zero();
  EXPECT_THROW(pca_frame(view(ok), bad), std::invalid_argument);
  // Three non-collinear points are enough.
  Points tri(3, 3);
  tri << 0, 0, 1, 0.1f, 0, 1, 0, 0.05f, 1;
  const PcaFrame f = pca_frame(view(tri));
  expect_proper_frame(f);
  EXPECT_EQ(f.num_points, 3);
}

}  // namespace

namespace {

TEST(Pca, ReferenceAxesKeepATrackedBarFromFlipping) {
  // A bar in the image plane, rotated through 180 degrees in 15-degree steps: rule 4 (sensor x) alone
  // flips its axis half-way, the reference (the previous frame's axes) keeps the sense it started with.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> along(-0.1f, 0.1f), across(-0.01f, 0.01f);
  Points bar(2000, 3);
  for (long i = 0; i < bar.rows(); ++i) bar.row(i) << along(rng), across(rng), across(rng);
  PcaParams params;
  Eigen::Vector3d last_free_x = Eigen::Vector3d::Zero(), last_dir = Eigen::Vector3d::Zero();
  for (int step = 0; step <= 12; ++step) {
    const double a = step * M_PI / 12.0;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Points pts(bar.rows(), 3);
    for (long i = 0; i < bar.rows(); ++i) {
      pts.row(i) = (R * bar.row(i).transpose().cast<double>() + Eigen::Vector3d(0, 0, 1)).cast<float>().transpose();
    }
    const PcaFrame tracked = pca_frame(view(pts), params);
    const Eigen::Vector3d x = tracked.T_camera_object.block<3, 1>(0, 0);
    EXPECT_GT(x.dot(R.col(0)), 0.99) << "step " << step;
    params.reference_axes = tracked.T_camera_object.block<3, 3>(0, 0);
    last_free_x = pca_frame(view(pts)).T_camera_object.block<3, 1>(0, 0);
    last_dir = R.col(0);
  }
  EXPECT_LT(last_free_x.dot(last_dir), -0.99);  // without the reference the last frame is flipped
  params.reference_axes = 2.0 * Eigen::Matrix3d::Identity();
  EXPECT_THROW(pca_frame(view(bar), params), std::invalid_argument);
}

}  // namespace
