// SPDX-License-Identifier: BSD-3-Clause
/// \file voxel_grid.hpp
/// \brief Voxel-grid down-sampling (one centroid per occupied voxel).
#pragma once

#include "catmanip/perception/cancel.hpp"
#include "catmanip/perception/types.hpp"

namespace catmanip::perception {

/// \brief Result of voxel_grid(): one point per occupied voxel.
struct VoxelGridResult {
  Points points;  ///< (M, 3) float32 centroid of the points in each voxel
  Colors colors;  ///< (M, 3) uint8 mean colour (rounded), or 0 rows when no colours were given
};

/// \brief Replaces the points in each cubic voxel of edge `leaf_size` by their centroid.
/// Voxels are aligned to the origin of the cloud's frame; output voxels appear in the order in which
/// their first point appears in the input. Non-finite points are skipped.
/// \param[in] points (N, 3) float32, metres.
/// \param[in] colors nullptr, or (N, 3) uint8 RGB averaged per voxel.
/// \param[in] leaf_size voxel edge, metres, > 0.
/// \param[in] cancel checked every 2^20 points.
/// \throws std::invalid_argument when leaf_size is not positive or too small for the cloud's extent
///         (more than 2^20 voxels along one axis); Cancelled when `cancel` says so.
VoxelGridResult voxel_grid(const PointsView& points, const ColorsView* colors, double leaf_size,
                           const CancelCheck& cancel = {});

}  // namespace catmanip::perception
