// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/segmentation.hpp"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

namespace catmanip::perception {

void validate(const SegmentationParams& p) {
  auto bad = [](const std::string& what, const std::string& got) {
    throw std::invalid_argument("segmentation: expected " + what + ", got " + got);
  };
  if (!(std::isfinite(p.min_height) && std::isfinite(p.max_height) && p.max_height > p.min_height)) {
    bad("finite min_height < max_height (metres)",
        "[" + std::to_string(p.min_height) + ", " + std::to_string(p.max_height) + "]");
  }
  if (!(std::isfinite(p.cluster_tolerance) && p.cluster_tolerance > 0.0)) {
    bad("cluster_tolerance > 0 metres", std::to_string(p.cluster_tolerance));
  }
  if (p.min_points < 1 || p.max_points < p.min_points) {
    bad("1 <= min_points <= max_points", std::to_string(p.min_points) + ", " + std::to_string(p.max_points));
  }
  if (!(p.max_extent > 0.0)) bad("max_extent > 0 metres", std::to_string(p.max_extent));
  if (p.max_pixel_gap < 1 || p.max_pixel_gap > 4) bad("max_pixel_gap in 1..4", std::to_string(p.max_pixel_gap));
  if (p.bridge_radius < 0 || p.bridge_radius > 16) bad("bridge_radius in 0..16", std::to_string(p.bridge_radius));
  if (!(p.max_depth > 0.0)) bad("max_depth > 0 metres", std::to_string(p.max_depth));
}

namespace {

struct ClusterStats {
  long count = 0;
  Eigen::Array3f lo = Eigen::Array3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Array3f hi = Eigen::Array3f::Constant(-std::numeric_limits<float>::infinity());
};

inline std::int32_t find_root(std::int32_t* parent, std::int32_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

inline void unite(std::int32_t* parent, std::int32_t a, std::int32_t b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a == b) return;
  if (a < b) {
    parent[b] = a;
  } else {
    parent[a] = b;
  }
}

/// Marks points whose height above the plane is in (min_height, max_height].
std::vector<std::uint8_t> candidates(const PointsView& pts, const Plane& plane, const SegmentationParams& p,
                                     bool all_finite_if_no_plane) {
  std::vector<std::uint8_t> cand(static_cast<std::size_t>(pts.rows()), 0);
  const bool no_plane = all_finite_if_no_plane && plane.isZero(0.0);
  const float a = static_cast<float>(plane[0]), b = static_cast<float>(plane[1]);
  const float c = static_cast<float>(plane[2]), d = static_cast<float>(plane[3]);
  const float lo = static_cast<float>(p.min_height), hi = static_cast<float>(p.max_height);
  const bool limited = std::isfinite(p.max_depth);
  const float far2 = limited ? static_cast<float>(p.max_depth * p.max_depth) : 0.f;
  const float* q = pts.data();
  for (long i = 0; i < pts.rows(); ++i, q += 3) {
    if (limited && !(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] <= far2)) continue;
    if (no_plane) {
      cand[i] = std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2]);
    } else {
      const float h = a * q[0] + b * q[1] + c * q[2] + d;  // NaN fails both tests
      cand[i] = (h > lo && h <= hi) ? 1 : 0;
    }
  }
  return cand;
}

void check_plane(const Plane& plane, bool allow_zero) {
  if (allow_zero && plane.isZero(0.0)) return;
  if (!plane.allFinite() || std::fabs(plane.head<3>().norm() - 1.0) > 1e-3) {
    throw std::invalid_argument("segmentation: expected a plane (a, b, c, d) with a finite unit normal, got (" +
                                std::to_string(plane[0]) + ", " + std::to_string(plane[1]) + ", " +
                                std::to_string(plane[2]) + ", " + std::to_string(plane[3]) + ")");
  }
}

}  // namespace

Segmentation segment_organized(const OrganizedCloud& cloud, const Plane& plane, const SegmentationParams& params,
                               const CancelCheck& cancel) {
  return segment_organized(PointsView(cloud.points.data(), cloud.points.rows(), 3), cloud.width, cloud.height, plane,
                           params, cancel);
}

Segmentation segment_organized(const PointsView& pts, int width, int height, const Plane& plane,
                               const SegmentationParams& params, const CancelCheck& cancel) {
  constexpr long kPixelsPerCheck = 1L << 16;
  validate(params);
  check_plane(plane, false);
  const long n = static_cast<long>(width) * height;
  if (width < 1 || height < 1) {
    throw std::invalid_argument("segment_organized: expected an organized cloud of at least 1x1 pixels, got " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  if (pts.rows() != n) {
    throw std::invalid_argument("segment_organized: expected an organized cloud with width*height points, got " +
                                std::to_string(pts.rows()) + " points for " + std::to_string(width) + "x" +
                                std::to_string(height));
  }
  const std::vector<std::uint8_t> cand = candidates(pts, plane, params, false);
  // Work on the list of candidate pixels only; the per-pixel arrays are left uninitialised elsewhere.
  std::vector<std::int32_t> cidx;
  cidx.reserve(static_cast<std::size_t>(n / 4));
  for (long i = 0; i < n; ++i) {
    if (cand[i]) cidx.push_back(static_cast<std::int32_t>(i));
  }
  std::unique_ptr<std::int32_t[]> parent_buf(new std::int32_t[static_cast<std::size_t>(n)]);
  std::int32_t* parent = parent_buf.get();
  for (const std::int32_t i : cidx) parent[i] = i;
  const float tol2 = static_cast<float>(params.cluster_tolerance * params.cluster_tolerance);
  const int W = width, H = height, G = params.max_pixel_gap, R = params.bridge_radius;
  const float* P = pts.data();
  auto close = [&](long i, long j) {
    const float* a = P + 3 * i;
    const float* b = P + 3 * j;
    const float dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return dx * dx + dy * dy + dz * dz <= tol2;
  };
  CancelPoll poll(cancel, kPixelsPerCheck);
  for (const std::int32_t i : cidx) {
    poll.tick();
    const int v = i / W, u = i % W;
    for (int g = 1; g <= G; ++g) {
      if (u + g < W && cand[i + g] && close(i, i + g)) unite(parent, i, i + g);
      if (v + g < H) {
        const std::int32_t j = i + g * W;
        if (cand[j] && close(i, j)) unite(parent, i, j);
      }
    }
    if (v + 1 < H) {
      const std::int32_t j = i + W;
      if (u + 1 < W && cand[j + 1] && close(i, j + 1)) unite(parent, i, j + 1);
      if (u >= 1 && cand[j - 1] && close(i, j - 1)) unite(parent, i, j - 1);
    }
  }
  if (R > 0) {
    // Pixels next to missing depth search a window (every other pixel suffices to reach a region) for
    // candidates across the gap: a handle behind its shadow, a rim with dropped pixels.
    auto invalid = [&](long j) { return !std::isfinite(P[3 * j + 2]); };
    for (const std::int32_t i : cidx) {
      poll.tick();
      const int v = i / W, u = i % W;
      if (u < 1 || v < 1 || u + 1 >= W || v + 1 >= H) continue;
      if (!(invalid(i - 1) || invalid(i + 1) || invalid(i - W) || invalid(i + W))) continue;
      for (int dv = -R; dv <= R; dv += 2) {
        const int vv = v + dv;
        if (vv < 0 || vv >= H) continue;
        for (int du = -R; du <= R; du += 2) {
          const int uu = u + du;
          if (uu < 0 || uu >= W) continue;
          const std::int32_t j = vv * W + uu;
          if (cand[j] && close(i, j)) unite(parent, i, j);
        }
      }
    }
  }
  // Compact ids in order of the first pixel of each component, with their statistics.
  std::unique_ptr<std::int32_t[]> compact_buf(new std::int32_t[static_cast<std::size_t>(n)]);
  std::int32_t* compact = compact_buf.get();
  for (const std::int32_t i : cidx) compact[i] = -1;
  std::vector<ClusterStats> stats;
  for (const std::int32_t i : cidx) {
    const std::int32_t r = find_root(parent, i);
    if (compact[r] < 0) {
      compact[r] = static_cast<std::int32_t>(stats.size());
      stats.emplace_back();
    }
    ClusterStats& st = stats[compact[r]];
    const Eigen::Array3f p(P[3 * i], P[3 * i + 1], P[3 * i + 2]);
    ++st.count;
    st.lo = st.lo.min(p);
    st.hi = st.hi.max(p);
  }
  std::vector<std::int32_t> label_of(stats.size(), -1);
  Segmentation seg;
  for (std::size_t k = 0; k < stats.size(); ++k) {
    const ClusterStats& s = stats[k];
    const double diag = (s.hi - s.lo).matrix().norm();
    if (s.count >= params.min_points && s.count <= params.max_points && diag <= params.max_extent) {
      label_of[k] = seg.num_objects++;
    }
  }
  seg.labels.assign(static_cast<std::size_t>(n), -1);
  for (const std::int32_t i : cidx) seg.labels[i] = label_of[compact[find_root(parent, i)]];
  return seg;
}

Segmentation euclidean_clusters(const PointsView& points, const Plane& plane, const SegmentationParams& params,
                                const CancelCheck& cancel) {
  validate(params);
  check_plane(plane, true);
  const long n = points.rows();
  const std::vector<std::uint8_t> cand = candidates(points, plane, params, true);
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<std::int32_t> back;
  for (long i = 0; i < n; ++i) {
    if (!cand[i]) continue;
    cloud->push_back(pcl::PointXYZ(points(i, 0), points(i, 1), points(i, 2)));
    back.push_back(static_cast<std::int32_t>(i));
  }
  Segmentation seg;
  seg.labels.assign(static_cast<std::size_t>(n), -1);
  if (cloud->empty()) return seg;
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud);
  std::vector<pcl::PointIndices> clusters;
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(params.cluster_tolerance);
  ec.setMinClusterSize(params.min_points);
  ec.setMaxClusterSize(params.max_points);
  ec.setSearchMethod(tree);
  ec.setInputCloud(cloud);
  check_cancel(cancel);
  ec.extract(clusters);  // sorted by decreasing size
  check_cancel(cancel);
  for (const auto& c : clusters) {
    Eigen::Array3f lo = Eigen::Array3f::Constant(std::numeric_limits<float>::infinity()), hi = -lo;
    for (const auto j : c.indices) {
      const Eigen::Array3f p = cloud->points[j].getArray3fMap();
      lo = lo.min(p);
      hi = hi.max(p);
    }
    if ((hi - lo).matrix().norm() > params.max_extent) continue;
    for (const auto j : c.indices) seg.labels[back[j]] = seg.num_objects;
    ++seg.num_objects;
  }
  return seg;
}

}  // namespace catmanip::perception
