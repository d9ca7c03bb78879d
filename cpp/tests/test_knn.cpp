// SPDX-License-Identifier: BSD-3-Clause
// KdTree / knn / knn_self against brute force: exact indices (ties by index) and exact float distances.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "catmanip/perception/knn.hpp"
#include "catmanip/perception/resample.hpp"
#include "catmanip/perception/voxel_grid.hpp"
#include "test_helpers.hpp"

namespace {

using catmanip::perception::CancelCheck;
using catmanip::perception::Cancelled;
using catmanip::perception::KdTree;
using catmanip::perception::knn;
using catmanip::perception::knn_uses_brute_force;
using catmanip::perception::KnnMethod;
using catmanip::perception::knn_self;
using catmanip::perception::KnnResult;
using catmanip::test::Points;
using catmanip::test::view;

/// Same float formula as a kd-tree leaf scan: dx = q - p, d = dx*dx + dy*dy + dz*dz.
float sq_dist(const float* q, const float* p) {
  const float dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
  return dx * dx + dy * dy + dz * dz;
}

/// Brute-force kNN: sort (distance, index) pairs; `skip_self` drops reference i for query i.
KnnResult brute_force(const Points& ref, const Points& queries, int k, bool skip_self) {
  KnnResult out;
  out.indices.resize(queries.rows(), k);
  out.sq_distances.resize(queries.rows(), k);
  std::vector<std::pair<float, std::int32_t>> all;
  for (long q = 0; q < queries.rows(); ++q) {
    all.clear();
    for (long i = 0; i < ref.rows(); ++i) {
      if (skip_self && i == q) continue;
      all.emplace_back(sq_dist(queries.data() + 3 * q, ref.data() + 3 * i), static_cast<std::int32_t>(i));
    }
    std::partial_sort(all.begin(), all.begin() + k, all.end());
    for (int j = 0; j < k; ++j) {
      out.sq_distances(q, j) = all[static_cast<std::size_t>(j)].first;
      out.indices(q, j) = all[static_cast<std::size_t>(j)].second;
    }
  }
  return out;
}

Points random_cloud(long n, unsigned seed, float scale = 1.f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  Points p(n, 3);
  for (long i = 0; i < n; ++i) p.row(i) << u(rng), u(rng), 0.5f * u(rng) + 1.f;
  return p;
}

void expect_same(const KnnResult& got, const KnnResult& want) {
  ASSERT_EQ(got.indices.rows(), want.indices.rows());
  ASSERT_EQ(got.indices.cols(), want.indices.cols());
  ASSERT_EQ(got.sq_distances.rows(), want.sq_distances.rows());
  ASSERT_EQ(got.sq_distances.cols(), want.sq_distances.cols());
  long mismatches = 0;
  for (long q = 0; q < want.indices.rows(); ++q) {
    for (long j = 0; j < want.indices.cols(); ++j) {
      if (got.indices(q, j) != want.indices(q, j) || got.sq_distances(q, j) != want.sq_distances(q, j)) {
        if (++mismatches <= 5) {
          ADD_FAILURE() << "query " << q << " rank " << j << ": got (" << got.indices(q, j) << ", "
                        << got.sq_distances(q, j) << "), want (" << want.indices(q, j) << ", "
                        << want.sq_distances(q, j) << ")";
        }
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(Knn, SelfQueryEqualsBruteForce) {
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    const Points pts = random_cloud(1000, seed);
    for (int k : {1, 5, 20}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " k " + std::to_string(k));
      const KnnResult got = knn_self(view(pts), k);
      expect_same(got, brute_force(pts, pts, k, false));
      for (long i = 0; i < pts.rows(); ++i) {  // the point itself first, at distance 0
        ASSERT_EQ(got.indices(i, 0), i);
        ASSERT_EQ(got.sq_distances(i, 0), 0.f);
      }
    }
  }
}

TEST(Knn, ExcludeSelfEqualsBruteForce) {
  for (unsigned seed : {5u, 6u}) {
    const Points pts = random_cloud(1000, seed);
    for (int k : {1, 5, 20}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " k " + std::to_string(k));
      const KnnResult got = knn_self(view(pts), k, true);
      expect_same(got, brute_force(pts, pts, k, true));
      for (long i = 0; i < pts.rows(); ++i) {
        for (int j = 0; j < k; ++j) ASSERT_NE(got.indices(i, j), i);
      }
    }
  }
  // k = N - 1 is allowed with exclude_self: every other point, sorted.
  const Points small = random_cloud(30, 9);
  expect_same(knn_self(view(small), 29, true), brute_force(small, small, 29, true));
  EXPECT_THROW(knn_self(view(small), 30, true), std::invalid_argument);
  expect_same(knn_self(view(small), 30, false), brute_force(small, small, 30, false));
}

TEST(Knn, QueryAgainstReferenceEqualsBruteForce) {
  for (unsigned seed : {7u, 8u, 9u}) {
    const Points ref = random_cloud(1000, seed);
    const Points queries = random_cloud(300, seed + 100, 1.2f);  // some queries outside the reference box
    const KdTree tree(view(ref));
    EXPECT_EQ(tree.size(), 1000);
    for (int k : {1, 5, 20}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " k " + std::to_string(k));
      const KnnResult want = brute_force(ref, queries, k, false);
      expect_same(tree.query(view(queries), k), want);
      expect_same(knn(view(ref), view(queries), k), want);
    }
  }
  // Other leaf sizes give the same answer.
  const Points ref = random_cloud(1000, 10), queries = random_cloud(200, 11);
  const KnnResult want = brute_force(ref, queries, 7, false);
  for (int leaf : {1, 3, 64, 2000}) expect_same(KdTree(view(ref), leaf).query(view(queries), 7), want);
}

TEST(Knn, DuplicatesAndTiesAreOrderedByIndex) {
  // Points on a coarse integer grid: many equal distances, and every point appears three times.
  std::mt19937 rng(12);
  std::uniform_int_distribution<int> g(0, 6);
  Points pts(900, 3);
  for (long i = 0; i < 300; ++i) {
    for (int a = 0; a < 3; ++a) pts(i, a) = static_cast<float>(g(rng));
  }
  pts.middleRows(300, 300) = pts.topRows(300);
  pts.bottomRows(300) = pts.topRows(300);
  for (int k : {1, 5, 20}) {
    SCOPED_TRACE("k " + std::to_string(k));
    expect_same(knn_self(view(pts), k), brute_force(pts, pts, k, false));
    expect_same(knn_self(view(pts), k, true), brute_force(pts, pts, k, true));
    const Points queries = pts.topRows(100) + Points::Constant(100, 3, 0.5f);  // on cell centres: ties
    expect_same(knn(view(pts), view(queries), k), brute_force(pts, queries, k, false));
  }
  // All points identical: neighbours are 0..k-1 by index (i itself among them only by its index).
  const Points same = Points::Constant(50, 3, 0.25f);
  const KnnResult r = knn_self(view(same), 5);
  for (long i = 0; i < 50; ++i) {
    for (int j = 0; j < 5; ++j) {
      EXPECT_EQ(r.indices(i, j), j);
      EXPECT_EQ(r.sq_distances(i, j), 0.f);
    }
  }
  const KnnResult rx = knn_self(view(same), 3, true);
  EXPECT_EQ(rx.indices(0, 0), 1);
  EXPECT_EQ(rx.indices(1, 0), 0);
  EXPECT_EQ(rx.indices(1, 1), 2);
}

TEST(Knn, BruteForceAndKdTreeGiveTheSameAnswersForEveryK) {
  // Random points with exact duplicates, and a lattice (many equal distances); k from 1 to N, each method
  // forced and the automatic choice, against the reference: identical indices and float distances.
  Points dup = random_cloud(400, 21);
  dup.bottomRows(40) = dup.topRows(40);
  Points lattice(343, 3);
  for (long i = 0; i < 343; ++i) lattice.row(i) << static_cast<float>(i % 7), static_cast<float>(i / 7 % 7),
                                      static_cast<float>(i / 49);
  for (const Points* pts : {&dup, &lattice}) {
    const long n = pts->rows();
    const Points queries = pts->topRows(60) + Points::Constant(60, 3, 0.5f);
    for (const long kk : {1L, 7L, 63L, n / 4 - 1, n / 4, n / 2, n - 1, n}) {
      const int k = static_cast<int>(kk);
      SCOPED_TRACE("n " + std::to_string(n) + " k " + std::to_string(k));
      const KnnResult self = brute_force(*pts, *pts, k, false);
      const KnnResult query = brute_force(*pts, queries, k, false);
      for (const KnnMethod m : {KnnMethod::kAuto, KnnMethod::kKdTree, KnnMethod::kBruteForce}) {
        expect_same(knn_self(view(*pts), k, false, m), self);
        expect_same(knn(view(*pts), view(queries), k, m), query);
        if (k < n) expect_same(knn_self(view(*pts), k, true, m), brute_force(*pts, *pts, k, true));
      }
    }
  }
}

TEST(Knn, AlgorithmChoiceFollowsTheMeasuredCrossover) {
  // brute force from k*k >= 30*N: k >= 548 for N = 10000, the whole range for tiny N
  EXPECT_FALSE(knn_uses_brute_force(10000, 20));
  EXPECT_FALSE(knn_uses_brute_force(10000, 547));
  EXPECT_TRUE(knn_uses_brute_force(10000, 548));
  EXPECT_TRUE(knn_uses_brute_force(10000, 10000));
  EXPECT_FALSE(knn_uses_brute_force(1000000, 20));
  EXPECT_TRUE(knn_uses_brute_force(30, 30));
  // The errors are the same whichever method runs.
  const Points pts = random_cloud(50, 22);
  for (const KnnMethod m : {KnnMethod::kKdTree, KnnMethod::kBruteForce}) {
    EXPECT_THROW(knn_self(view(pts), 51, false, m), std::invalid_argument);
    EXPECT_THROW(knn_self(view(pts), 50, true, m), std::invalid_argument);
    EXPECT_THROW(knn(view(pts), view(pts), 0, m), std::invalid_argument);
    Points bad = pts;
    bad(3, 2) = catmanip::test::kNaN;
    EXPECT_THROW(knn(view(pts), view(bad), 50, m), std::invalid_argument);
    EXPECT_THROW(knn(view(bad), view(pts), 50, m), std::invalid_argument);
  }
}

TEST(Cancel, LongCallsStopWhenAskedAndOnlyThen) {
  const Points pts = random_cloud(20000, 23);
  long calls = 0;
  const CancelCheck never = [&] { return ++calls, false; };
  const CancelCheck third = [&] { return ++calls >= 3; };
  // Never cancelled: the same answer as without a check, which was asked now and then.
  const KnnResult plain = knn_self(view(pts), 5);
  expect_same(knn_self(view(pts), 5, false, KnnMethod::kAuto, never), plain);
  EXPECT_GE(calls, 10);  // every 1024 queries
  for (const KnnMethod m : {KnnMethod::kKdTree, KnnMethod::kBruteForce}) {
    calls = 0;
    EXPECT_THROW(knn_self(view(pts), 5, false, m, third), Cancelled);
    EXPECT_EQ(calls, 3);
    calls = 0;
    EXPECT_THROW(knn(view(pts), view(pts), 5, m, third), Cancelled);
    EXPECT_EQ(calls, 3);
  }
  calls = 0;
  EXPECT_THROW(catmanip::perception::farthest_point_sampling(view(pts), 2000, third), Cancelled);
  EXPECT_EQ(calls, 3);
  Points many(3L << 20, 3);
  for (long i = 0; i < many.rows(); ++i) many.row(i) = pts.row(i % pts.rows());
  calls = 0;
  EXPECT_THROW(catmanip::perception::voxel_grid(view(many), nullptr, 0.01, third), Cancelled);
  EXPECT_EQ(calls, 3);
}

TEST(Knn, InvalidInputsThrow) {
  const Points pts = random_cloud(100, 13);
  EXPECT_THROW(knn_self(view(pts), 101), std::invalid_argument);
  EXPECT_THROW(knn_self(view(pts), 0), std::invalid_argument);
  EXPECT_THROW(knn(view(pts), view(pts), 101), std::invalid_argument);
  EXPECT_THROW(knn(view(pts), view(pts), -1), std::invalid_argument);
  EXPECT_NO_THROW(knn(view(pts), view(pts), 100));
  Points bad = pts;
  bad(17, 1) = catmanip::test::kNaN;
  EXPECT_THROW(knn_self(view(bad), 3), std::invalid_argument);
  EXPECT_THROW(KdTree{view(bad)}, std::invalid_argument);
  EXPECT_THROW(knn(view(pts), view(bad), 3), std::invalid_argument);
  bad(17, 1) = std::numeric_limits<float>::infinity();
  EXPECT_THROW(knn(view(bad), view(pts), 3), std::invalid_argument);
  const Points empty(0, 3);
  EXPECT_THROW(knn_self(view(empty), 1), std::invalid_argument);
  EXPECT_THROW(KdTree{view(empty)}, std::invalid_argument);
  // An empty query set is fine: (0, k) results.
  const KnnResult none = knn(view(pts), view(empty), 4);
  EXPECT_EQ(none.indices.rows(), 0);
  EXPECT_EQ(none.indices.cols(), 4);
}

}  // namespace
