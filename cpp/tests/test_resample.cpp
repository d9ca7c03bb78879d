// SPDX-License-Identifier: BSD-3-Clause
// farthest_point_sampling() and random_sampling(): known orders, count > N, determinism, no duplicates.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <set>
#include <stdexcept>
#include <vector>

#include "catmanip/perception/resample.hpp"
#include "test_helpers.hpp"

namespace {

using catmanip::perception::farthest_point_sampling;
using catmanip::perception::kMaxSampleCount;
using catmanip::perception::kMaxSamplePopulation;
using catmanip::perception::random_sampling;
using catmanip::test::Points;
using catmanip::test::view;
using Indices = std::vector<std::int64_t>;

/// 8 unit-cube corners (at +-0.5) at shuffled positions among `interior` points inside [-0.25, 0.25]^3.
/// Once two opposite corners are chosen every interior point is closer than 0.94 to one of them, while
/// every remaining corner is at least 1 from the chosen ones, so FPS takes all corners first.
Points cube_with_interior(long interior, unsigned seed, std::vector<long>& corner_rows) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.25f, 0.25f);
  const long n = interior + 8;
  std::vector<long> rows(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) rows[static_cast<std::size_t>(i)] = i;
  std::shuffle(rows.begin(), rows.end(), rng);
  corner_rows.assign(rows.begin(), rows.begin() + 8);
  Points p(n, 3);
  for (long i = 0; i < n; ++i) p.row(i) << u(rng), u(rng), u(rng);
  for (int c = 0; c < 8; ++c) {
    p.row(corner_rows[static_cast<std::size_t>(c)]) << (c & 1 ? 0.5f : -0.5f), (c & 2 ? 0.5f : -0.5f),
        (c & 4 ? 0.5f : -0.5f);
  }
  return p;
}

TEST(Resample, FpsPicksTheCubeCornersFirst) {
  for (unsigned seed : {1u, 2u, 3u}) {
    std::vector<long> corners;
    const Points p = cube_with_interior(500, seed, corners);
    const Indices out = farthest_point_sampling(view(p), 20);
    ASSERT_EQ(out.size(), 20u);
    const std::set<std::int64_t> first8(out.begin(), out.begin() + 8);
    EXPECT_EQ(first8, std::set<std::int64_t>(corners.begin(), corners.end())) << "seed " << seed;
    // The first pick is the point farthest from the centroid.
    const Eigen::Vector3f c = p.colwise().mean().transpose();
    long far = 0;
    for (long i = 1; i < p.rows(); ++i) {
      if ((p.row(i).transpose() - c).squaredNorm() > (p.row(far).transpose() - c).squaredNorm()) far = i;
    }
    EXPECT_EQ(out[0], far);
    // The second pick is the corner opposite the first.
    EXPECT_FLOAT_EQ((p.row(out[1]) - p.row(out[0])).norm(), std::sqrt(3.f));
    EXPECT_EQ(std::set<std::int64_t>(out.begin(), out.end()).size(), 20u);  // no repeats while count <= N
  }
}

TEST(Resample, FpsKnownOrderOnALine) {
  // x = 0..10: start at an end (centroid 5; ties keep the first), then 10, 5, 2, 7, then the rest in order.
  Points p(11, 3);
  for (long i = 0; i < 11; ++i) p.row(i) << static_cast<float>(i), 0.f, 0.f;
  const Indices want = {0, 10, 5, 2, 7, 1, 3, 4, 6, 8, 9};
  EXPECT_EQ(farthest_point_sampling(view(p), 11), want);
  EXPECT_EQ(farthest_point_sampling(view(p), 4), Indices(want.begin(), want.begin() + 4));
  EXPECT_EQ(farthest_point_sampling(view(p), 1), Indices{0});
}

TEST(Resample, FpsCountAboveNRepeatsTheOrder) {
  Points p(11, 3);
  for (long i = 0; i < 11; ++i) p.row(i) << static_cast<float>(i), 0.f, 0.f;
  const Indices all = farthest_point_sampling(view(p), 11);
  const Indices out = farthest_point_sampling(view(p), 30);
  ASSERT_EQ(out.size(), 30u);
  EXPECT_EQ(Indices(out.begin(), out.begin() + 11), all);  // all N first
  for (std::size_t s = 11; s < out.size(); ++s) EXPECT_EQ(out[s], all[s % 11]) << "position " << s;
  // A single point: repeated.
  Points one(1, 3);
  one << 1.f, 2.f, 3.f;
  EXPECT_EQ(farthest_point_sampling(view(one), 3), (Indices{0, 0, 0}));
}

// Known library bug (see the test report): once every distinct location is chosen, all remaining
// distances are 0 and FPS re-picks index 0 instead of an unchosen duplicate, so count <= N returns
// repeated indices and count > N does not start with all N indices.
TEST(Resample, FpsWithDuplicatePointsReturnsEveryIndexOnce) {
  Points dup(6, 3);
  dup << 0, 0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0;
  const Indices d = farthest_point_sampling(view(dup), 6);
  EXPECT_EQ(std::set<std::int64_t>(d.begin(), d.end()).size(), 6u);
  const Indices e = farthest_point_sampling(view(dup), 9);
  EXPECT_EQ(std::set<std::int64_t>(e.begin(), e.begin() + 6).size(), 6u);
  const Points same = Points::Constant(4, 3, 1.f);
  const Indices f = farthest_point_sampling(view(same), 4);
  EXPECT_EQ(std::set<std::int64_t>(f.begin(), f.end()).size(), 4u);
}

TEST(Resample, FpsInvalidInputThrows) {
  Points empty(0, 3);
  EXPECT_THROW(farthest_point_sampling(view(empty), 1), std::invalid_argument);
  Points p(5, 3);
  p.setRandom();
  EXPECT_THROW(farthest_point_sampling(view(p), 0), std::invalid_argument);
  EXPECT_THROW(farthest_point_sampling(view(p), -3), std::invalid_argument);
  EXPECT_THROW(farthest_point_sampling(view(p), kMaxSampleCount + 1), std::invalid_argument);
  p(2, 1) = catmanip::test::kNaN;
  EXPECT_THROW(farthest_point_sampling(view(p), 2), std::invalid_argument);
}

TEST(Resample, RandomSamplingIsSeededAndWithoutReplacement) {
  for (const long n : {1L, 10L, 1000L}) {
    for (const long count : {1L, n / 2 + 1, n}) {
      SCOPED_TRACE("n " + std::to_string(n) + " count " + std::to_string(count));
      const Indices a = random_sampling(n, count, 42), b = random_sampling(n, count, 42);
      EXPECT_EQ(a, b);
      ASSERT_EQ(static_cast<long>(a.size()), count);
      const std::set<std::int64_t> uniq(a.begin(), a.end());
      EXPECT_EQ(static_cast<long>(uniq.size()), count);  // no duplicates
      EXPECT_GE(*uniq.begin(), 0);
      EXPECT_LT(*uniq.rbegin(), n);
    }
  }
  // count == N is a permutation; different seeds give different permutations.
  const Indices p1 = random_sampling(1000, 1000, 1), p2 = random_sampling(1000, 1000, 2);
  Indices sorted = p1;
  std::sort(sorted.begin(), sorted.end());
  for (long i = 0; i < 1000; ++i) ASSERT_EQ(sorted[static_cast<std::size_t>(i)], i);
  EXPECT_NE(p1, p2);
  // Roughly uniform: each index appears in about half of 400 half-size samples.
  std::vector<int> hits(100, 0);
  for (std::uint64_t seed = 0; seed < 400; ++seed) {
    for (const auto i : random_sampling(100, 50, seed)) ++hits[static_cast<std::size_t>(i)];
  }
  for (int h : hits) {
    EXPECT_GT(h, 140);
    EXPECT_LT(h, 260);
  }
}

TEST(Resample, RandomSamplingBeyondNUsesEveryIndexFirst) {
  const Indices out = random_sampling(10, 25, 3);
  ASSERT_EQ(out.size(), 25u);
  EXPECT_EQ(std::set<std::int64_t>(out.begin(), out.begin() + 10).size(), 10u);  // a permutation first
  for (const auto i : out) {
    EXPECT_GE(i, 0);
    EXPECT_LT(i, 10);
  }
  EXPECT_EQ(out, random_sampling(10, 25, 3));
  EXPECT_EQ(Indices(out.begin(), out.begin() + 10), random_sampling(10, 10, 3));  // same prefix as count == N
  EXPECT_THROW(random_sampling(0, 5, 1), std::invalid_argument);
  EXPECT_THROW(random_sampling(5, 0, 1), std::invalid_argument);
  EXPECT_THROW(random_sampling(-1, 5, 1), std::invalid_argument);
  EXPECT_THROW(random_sampling(5, kMaxSampleCount + 1, 1), std::invalid_argument);
  EXPECT_THROW(random_sampling(kMaxSamplePopulation + 1, 5, 1), std::invalid_argument);
}

}  // namespace
