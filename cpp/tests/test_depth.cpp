// SPDX-License-Identifier: BSD-3-Clause
// Known-answer tests of depth_to_cloud(): analytic back-projection of planes, invalid pixels, scales.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "catmanip/perception/depth.hpp"
#include "test_helpers.hpp"

namespace {

using catmanip::perception::CameraIntrinsics;
using catmanip::perception::depth_to_cloud;
using catmanip::perception::OrganizedCloud;

/// Off-centre principal point and fx != fy, so that a swapped u/v or fx/fy shows.
CameraIntrinsics asymmetric_intrinsics() {
  CameraIntrinsics K;
  K.width = 64;
  K.height = 48;
  K.fx = 600.0;
  K.fy = 550.0;
  K.cx = 30.25;
  K.cy = 20.75;
  return K;
}

bool row_is_nan(const OrganizedCloud& c, long i) {
  return std::isnan(c.points(i, 0)) && std::isnan(c.points(i, 1)) && std::isnan(c.points(i, 2));
}

TEST(Depth, ConstantPlaneHeadOnBackProjectsToAnalyticPoints) {
  const CameraIntrinsics K = asymmetric_intrinsics();
  const std::vector<float> depth(static_cast<std::size_t>(K.width * K.height), 1.0f);
  const OrganizedCloud c = depth_to_cloud(depth.data(), K, 1.0);
  ASSERT_EQ(c.width, K.width);
  ASSERT_EQ(c.height, K.height);
  ASSERT_EQ(c.points.rows(), static_cast<long>(K.width) * K.height);
  EXPECT_FALSE(c.has_colors());
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const long i = static_cast<long>(v) * K.width + u;
      EXPECT_NEAR(c.points(i, 0), (u - K.cx) / K.fx, 1e-7) << "u=" << u << " v=" << v;
      EXPECT_NEAR(c.points(i, 1), (v - K.cy) / K.fy, 1e-7) << "u=" << u << " v=" << v;
      EXPECT_EQ(c.points(i, 2), 1.0f);
    }
  }
  // Corners explicitly: pixel (0, 0) is up-left of the principal point, (W-1, H-1) down-right.
  EXPECT_LT(c.points(0, 0), 0.f);
  EXPECT_LT(c.points(0, 1), 0.f);
  const long last = c.points.rows() - 1;
  EXPECT_GT(c.points(last, 0), 0.f);
  EXPECT_GT(c.points(last, 1), 0.f);
}

TEST(Depth, TiltedPlaneBackProjectsOntoThePlane) {
  // Plane z = z0 + a x + b y. A ray (xr, yr, 1) t meets it at t = z0 / (1 - a xr - b yr).
  const CameraIntrinsics K = asymmetric_intrinsics();
  const double z0 = 0.8, a = 0.4, b = -0.25;
  std::vector<float> depth(static_cast<std::size_t>(K.width * K.height));
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const double xr = (u - K.cx) / K.fx, yr = (v - K.cy) / K.fy;
      depth[static_cast<std::size_t>(v * K.width + u)] = static_cast<float>(z0 / (1.0 - a * xr - b * yr));
    }
  }
  const OrganizedCloud c = depth_to_cloud(depth.data(), K, 1.0);
  double worst = 0.0;
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const long i = static_cast<long>(v) * K.width + u;
      const double xr = (u - K.cx) / K.fx, yr = (v - K.cy) / K.fy;
      const double t = z0 / (1.0 - a * xr - b * yr);
      EXPECT_NEAR(c.points(i, 0), xr * t, 1e-6);
      EXPECT_NEAR(c.points(i, 1), yr * t, 1e-6);
      EXPECT_NEAR(c.points(i, 2), t, 1e-6);
      const double x = c.points(i, 0), y = c.points(i, 1), z = c.points(i, 2);
      worst = std::max(worst, std::fabs(z - (z0 + a * x + b * y)));
    }
  }
  EXPECT_LT(worst, 1e-6);  // every point lies on the plane
}

TEST(Depth, InvalidPixelsAreNaN) {
  const CameraIntrinsics K = asymmetric_intrinsics();
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  std::vector<float> depth(static_cast<std::size_t>(K.width * K.height), 1.0f);
  // 0, negative, NaN, +inf, -inf, below min_depth, above max_depth: all "no measurement".
  const std::vector<std::pair<long, float>> bad = {{0, 0.0f},     {5, -1.0f},   {17, nan},  {100, inf},
                                                   {101, -inf},   {200, 0.29f}, {300, 2.51f}};
  for (const auto& [i, z] : bad) depth[static_cast<std::size_t>(i)] = z;
  depth[400] = 0.3f;   // == min_depth: valid
  depth[401] = 2.5f;   // == max_depth: valid
  const OrganizedCloud c = depth_to_cloud(depth.data(), K, 1.0, 0.3, 2.5);
  long nans = 0;
  for (long i = 0; i < c.points.rows(); ++i) nans += row_is_nan(c, i) ? 1 : 0;
  EXPECT_EQ(nans, static_cast<long>(bad.size()));
  for (const auto& [i, z] : bad) EXPECT_TRUE(row_is_nan(c, i)) << "pixel " << i << " depth " << z;
  EXPECT_FLOAT_EQ(c.points(400, 2), 0.3f);
  EXPECT_FLOAT_EQ(c.points(401, 2), 2.5f);
  EXPECT_EQ(c.points(1, 2), 1.0f);
}

TEST(Depth, Uint16MillimetresEqualFloatMetres) {
  const CameraIntrinsics K = asymmetric_intrinsics();
  const long n = static_cast<long>(K.width) * K.height;
  std::vector<std::uint16_t> mm(static_cast<std::size_t>(n));
  std::vector<float> mm_f(static_cast<std::size_t>(n)), metres(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) {
    const auto d = static_cast<std::uint16_t>(i % 7 == 0 ? 0 : 250 + (i * 37) % 3000);  // 0 = no data
    mm[static_cast<std::size_t>(i)] = d;
    mm_f[static_cast<std::size_t>(i)] = static_cast<float>(d);
    metres[static_cast<std::size_t>(i)] = static_cast<float>(d / 1000.0);
  }
  // Range bounds half a millimetre off the sample values (exact bounds: see RangeBoundsAreInclusive...).
  const OrganizedCloud a = depth_to_cloud(mm.data(), K, 1000.0, 0.2995, 3.0005);
  const OrganizedCloud b = depth_to_cloud(mm_f.data(), K, 1000.0, 0.2995, 3.0005);
  const OrganizedCloud c = depth_to_cloud(metres.data(), K, 1.0, 0.2995, 3.0005);
  long valid = 0;
  for (long i = 0; i < n; ++i) {
    const std::uint16_t d = mm[static_cast<std::size_t>(i)];
    const bool expect_valid = d >= 300 && d <= 3000;
    ASSERT_EQ(!row_is_nan(a, i), expect_valid) << "pixel " << i << " depth " << d;
    ASSERT_EQ(row_is_nan(a, i), row_is_nan(b, i));
    ASSERT_EQ(row_is_nan(a, i), row_is_nan(c, i));
    if (!expect_valid) continue;
    ++valid;
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(a.points(i, k), b.points(i, k));                      // same code path: bitwise
      EXPECT_NEAR(a.points(i, k), c.points(i, k), 1e-6 * d / 1000.0);  // metres: within float rounding
    }
    EXPECT_NEAR(a.points(i, 2), d / 1000.0, 1e-6);
  }
  EXPECT_GT(valid, n / 2);
}

// Known library bug (see the test report): the uint16 path multiplies by float(1 / depth_scale), so
// 3000 mm becomes 3.0000002 m and is rejected by max_depth = 3.0, although 3000 mm is exactly 3 m.
TEST(Depth, RangeBoundsAreInclusiveInDepthUnits) {
  CameraIntrinsics K = asymmetric_intrinsics();
  K.width = 4;
  K.height = 1;
  const std::uint16_t mm[4] = {300, 3000, 299, 3001};
  const OrganizedCloud c = depth_to_cloud(mm, K, 1000.0, 0.3, 3.0);
  EXPECT_FALSE(row_is_nan(c, 0));
  EXPECT_FALSE(row_is_nan(c, 1)) << "3000 mm with max_depth 3.0 m";
  EXPECT_TRUE(row_is_nan(c, 2));
  EXPECT_TRUE(row_is_nan(c, 3));
  EXPECT_EQ(c.points(1, 2), 3.0f);
  // Every millimetre value converts to the float nearest to mm / 1000.
  std::vector<std::uint16_t> all(65535);
  for (int d = 1; d <= 65535; ++d) all[static_cast<std::size_t>(d - 1)] = static_cast<std::uint16_t>(d);
  CameraIntrinsics L = K;
  L.width = 65535;
  const OrganizedCloud e = depth_to_cloud(all.data(), L, 1000.0);
  long off = 0;
  for (int d = 1; d <= 65535; ++d) off += e.points(d - 1, 2) != static_cast<float>(d / 1000.0) ? 1 : 0;
  EXPECT_EQ(off, 0) << "millimetre values not converted to the nearest float";
}

TEST(Depth, InvalidIntrinsicsAndRangesThrow) {
  const CameraIntrinsics good = asymmetric_intrinsics();
  const std::vector<float> depth(static_cast<std::size_t>(good.width * good.height), 1.0f);
  const std::vector<std::uint16_t> depth16(static_cast<std::size_t>(good.width * good.height), 1000);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  std::vector<CameraIntrinsics> bad;
  for (int k = 0; k < 9; ++k) bad.push_back(good);
  bad[0].width = 0;
  bad[1].height = -3;
  bad[2].fx = 0.0;
  bad[3].fy = -615.0;
  bad[4].fx = nan;
  bad[5].fy = inf;
  bad[6].cx = nan;
  bad[7].cy = inf;
  bad[8] = CameraIntrinsics{};  // default: all zero
  for (std::size_t k = 0; k < bad.size(); ++k) {
    EXPECT_THROW(bad[k].validate(), std::invalid_argument) << "case " << k;
    EXPECT_THROW(depth_to_cloud(depth.data(), bad[k], 1.0), std::invalid_argument) << "case " << k;
    EXPECT_THROW(depth_to_cloud(depth16.data(), bad[k], 1000.0), std::invalid_argument) << "case " << k;
  }
  EXPECT_NO_THROW(good.validate());
  EXPECT_NO_THROW(good.check_image_size(good.width, good.height));
  EXPECT_THROW(good.check_image_size(good.height, good.width), std::invalid_argument);  // transposed
  EXPECT_THROW(good.check_image_size(good.width + 1, good.height), std::invalid_argument);
  EXPECT_THROW(depth_to_cloud(depth.data(), good, 0.0), std::invalid_argument);
  EXPECT_THROW(depth_to_cloud(depth.data(), good, -1.0), std::invalid_argument);
  EXPECT_THROW(depth_to_cloud(depth.data(), good, nan), std::invalid_argument);
  EXPECT_THROW(depth_to_cloud(depth16.data(), good, inf), std::invalid_argument);
  EXPECT_THROW(depth_to_cloud(depth.data(), good, 1.0, -0.1, 2.0), std::invalid_argument);
  EXPECT_THROW(depth_to_cloud(depth.data(), good, 1.0, 2.0, 2.0), std::invalid_argument);
  EXPECT_THROW(depth_to_cloud(depth.data(), good, 1.0, 2.0, 1.0), std::invalid_argument);
  EXPECT_THROW(depth_to_cloud(depth.data(), good, 1.0, nan, 1.0), std::invalid_argument);
}

TEST(Depth, FullSizeCameraMatchesRayCastTable) {
  // Back-projecting the z of a ray-cast scene gives the ray-cast points back.
  const auto scene = catmanip::test::render_table_scene(catmanip::test::three_boxes());
  const CameraIntrinsics K = catmanip::test::pinhole_615();
  const long n = scene.cloud.points.rows();
  std::vector<float> z(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) z[static_cast<std::size_t>(i)] = scene.cloud.points(i, 2);  // NaN stays NaN
  const OrganizedCloud c = depth_to_cloud(z.data(), K, 1.0);
  long finite = 0;
  for (long i = 0; i < n; ++i) {
    const bool valid = std::isfinite(scene.cloud.points(i, 2));
    ASSERT_EQ(valid, !row_is_nan(c, i));
    if (!valid) continue;
    ++finite;
    EXPECT_NEAR(c.points(i, 0), scene.cloud.points(i, 0), 2e-6);
    EXPECT_NEAR(c.points(i, 1), scene.cloud.points(i, 1), 2e-6);
    EXPECT_EQ(c.points(i, 2), scene.cloud.points(i, 2));
  }
  EXPECT_EQ(finite, catmanip::test::count_finite(scene.cloud.points));
}

}  // namespace
