// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/voxel_grid.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace catmanip::perception {

VoxelGridResult voxel_grid(const PointsView& points, const ColorsView* colors, double leaf_size,
                           const CancelCheck& cancel) {
  constexpr long kPointsPerCheck = 1L << 20;
  if (!(std::isfinite(leaf_size) && leaf_size > 0.0)) {
    throw std::invalid_argument("voxel_grid: expected leaf_size > 0 metres, got " + std::to_string(leaf_size));
  }
  const long n = points.rows();
  if (colors != nullptr && colors->rows() != n) {
    throw std::invalid_argument("voxel_grid: expected one colour per point, got " +
                                std::to_string(colors->rows()) + " colours for " + std::to_string(n) +
                                " points");
  }
  // Integer voxel coordinates relative to the cloud's minimum corner.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  long finite = 0;
  CancelPoll poll(cancel, kPointsPerCheck);
  for (long i = 0; i < n; ++i) {
    poll.tick();
    const auto p = points.row(i).cast<double>();
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p.transpose());
    hi = hi.cwiseMax(p.transpose());
    ++finite;
  }
  VoxelGridResult out;
  if (finite == 0) {
    out.points.resize(0, 3);
    out.colors.resize(0, 3);
    return out;
  }
  const double inv = 1.0 / leaf_size;
  lo = (lo * inv).array().floor().matrix();
  const Eigen::Vector3d span = (hi * inv).array().floor().matrix() - lo + Eigen::Vector3d::Ones();
  constexpr double kMaxCells = static_cast<double>(1 << 20);
  if ((span.array() > kMaxCells).any()) {
    throw std::invalid_argument("voxel_grid: leaf_size " + std::to_string(leaf_size) +
                                " m is too small for a cloud spanning " +
                                std::to_string((hi - lo * leaf_size).maxCoeff()) +
                                " m (more than 2^20 voxels per axis); use a larger leaf");
  }
  // Open-addressing hash from voxel key to output slot.
  std::size_t cap = 16;
  while (cap < static_cast<std::size_t>(finite) * 2) cap <<= 1;
  std::vector<std::uint64_t> keys(cap, ~0ULL);
  std::vector<std::int32_t> slot(cap, -1);
  std::vector<double> sum;  // x, y, z, r, g, b, count
  sum.reserve(static_cast<std::size_t>(finite) * 7 / 4);
  const bool with_color = colors != nullptr;
  std::int32_t m = 0;
  for (long i = 0; i < n; ++i) {
    poll.tick();
    const float* p = points.data() + 3 * i;
    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) continue;
    const auto ix = static_cast<std::uint64_t>(std::floor(p[0] * inv) - lo[0]);
    const auto iy = static_cast<std::uint64_t>(std::floor(p[1] * inv) - lo[1]);
    const auto iz = static_cast<std::uint64_t>(std::floor(p[2] * inv) - lo[2]);
    const std::uint64_t key = (ix << 42) | (iy << 21) | iz;
    std::size_t h = (key * 0x9E3779B97F4A7C15ULL) >> 20;
    h &= cap - 1;
    while (keys[h] != key && keys[h] != ~0ULL) h = (h + 1) & (cap - 1);
    if (keys[h] == ~0ULL) {
      keys[h] = key;
      slot[h] = m++;
      sum.insert(sum.end(), 7, 0.0);
    }
    double* s = sum.data() + 7 * slot[h];
    s[0] += p[0];
    s[1] += p[1];
    s[2] += p[2];
    if (with_color) {
      const std::uint8_t* c = colors->data() + 3 * i;
      s[3] += c[0];
      s[4] += c[1];
      s[5] += c[2];
    }
    s[6] += 1.0;
  }
  out.points.resize(m, 3);
  out.colors.resize(with_color ? m : 0, 3);
  for (std::int32_t j = 0; j < m; ++j) {
    const double* s = sum.data() + 7 * j;
    for (int a = 0; a < 3; ++a) out.points(j, a) = static_cast<float>(s[a] / s[6]);
    if (with_color) {
      for (int a = 0; a < 3; ++a) out.colors(j, a) = static_cast<std::uint8_t>(std::lround(s[3 + a] / s[6]));
    }
  }
  return out;
}

}  // namespace catmanip::perception
