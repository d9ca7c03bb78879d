// SPDX-License-Identifier: BSD-3-Clause
/// \file pcd_io.hpp
/// \brief PCD files through pcl_io.
#pragma once

#include <string>

#include "catmanip/perception/types.hpp"

namespace catmanip::perception {

/// \brief Reads a PCD file (ascii, binary or binary_compressed) with x, y, z and optionally rgb/rgba.
/// Organized files keep their width and height; unorganized ones have height 1. Before PCL reads the
/// data, the header is parsed by PCL's own grammar and accepted only in a strict form that PCL reads the
/// same way (each key once, in the order FIELDS, SIZE, TYPE, [COUNT], then WIDTH, HEIGHT, [VIEWPOINT],
/// POINTS in any order, DATA; VERSION, comments and empty lines anywhere before DATA; plain decimal
/// numbers in range), PCL's reading of it is compared with ours, and the file must hold the data it
/// declares (every ascii point a line of as many numbers as the header declares). So a truncated or
/// malformed file is an error naming the line, never a crash or silently wrong values.
/// \throws std::runtime_error for a missing, unreadable, truncated or malformed file.
OrganizedCloud read_pcd(const std::string& path);

/// \brief Writes a cloud as PCD: XYZRGBA (alpha 255) when it has colours, XYZ otherwise.
/// \param[in] format "ascii", "binary" or "binary_compressed".
/// \throws std::invalid_argument for an unknown format or inconsistent sizes,
///         std::runtime_error when the file cannot be written.
void write_pcd(const std::string& path, const OrganizedCloud& cloud,
               const std::string& format = "binary_compressed");

}  // namespace catmanip::perception
