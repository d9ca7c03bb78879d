// SPDX-License-Identifier: BSD-3-Clause
// voxel_grid(): known points in known voxels give exact centroids and mean colours, in first-seen order.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "catmanip/perception/voxel_grid.hpp"
#include "test_helpers.hpp"

namespace {

using catmanip::perception::ColorsView;
using catmanip::perception::voxel_grid;
using catmanip::perception::VoxelGridResult;
using catmanip::test::Colors;
using catmanip::test::kNaN;
using catmanip::test::Points;
using catmanip::test::view;

ColorsView cview(const Colors& c) { return ColorsView(c.data(), c.rows(), 3); }

TEST(VoxelGrid, KnownPointsGiveExactCentroidsAndColours) {
  // leaf 0.1 m; voxel keys in brackets. Points avoid voxel borders.
  Points p(9, 3);
  p << 0.01f, 0.02f, 0.03f,     // [0 0 0]
      0.31f, 0.02f, 0.05f,      // [3 0 0]
      0.05f, 0.06f, 0.07f,      // [0 0 0]
      kNaN, kNaN, kNaN,         // skipped
      -0.05f, 0.02f, 0.03f,     // [-1 0 0]
      0.39f, 0.08f, 0.01f,      // [3 0 0]
      0.02f, 0.09f, 0.04f,      // [0 0 0]
      0.01f, kNaN, 0.02f,       // skipped (one coordinate is enough)
      -0.15f, -0.25f, 1.95f;    // [-2 -3 19]
  Colors c(9, 3);
  c << 10, 20, 30,  //
      200, 0, 255,  //
      11, 21, 200,  //
      255, 255, 255,  //
      1, 2, 3,  //
      101, 1, 254,  //
      12, 22, 31,  //
      255, 255, 255,  //
      7, 8, 9;
  const ColorsView cv = cview(c);
  const VoxelGridResult r = voxel_grid(view(p), &cv, 0.1);
  ASSERT_EQ(r.points.rows(), 4);  // first-appearance order: [0 0 0], [3 0 0], [-1 0 0], [-2 -3 19]
  ASSERT_EQ(r.colors.rows(), 4);
  auto mean = [&](std::initializer_list<int> rows, int a) {
    double s = 0;
    for (int i : rows) s += p(i, a);
    return static_cast<float>(s / static_cast<double>(rows.size()));
  };
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(r.points(0, a), mean({0, 2, 6}, a));
    EXPECT_EQ(r.points(1, a), mean({1, 5}, a));
    EXPECT_EQ(r.points(2, a), p(4, a));
    EXPECT_EQ(r.points(3, a), p(8, a));
  }
  // Mean colours, rounded half away from zero: (10+11+12)/3 = 11, (20+21+22)/3 = 21, (30+200+31)/3 = 87;
  // (200+101)/2 = 150.5 -> 151, (0+1)/2 = 0.5 -> 1, (255+254)/2 = 254.5 -> 255.
  EXPECT_EQ(r.colors.row(0), (Eigen::Matrix<std::uint8_t, 1, 3>(11, 21, 87)));
  EXPECT_EQ(r.colors.row(1), (Eigen::Matrix<std::uint8_t, 1, 3>(151, 1, 255)));
  EXPECT_EQ(r.colors.row(2), (Eigen::Matrix<std::uint8_t, 1, 3>(1, 2, 3)));
  EXPECT_EQ(r.colors.row(3), (Eigen::Matrix<std::uint8_t, 1, 3>(7, 8, 9)));
  // Without colours: same points, no colour rows.
  const VoxelGridResult nc = voxel_grid(view(p), nullptr, 0.1);
  EXPECT_EQ(nc.points, r.points);
  EXPECT_EQ(nc.colors.rows(), 0);
}

TEST(VoxelGrid, MatchesAReferenceOnARandomCloud) {
  // Reference: a std::map from voxel key to sums, and the order of first appearance.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.73f, 1.21f);
  Points p(20000, 3);
  for (long i = 0; i < p.rows(); ++i) p.row(i) << u(rng), u(rng), 0.5f * u(rng);
  for (long i = 0; i < p.rows(); i += 97) p(i, i % 3) = kNaN;
  const double leaf = 0.07;
  std::map<std::tuple<long, long, long>, std::pair<int, Eigen::Vector4d>> sums;
  std::vector<std::tuple<long, long, long>> order;
  for (long i = 0; i < p.rows(); ++i) {
    if (!p.row(i).allFinite()) continue;
    const auto key = std::make_tuple(static_cast<long>(std::floor(p(i, 0) * (1.0 / leaf))),
                                     static_cast<long>(std::floor(p(i, 1) * (1.0 / leaf))),
                                     static_cast<long>(std::floor(p(i, 2) * (1.0 / leaf))));
    auto it = sums.find(key);
    if (it == sums.end()) {
      it = sums.emplace(key, std::make_pair(static_cast<int>(order.size()), Eigen::Vector4d::Zero().eval())).first;
      order.push_back(key);
    }
    it->second.second += Eigen::Vector4d(p(i, 0), p(i, 1), p(i, 2), 1.0);
  }
  const VoxelGridResult r = voxel_grid(view(p), nullptr, leaf);
  ASSERT_EQ(r.points.rows(), static_cast<long>(order.size()));
  for (std::size_t j = 0; j < order.size(); ++j) {
    const Eigen::Vector4d& s = sums.at(order[j]).second;
    for (int a = 0; a < 3; ++a) ASSERT_EQ(r.points(static_cast<long>(j), a), static_cast<float>(s[a] / s[3])) << j;
  }
}

TEST(VoxelGrid, EmptyAndAllNaNGiveNoPoints) {
  Points nan_only = Points::Constant(5, 3, kNaN);
  const VoxelGridResult r = voxel_grid(view(nan_only), nullptr, 0.01);
  EXPECT_EQ(r.points.rows(), 0);
  EXPECT_EQ(r.colors.rows(), 0);
  Points empty(0, 3);
  EXPECT_EQ(voxel_grid(view(empty), nullptr, 0.01).points.rows(), 0);
  // One voxel for coincident points.
  const Points same = Points::Constant(7, 3, 0.123f);
  const VoxelGridResult one = voxel_grid(view(same), nullptr, 0.01);
  ASSERT_EQ(one.points.rows(), 1);
  EXPECT_EQ(one.points(0, 0), 0.123f);
}

TEST(VoxelGrid, BadLeafAndColoursThrow) {
  Points p(3, 3);
  p << 0, 0, 0, 1, 1, 1, 2, 2, 2;
  for (double leaf : {0.0, -0.1, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    EXPECT_THROW(voxel_grid(view(p), nullptr, leaf), std::invalid_argument) << leaf;
  }
  EXPECT_THROW(voxel_grid(view(p), nullptr, 1e-7), std::invalid_argument);  // > 2^20 voxels along an axis
  EXPECT_NO_THROW(voxel_grid(view(p), nullptr, 1e-5));                       // 2e5 voxels per axis: fine
  const Colors two(2, 3);
  const ColorsView cv = cview(two);
  EXPECT_THROW(voxel_grid(view(p), &cv, 0.1), std::invalid_argument);
}

}  // namespace
