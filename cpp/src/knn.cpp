// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/knn.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace catmanip::perception {
namespace {

void check_finite(const PointsView& pts, const char* what) {
  const float* p = pts.data();
  for (long i = 0; i < pts.rows() * 3; ++i) {
    if (!std::isfinite(p[i])) {
      throw std::invalid_argument(std::string("knn: expected finite ") + what + " coordinates, got a non-finite value in row " +
                                  std::to_string(i / 3) + "; drop NaN points first");
    }
  }
}

/// Fixed-size sorted list of the k best (distance, index) pairs.
struct Best {
  int k;
  int size = 0;
  std::int32_t* idx;
  float* d2;
  float worst() const { return size < k ? std::numeric_limits<float>::infinity() : d2[k - 1]; }
  void offer(float d, std::int32_t i) {
    if (size == k && (d > d2[k - 1] || (d == d2[k - 1] && i > idx[k - 1]))) return;
    int pos = size < k ? size++ : k - 1;
    while (pos > 0 && (d2[pos - 1] > d || (d2[pos - 1] == d && idx[pos - 1] > i))) {
      d2[pos] = d2[pos - 1];
      idx[pos] = idx[pos - 1];
      --pos;
    }
    d2[pos] = d;
    idx[pos] = i;
  }
};

/// Queries between two cancellation checks in a kd-tree search.
constexpr long kTreeQueriesPerCheck = 1024;
/// Distances computed between two cancellation checks in a brute-force search (a few milliseconds).
constexpr long kDistancesPerCheck = 1L << 22;

/// (squared distance, index) as one 64-bit key whose order is the lexicographic order of the pair: the
/// bits of a non-negative float (+inf included) order like the float.
inline std::uint64_t pair_key(float d, std::int32_t i) {
  std::uint32_t bits;
  std::memcpy(&bits, &d, sizeof(bits));
  return (static_cast<std::uint64_t>(bits) << 32) | static_cast<std::uint32_t>(i);
}

void check_k(long k, long limit, const std::string& what) {
  if (k < 1 || k > limit) {
    throw std::invalid_argument("knn: expected 1 <= k <= " + std::to_string(limit) + " (" + what + "), got k=" +
                                std::to_string(k));
  }
}

/// Brute force sorts all keys by radix when k >= N / kRadixFraction.
constexpr long kRadixFraction = 4;

/// Sorts `count` keys made in increasing index order by their distance bits (the upper 32) with a
/// stable LSD radix sort: equal distances keep their index order, so the result is sorted by the whole key.
void radix_sort_by_distance(std::uint64_t* keys, std::uint64_t* scratch, std::size_t count) {
  constexpr int kBits = 11, kBuckets = 1 << kBits;
  std::uint64_t* from = keys;
  std::uint64_t* to = scratch;
  for (int shift = 32; shift < 64; shift += kBits) {
    std::size_t start[kBuckets + 1] = {0};
    for (std::size_t j = 0; j < count; ++j) ++start[((from[j] >> shift) & (kBuckets - 1)) + 1];
    if (start[((from[0] >> shift) & (kBuckets - 1)) + 1] == count) continue;  // one digit: nothing to do
    for (int b = 0; b < kBuckets; ++b) start[b + 1] += start[b];
    for (std::size_t j = 0; j < count; ++j) to[start[(from[j] >> shift) & (kBuckets - 1)]++] = from[j];
    std::swap(from, to);
  }
  if (from != keys) std::copy(from, from + count, keys);
}

/// Brute force: for each query every distance (the kd-tree's float formula), then the k smallest
/// (distance, index) keys by nth_element and a sort. `self` drops reference q from query q.
KnnResult brute_force(const PointsView& ref, const PointsView& queries, int k, bool self, const CancelCheck& cancel) {
  const long n = ref.rows(), m = queries.rows();
  KnnResult out;
  out.indices.resize(m, k);
  out.sq_distances.resize(m, k);
  std::vector<std::uint64_t> keys(static_cast<std::size_t>(n));
  // For many neighbours sorting all N keys by radix beats selecting k of them and sorting those.
  const bool radix = static_cast<long>(k) * kRadixFraction >= n;
  std::vector<std::uint64_t> scratch(radix ? keys.size() : 0);
  CancelPoll poll(cancel, std::max(1L, kDistancesPerCheck / std::max(1L, n)));
  const float* P = ref.data();
  for (long q = 0; q < m; ++q) {
    poll.tick();
    const float* x = queries.data() + 3 * q;
    std::size_t count = 0;
    for (long i = 0; i < n; ++i) {
      if (self && i == q) continue;
      const float* p = P + 3 * i;
      const float dx = x[0] - p[0], dy = x[1] - p[1], dz = x[2] - p[2];
      keys[count++] = pair_key(dx * dx + dy * dy + dz * dz, static_cast<std::int32_t>(i));
    }
    if (radix) {
      radix_sort_by_distance(keys.data(), scratch.data(), count);
    } else {
      const auto first = keys.begin(), kth = first + k, last = first + static_cast<std::ptrdiff_t>(count);
      if (kth < last) std::nth_element(first, kth - 1, last);
      std::sort(first, kth);
    }
    std::int32_t* idx = out.indices.data() + q * k;
    float* d2 = out.sq_distances.data() + q * k;
    for (int j = 0; j < k; ++j) {
      const std::uint64_t key = keys[static_cast<std::size_t>(j)];
      idx[j] = static_cast<std::int32_t>(key & 0xFFFFFFFFu);
      const auto bits = static_cast<std::uint32_t>(key >> 32);
      std::memcpy(d2 + j, &bits, sizeof(bits));
    }
  }
  return out;
}

void check_size(long n) {
  if (n < 1) throw std::invalid_argument("knn: expected at least 1 reference point, got 0");
  if (n > std::numeric_limits<std::int32_t>::max() / 4) {
    throw std::invalid_argument("knn: expected fewer than 2^29 points, got " + std::to_string(n));
  }
}

}  // namespace

KdTree::KdTree(const PointsView& points, int leaf_size) : leaf_size_(std::max(1, leaf_size)) {
  const long n = points.rows();
  check_size(n);
  check_finite(points, "reference");
  perm_.resize(static_cast<std::size_t>(n));
  std::iota(perm_.begin(), perm_.end(), 0);
  xyz_.assign(points.data(), points.data() + 3 * n);  // original order while building
  nodes_.reserve(static_cast<std::size_t>(2 * n / leaf_size_ + 2));
  build(0, static_cast<std::int32_t>(n), 0);
  std::vector<float> ordered(static_cast<std::size_t>(3 * n));
  for (long j = 0; j < n; ++j) {
    std::copy_n(points.data() + 3 * static_cast<long>(perm_[j]), 3, ordered.data() + 3 * j);
  }
  xyz_.swap(ordered);
}

std::int32_t KdTree::build(std::int32_t begin, std::int32_t end, int depth) {
  const auto id = static_cast<std::int32_t>(nodes_.size());
  nodes_.emplace_back();
  if (end - begin <= leaf_size_ || depth > 60) {
    nodes_[id].left = begin;
    nodes_[id].right = end;
    return id;
  }
  float lo[3] = {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                 std::numeric_limits<float>::infinity()};
  float hi[3] = {-lo[0], -lo[1], -lo[2]};
  for (std::int32_t j = begin; j < end; ++j) {
    const float* p = xyz_.data() + 3 * static_cast<long>(perm_[j]);
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  }
  int dim = 0;
  for (int a = 1; a < 3; ++a) {
    if (hi[a] - lo[a] > hi[dim] - lo[dim]) dim = a;
  }
  if (hi[dim] - lo[dim] <= 0.f) {  // all points identical: one leaf
    nodes_[id].left = begin;
    nodes_[id].right = end;
    return id;
  }
  const std::int32_t mid = begin + (end - begin) / 2;
  const float* base = xyz_.data();
  std::nth_element(perm_.begin() + begin, perm_.begin() + mid, perm_.begin() + end,
                   [base, dim](std::int32_t a, std::int32_t b) { return base[3 * static_cast<long>(a) + dim] < base[3 * static_cast<long>(b) + dim]; });
  const float split = base[3 * static_cast<long>(perm_[mid]) + dim];
  const std::int32_t left = build(begin, mid, depth + 1);
  const std::int32_t right = build(mid, end, depth + 1);
  nodes_[id].dim = dim;
  nodes_[id].split = split;
  nodes_[id].left = left;
  nodes_[id].right = right;
  return id;
}

void KdTree::search(const float* q, int k, std::int32_t skip, std::int32_t* out_idx, float* out_d2) const {
  Best best{k, 0, out_idx, out_d2};
  struct Frame {
    std::int32_t node;
    float rd;
    float off[3];
  };
  // Explicit stack, depth-first, near child first; `rd` is a lower bound of the squared distance to the cell.
  Frame stack[128];
  int top = 0;
  stack[top++] = Frame{0, 0.f, {0.f, 0.f, 0.f}};
  while (top > 0) {
    const Frame f = stack[--top];
    if (f.rd > best.worst()) continue;
    std::int32_t node = f.node;
    float off[3] = {f.off[0], f.off[1], f.off[2]};
    float rd = f.rd;
    while (nodes_[node].dim >= 0) {
      const Node& nd = nodes_[node];
      const float diff = q[nd.dim] - nd.split;
      const std::int32_t near = diff < 0.f ? nd.left : nd.right;
      const std::int32_t far = diff < 0.f ? nd.right : nd.left;
      const float far_rd = rd - off[nd.dim] * off[nd.dim] + diff * diff;
      if (far_rd <= best.worst() && top < 128) {
        Frame g{far, far_rd, {off[0], off[1], off[2]}};
        g.off[nd.dim] = diff;
        stack[top++] = g;
      }
      node = near;
    }
    const Node& leaf = nodes_[node];
    for (std::int32_t j = leaf.left; j < leaf.right; ++j) {
      const float* p = xyz_.data() + 3 * static_cast<long>(j);
      const float dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
      const float d = dx * dx + dy * dy + dz * dz;
      const std::int32_t i = perm_[j];
      if (i == skip) continue;
      best.offer(d, i);
    }
  }
}

KnnResult KdTree::query(const PointsView& queries, int k, const CancelCheck& cancel) const {
  check_k(k, size(), "the number of reference points");
  check_finite(queries, "query");
  KnnResult out;
  const long m = queries.rows();
  out.indices.resize(m, k);
  out.sq_distances.resize(m, k);
  CancelPoll poll(cancel, kTreeQueriesPerCheck);
  for (long i = 0; i < m; ++i) {
    poll.tick();
    search(queries.data() + 3 * i, k, -1, out.indices.data() + i * k, out.sq_distances.data() + i * k);
  }
  return out;
}

KnnResult KdTree::query_self(int k, bool exclude_self, const CancelCheck& cancel) const {
  const long limit = exclude_self ? size() - 1 : size();
  check_k(k, limit, std::to_string(size()) + " points" + (exclude_self ? ", excluding self" : ""));
  KnnResult out;
  const long n = size();
  out.indices.resize(n, k);
  out.sq_distances.resize(n, k);
  CancelPoll poll(cancel, kTreeQueriesPerCheck);
  // Queries in tree order: consecutive queries share most of their search path.
  for (long j = 0; j < n; ++j) {
    poll.tick();
    const std::int32_t i = perm_[j];
    search(xyz_.data() + 3 * j, k, exclude_self ? i : -1, out.indices.data() + static_cast<long>(i) * k,
           out.sq_distances.data() + static_cast<long>(i) * k);
  }
  return out;
}

bool knn_uses_brute_force(long n, long k) { return k * k >= 30 * n; }

KnnResult knn(const PointsView& reference, const PointsView& queries, int k, KnnMethod method,
              const CancelCheck& cancel) {
  const bool brute = method == KnnMethod::kBruteForce ||
                     (method == KnnMethod::kAuto && knn_uses_brute_force(reference.rows(), k));
  if (!brute) return KdTree(reference).query(queries, k, cancel);
  check_size(reference.rows());
  check_finite(reference, "reference");
  check_k(k, reference.rows(), "the number of reference points");
  check_finite(queries, "query");
  return brute_force(reference, queries, k, false, cancel);
}

KnnResult knn_self(const PointsView& points, int k, bool exclude_self, KnnMethod method, const CancelCheck& cancel) {
  if (points.rows() < 1) throw std::invalid_argument("knn: expected at least 1 point, got 0");
  const bool brute = method == KnnMethod::kBruteForce ||
                     (method == KnnMethod::kAuto && knn_uses_brute_force(points.rows(), k));
  if (!brute) return KdTree(points).query_self(k, exclude_self, cancel);
  check_size(points.rows());
  check_finite(points, "reference");
  const long limit = exclude_self ? points.rows() - 1 : points.rows();
  check_k(k, limit, std::to_string(points.rows()) + " points" + (exclude_self ? ", excluding self" : ""));
  return brute_force(points, points, k, exclude_self, cancel);
}

}  // namespace catmanip::perception
