// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/resample.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>

namespace catmanip::perception {
namespace {

void check_count(const char* function, long count) {
  if (count < 1 || count > kMaxSampleCount) {
    throw std::invalid_argument(std::string(function) + ": expected 1 <= count <= 2^28, got " +
                                std::to_string(count));
  }
}

}  // namespace

std::vector<std::int64_t> farthest_point_sampling(const PointsView& points, long count, const CancelCheck& cancel) {
  check_count("farthest_point_sampling", count);
  const long n = points.rows();
  if (n < 1) throw std::invalid_argument("farthest_point_sampling: expected at least 1 point, got 0");
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (long i = 0; i < n; ++i) {
    if (!points.row(i).allFinite()) {
      throw std::invalid_argument("farthest_point_sampling: expected finite points, got a non-finite value in row " +
                                  std::to_string(i));
    }
    c += points.row(i).cast<double>().transpose();
  }
  c /= static_cast<double>(n);
  const Eigen::Vector3f cf = c.cast<float>();
  long first = 0;
  float far = -1.f;
  for (long i = 0; i < n; ++i) {
    const float d = (points.row(i).transpose() - cf).squaredNorm();
    if (d > far) {
      far = d;
      first = i;
    }
  }
  const long m = std::min(n, count);
  std::vector<std::int64_t> out;
  out.reserve(static_cast<std::size_t>(count));
  std::vector<float> dist(static_cast<std::size_t>(n), std::numeric_limits<float>::infinity());
  std::vector<std::uint8_t> chosen(static_cast<std::size_t>(n), 0);
  long cur = first;
  const float* P = points.data();
  CancelPoll poll(cancel, std::max(1L, (1L << 22) / n));  // one sample costs n distances
  for (long s = 0; s < m; ++s) {
    poll.tick();
    out.push_back(cur);
    chosen[static_cast<std::size_t>(cur)] = 1;
    const float qx = P[3 * cur], qy = P[3 * cur + 1], qz = P[3 * cur + 2];
    long next = cur;
    float best = -1.f;
    for (long i = 0; i < n; ++i) {
      const float dx = P[3 * i] - qx, dy = P[3 * i + 1] - qy, dz = P[3 * i + 2] - qz;
      const float d = std::min(dist[i], dx * dx + dy * dy + dz * dz);
      dist[i] = d;
      if (!chosen[static_cast<std::size_t>(i)] && d > best) {
        best = d;
        next = i;
      }
    }
    cur = next;
  }
  for (long s = m; s < count; ++s) out.push_back(out[static_cast<std::size_t>(s % m)]);
  return out;
}

namespace {

/// Uniform integer in [0, bound) from a 64-bit engine by rejection: the same sequence on every standard
/// library (std::uniform_int_distribution is implementation-defined).
std::uint64_t uniform_below(std::mt19937_64& rng, std::uint64_t bound) {
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                              std::numeric_limits<std::uint64_t>::max() % bound;
  std::uint64_t x = rng();
  while (x >= limit) x = rng();
  return x % bound;
}

}  // namespace

std::vector<std::int64_t> random_sampling(long num_points, long count, std::uint64_t seed) {
  check_count("random_sampling", count);
  if (num_points < 1 || num_points > kMaxSamplePopulation) {
    throw std::invalid_argument("random_sampling: expected 1 <= num_points <= 2^31, got " +
                                std::to_string(num_points));
  }
  std::mt19937_64 rng(seed);
  std::vector<std::int64_t> idx(static_cast<std::size_t>(num_points));
  std::iota(idx.begin(), idx.end(), 0);
  const long m = std::min(num_points, count);
  const auto total = static_cast<std::uint64_t>(num_points);
  for (long i = 0; i < m; ++i) {  // partial Fisher-Yates
    const auto j = static_cast<long>(static_cast<std::uint64_t>(i) + uniform_below(rng, total - static_cast<std::uint64_t>(i)));
    std::swap(idx[i], idx[j]);
  }
  idx.resize(static_cast<std::size_t>(m));
  for (long s = m; s < count; ++s) idx.push_back(static_cast<long>(uniform_below(rng, total)));
  return idx;
}

}  // namespace catmanip::perception
