// SPDX-License-Identifier: BSD-3-Clause
/// \file knn.hpp
/// \brief Exact k-nearest neighbours: a kd-tree for small k, brute force with a partial sort for large k.
#pragma once

#include <cstdint>
#include <vector>

#include "catmanip/perception/cancel.hpp"
#include "catmanip/perception/types.hpp"

namespace catmanip::perception {

/// \brief Result of a kNN query: row i holds the neighbours of query i sorted by increasing distance
/// (ties by increasing index).
struct KnnResult {
  Eigen::Matrix<std::int32_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> indices;  ///< (Q, k)
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> sq_distances;    ///< (Q, k) m^2
};

/// \brief A static kd-tree over (N, 3) float32 points (copied; the input may be freed afterwards).
class KdTree {
 public:
  /// \throws std::invalid_argument for an empty cloud or non-finite coordinates.
  explicit KdTree(const PointsView& points, int leaf_size = 12);
  /// \brief Number of points in the tree.
  long size() const { return static_cast<long>(perm_.size()); }
  /// \brief k nearest reference points of every query point (exact).
  /// \throws std::invalid_argument when k < 1, k > size(), or a query is not finite; Cancelled when
  /// `cancel` (checked every 1024 queries) says so.
  KnnResult query(const PointsView& queries, int k, const CancelCheck& cancel = {}) const;
  /// \brief k nearest neighbours of every reference point among the reference points. The point itself
  /// is included (distance 0; first unless an exact duplicate has a smaller index) unless exclude_self,
  /// in which case k <= size()-1 and only the point itself (not its duplicates) is left out.
  KnnResult query_self(int k, bool exclude_self = false, const CancelCheck& cancel = {}) const;

 private:
  struct Node {
    float split = 0.f;
    std::int32_t dim = -1;     ///< -1 for a leaf
    std::int32_t left = -1;    ///< child indices, or [begin, end) of a leaf in perm_
    std::int32_t right = -1;
  };
  std::int32_t build(std::int32_t begin, std::int32_t end, int depth);
  void search(const float* q, int k, std::int32_t skip, std::int32_t* out_idx, float* out_d2) const;

  std::vector<float> xyz_;            ///< points in tree order, 3 floats each
  std::vector<std::int32_t> perm_;    ///< tree order -> original index
  std::vector<Node> nodes_;
  int leaf_size_;
};

/// \brief How knn() and knn_self() search. Both give identical results: the k smallest (squared distance,
/// index) pairs, distances computed by the same float formula, ties by increasing index.
enum class KnnMethod {
  kAuto,        ///< knn_uses_brute_force() decides
  kKdTree,      ///< KdTree: O(log N) per neighbour, but keeping k candidates costs O(k^2) per query
  kBruteForce,  ///< every distance, then std::nth_element and a sort of the k nearest, O(N + k log k) per
                ///< query (for k >= N/4 one stable radix sort of all N by distance, O(N))
};

/// \brief The choice of KnnMethod::kAuto for N reference points and k neighbours: brute force when
/// k / N >= sqrt(30 / N), i.e. k*k >= 30*N, where keeping k candidates in the kd-tree search costs more
/// than scanning all N points. Measured on one core with uniform random points, self queries: the two
/// took the same time at k = 110, 185, 290 and 490 for N = 300, 1000, 3000 and 10000 (k*k/N = 40, 34,
/// 28, 24); at k = N = 10000 brute force is about 80 times faster (benchmarks/bench_knn.py).
bool knn_uses_brute_force(long n, long k);

/// \brief Exact kNN of `queries` among `reference`.
/// \throws std::invalid_argument for k outside [1, N], no or non-finite points; Cancelled when `cancel`
///         (checked every few thousand queries, a few milliseconds of work apart) says so.
KnnResult knn(const PointsView& reference, const PointsView& queries, int k, KnnMethod method = KnnMethod::kAuto,
              const CancelCheck& cancel = {});
/// \brief Exact kNN of each point among the same points (see KdTree::query_self).
KnnResult knn_self(const PointsView& points, int k, bool exclude_self = false, KnnMethod method = KnnMethod::kAuto,
                   const CancelCheck& cancel = {});

}  // namespace catmanip::perception
