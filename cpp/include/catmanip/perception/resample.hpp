// SPDX-License-Identifier: BSD-3-Clause
/// \file resample.hpp
/// \brief Resampling a point set to a fixed number of points.
#pragma once

#include <cstdint>
#include <vector>

#include "catmanip/perception/cancel.hpp"
#include "catmanip/perception/types.hpp"

namespace catmanip::perception {

/// \brief Largest `count` either sampler accepts (2^28 indices, 2 GiB of output).
inline constexpr long kMaxSampleCount = 1L << 28;
/// \brief Largest `num_points` random_sampling() accepts (it holds one int64 index per point).
inline constexpr long kMaxSamplePopulation = 1L << 31;

/// \brief Farthest point sampling: starts at the point farthest from the centroid, then repeatedly adds
/// the point farthest from the chosen ones. Returns `count` indices into `points`; when count > N, all N
/// indices come first, followed by the FPS order repeated.
/// \throws std::invalid_argument for N == 0, count outside [1, kMaxSampleCount] or non-finite points;
///         Cancelled when `cancel` (checked every few million distances) says so.
std::vector<std::int64_t> farthest_point_sampling(const PointsView& points, long count,
                                                  const CancelCheck& cancel = {});

/// \brief Seeded uniform sampling without replacement (with replacement for the part beyond N when
/// count > N). Same seed, same indices, on every platform (mt19937_64 with rejection sampling).
/// \throws std::invalid_argument for count outside [1, kMaxSampleCount] or num_points outside
///         [1, kMaxSamplePopulation].
std::vector<std::int64_t> random_sampling(long num_points, long count, std::uint64_t seed);

}  // namespace catmanip::perception
