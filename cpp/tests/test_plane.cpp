// SPDX-License-Identifier: BSD-3-Clause
// fit_plane(): known planes with noise and outliers, determinism, axis constraint, failure modes.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "catmanip/perception/plane.hpp"
#include "test_helpers.hpp"

namespace {

using catmanip::perception::fit_plane;
using catmanip::perception::PlaneFit;
using catmanip::perception::PlaneFitParams;
using catmanip::test::angle_deg;
using catmanip::test::kNaN;
using catmanip::test::Points;
using catmanip::test::view;

struct SyntheticPlane {
  Points points;
  std::vector<int> kind;       ///< 1 plane point, 0 outlier, -1 NaN
  Eigen::Vector4d truth;       ///< oriented toward the origin, d > 0
  long expected_inliers = 0;   ///< points within the threshold of the true plane
};

/// `n_plane` points on the plane through `centre` with normal `normal` (any sign) over a 1 m square with
/// gaussian noise `sigma` along the normal, plus `n_out` outliers uniform in a 1 x 1 x 0.6 m slab around
/// it and `n_nan` NaN rows, shuffled.
SyntheticPlane make_plane(const Eigen::Vector3d& normal, const Eigen::Vector3d& centre, long n_plane, long n_out,
                          long n_nan, double sigma, unsigned seed, double threshold = 0.01) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(-0.5, 0.5), slab(-0.3, 0.3);
  std::normal_distribution<double> g(0.0, sigma);
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
  SyntheticPlane s;
  std::vector<std::pair<Eigen::Vector3d, int>> rows;
  for (long i = 0; i < n_plane; ++i) rows.emplace_back(centre + uni(rng) * e1 + uni(rng) * e2 + g(rng) * n, 1);
  for (long i = 0; i < n_out; ++i) rows.emplace_back(centre + uni(rng) * e1 + uni(rng) * e2 + slab(rng) * n, 0);
  for (long i = 0; i < n_nan; ++i) rows.emplace_back(Eigen::Vector3d::Constant(kNaN), -1);
  std::shuffle(rows.begin(), rows.end(), rng);
  s.points.resize(static_cast<long>(rows.size()), 3);
  double d = -n.dot(centre);
  s.truth << n, d;
  if (d < 0) s.truth = -s.truth;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    s.points.row(static_cast<long>(i)) = rows[i].first.cast<float>().transpose();
    s.kind.push_back(rows[i].second);
    if (rows[i].second >= 0) {
      const Eigen::Vector3d p = s.points.row(static_cast<long>(i)).cast<double>().transpose();
      if (std::fabs(s.truth.head<3>().dot(p) + s.truth[3]) <= threshold) ++s.expected_inliers;
    }
  }
  return s;
}

void expect_plane_recovered(const SyntheticPlane& s, const PlaneFit& fit, const char* what) {
  SCOPED_TRACE(what);
  const Eigen::Vector4d& c = fit.coefficients;
  EXPECT_NEAR(c.head<3>().norm(), 1.0, 1e-9);
  EXPECT_GT(c[3], 0.0);  // oriented toward the sensor at the origin
  EXPECT_LT(angle_deg(c.head<3>(), s.truth.head<3>()), 1.0);
  EXPECT_NEAR(c[3], s.truth[3], 0.002);
  // The mask agrees with the count, excludes NaN rows and holds (nearly) all plane points.
  ASSERT_EQ(fit.inliers.size(), static_cast<std::size_t>(s.points.rows()));
  long sum = 0, plane_pts = 0, plane_in = 0;
  for (std::size_t i = 0; i < fit.inliers.size(); ++i) {
    ASSERT_LE(fit.inliers[i], 1);
    sum += fit.inliers[i];
    if (s.kind[i] < 0) {
      EXPECT_EQ(fit.inliers[i], 0) << "NaN row " << i << " marked as inlier";
    }
    if (s.kind[i] == 1) {
      ++plane_pts;
      plane_in += fit.inliers[i];
    }
  }
  EXPECT_EQ(sum, fit.num_inliers);
  EXPECT_GE(plane_in, plane_pts - plane_pts / 1000);
  EXPECT_NEAR(static_cast<double>(fit.num_inliers), static_cast<double>(s.expected_inliers),
              0.003 * static_cast<double>(s.points.rows()));
  EXPECT_GT(fit.rms, 0.0015);
  EXPECT_LT(fit.rms, 0.0035);
}

TEST(Plane, RecoversKnownPlanesWithNoiseAndOutliers) {
  struct Case {
    Eigen::Vector3d normal, centre;
  };
  std::mt19937 rng(42);
  const Eigen::Matrix3d R = catmanip::test::random_rotation(rng);
  const std::vector<Case> cases = {
      {Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, 1.0)},           // wall seen head-on
      {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.1, -0.1, 1.5)},       // same, normal given away from sensor
      {Eigen::Vector3d(0, -0.8, -0.6), Eigen::Vector3d(0, 0.4, 0.9)},    // table seen from above
      {Eigen::Vector3d(0.3, -0.5, -0.81), Eigen::Vector3d(-0.2, 0.3, 0.8)},
      {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-0.7, 0.0, 0.5)},       // side wall
      {R.col(0), Eigen::Vector3d(0.1, 0.2, 1.2)},
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    // 7000 points: 4900 on the plane (sigma 2 mm), 2100 (30 %) outliers, plus 100 NaN rows.
    const SyntheticPlane s = make_plane(cases[k].normal, cases[k].centre, 4900, 2100, 100, 0.002, 100 + k);
    PlaneFitParams p;
    p.seed = 3;
    const PlaneFit fit = fit_plane(view(s.points), p);
    expect_plane_recovered(s, fit, ("case " + std::to_string(k)).c_str());
  }
}

TEST(Plane, SameSeedSameResult) {
  const SyntheticPlane s = make_plane(Eigen::Vector3d(0.2, -0.7, -0.6), Eigen::Vector3d(0, 0.3, 1.0), 4900, 2100,
                                      0, 0.002, 7);
  for (unsigned seed : {0u, 1u, 12345u}) {
    PlaneFitParams p;
    p.seed = seed;
    const PlaneFit a = fit_plane(view(s.points), p);
    const PlaneFit b = fit_plane(view(s.points), p);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(a.coefficients[i], b.coefficients[i]) << "seed " << seed;
    EXPECT_EQ(a.inliers, b.inliers);
    EXPECT_EQ(a.num_inliers, b.num_inliers);
    EXPECT_EQ(a.rms, b.rms);
    expect_plane_recovered(s, a, ("seed " + std::to_string(seed)).c_str());
  }
}

TEST(Plane, MaxSamplesSubsetStillRecoversPlane) {
  // 60000 points: RANSAC runs on a strided subset of 1000, inliers are marked on all of them.
  const SyntheticPlane s = make_plane(Eigen::Vector3d(0, -0.8, -0.6), Eigen::Vector3d(0, 0.4, 0.9), 42000, 18000,
                                      0, 0.002, 9);
  PlaneFitParams p;
  p.max_samples = 1000;
  const PlaneFit fit = fit_plane(view(s.points), p);
  expect_plane_recovered(s, fit, "strided");
}

TEST(Plane, AxisConstraintPicksThePerpendicularPlane) {
  // Floor y = 0.5 (6000 points) and wall z = 2 (3000 points) in the camera frame.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(-1.f, 1.f), uz(0.5f, 2.5f), uy(-0.5f, 0.5f);
  std::normal_distribution<float> g(0.f, 0.002f);
  Points pts(9000, 3);
  for (long i = 0; i < 6000; ++i) pts.row(i) << ux(rng), 0.5f + g(rng), uz(rng);
  for (long i = 6000; i < 9000; ++i) pts.row(i) << ux(rng), uy(rng), 2.0f + g(rng);
  const Eigen::Vector3d floor_n(0, -1, 0), wall_n(0, 0, -1);
  long near_floor = 0, near_wall = 0;  // points within the 1 cm threshold of each true plane
  for (long i = 0; i < pts.rows(); ++i) {
    near_floor += std::fabs(pts(i, 1) - 0.5f) <= 0.01f ? 1 : 0;
    near_wall += std::fabs(pts(i, 2) - 2.0f) <= 0.01f ? 1 : 0;
  }
  ASSERT_GT(near_wall, 3000);  // the floor crosses the wall's plane

  const PlaneFit free_fit = fit_plane(view(pts));
  EXPECT_LT(angle_deg(free_fit.coefficients.head<3>(), floor_n), 1.0);  // the dominant plane
  EXPECT_NEAR(free_fit.coefficients[3], 0.5, 0.002);
  EXPECT_NEAR(free_fit.num_inliers, near_floor, 10);

  PlaneFitParams p;
  p.axis = Eigen::Vector3d(0, 0, 1);  // the sign of the axis does not matter
  p.eps_angle = 0.1;
  const PlaneFit wall = fit_plane(view(pts), p);
  EXPECT_LT(angle_deg(wall.coefficients.head<3>(), wall_n), 1.0);
  EXPECT_NEAR(wall.coefficients[3], 2.0, 0.002);
  EXPECT_NEAR(wall.num_inliers, near_wall, 10);
  for (long i = 6000; i < 9000; ++i) EXPECT_EQ(wall.inliers[static_cast<std::size_t>(i)], 1);

  p.axis = Eigen::Vector3d(0, -2, 0);  // not normalised
  const PlaneFit floor = fit_plane(view(pts), p);
  EXPECT_LT(angle_deg(floor.coefficients.head<3>(), floor_n), 1.0);
  EXPECT_NEAR(floor.coefficients[3], 0.5, 0.002);
}

TEST(Plane, NoPlaneInARandomCubeThrowsRuntimeError) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  Points pts(3000, 3);
  for (long i = 0; i < pts.rows(); ++i) pts.row(i) << u(rng), u(rng), 1.5f + u(rng);
  PlaneFitParams p;
  p.min_inlier_fraction = 0.5;
  EXPECT_THROW(fit_plane(view(pts), p), std::runtime_error);
  try {
    fit_plane(view(pts), p);
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no plane"), std::string::npos) << e.what();
  }
  // With a low enough fraction some plane through the cube is accepted.
  p.min_inlier_fraction = 0.01;
  EXPECT_NO_THROW(fit_plane(view(pts), p));
}

TEST(Plane, TooFewFinitePointsAndBadParamsThrowInvalidArgument) {
  Points few(10, 3);
  few.setConstant(kNaN);
  few.row(3) << 0.f, 0.f, 1.f;
  few.row(7) << 1.f, 0.f, 1.f;
  EXPECT_THROW(fit_plane(view(few)), std::invalid_argument);
  Points empty(0, 3);
  EXPECT_THROW(fit_plane(view(empty)), std::invalid_argument);
  few.row(4) << 0.f, 1.f, 1.f;  // three finite points: a plane (possibly min_inliers-limited)
  PlaneFitParams loose;
  loose.min_inlier_fraction = 0.0;
  const PlaneFit three = fit_plane(view(few), loose);
  EXPECT_EQ(three.num_inliers, 3);
  EXPECT_LT(angle_deg(three.coefficients.head<3>(), Eigen::Vector3d(0, 0, -1)), 1e-3);
  EXPECT_NEAR(three.coefficients[3], 1.0, 1e-6);

  const SyntheticPlane s = make_plane(Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, 1), 500, 0, 0, 0.001, 1);
  std::vector<PlaneFitParams> bad(8);
  bad[0].distance_threshold = 0.0;
  bad[1].distance_threshold = std::nan("");
  bad[2].max_iterations = 0;
  bad[3].max_samples = 2;
  bad[4].min_inlier_fraction = 1.5;
  bad[5].min_inlier_fraction = -0.1;
  bad[6].axis = Eigen::Vector3d::Zero();
  bad[7].axis = Eigen::Vector3d::UnitZ();
  bad[7].eps_angle = 0.0;
  for (std::size_t k = 0; k < bad.size(); ++k) {
    EXPECT_THROW(fit_plane(view(s.points), bad[k]), std::invalid_argument) << "case " << k;
  }
}

}  // namespace
