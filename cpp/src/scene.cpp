// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/scene.hpp"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace catmanip::perception {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

SceneSegmentation segment_scene(const OrganizedCloud& cloud, const SceneParams& params, const CancelCheck& cancel) {
  return segment_scene(PointsView(cloud.points.data(), cloud.points.rows(), 3), cloud.width, cloud.height, params,
                       cancel);
}

SceneSegmentation segment_scene(const PointsView& pts, int width, int height, const SceneParams& params,
                                const CancelCheck& cancel) {
  const auto t_start = Clock::now();
  const long n = static_cast<long>(width) * height;
  if (width < 1 || height < 1) {
    throw std::invalid_argument("segment_scene: expected a cloud of at least one point, got an empty one (" +
                                std::to_string(width) + "x" + std::to_string(height) + ")");
  }
  if (pts.rows() != n) {
    throw std::invalid_argument("segment_scene: expected width*height = " + std::to_string(n) + " points, got " +
                                std::to_string(pts.rows()));
  }
  validate(params.segmentation);
  SceneSegmentation out;
  auto t0 = Clock::now();
  check_cancel(cancel);
  out.plane = fit_plane(pts, params.plane);
  out.timings_ms["plane"] = ms_since(t0);
  check_cancel(cancel);

  t0 = Clock::now();
  const Plane& plane = out.plane.coefficients;
  Segmentation seg = height > 1 ? segment_organized(pts, width, height, plane, params.segmentation, cancel)
                                : euclidean_clusters(pts, plane, params.segmentation, cancel);
  out.timings_ms["segmentation"] = ms_since(t0);

  t0 = Clock::now();
  std::vector<std::vector<std::int32_t>> members(static_cast<std::size_t>(seg.num_objects));
  for (long i = 0; i < n; ++i) {
    const std::int32_t l = seg.labels[i];
    if (l >= 0) members[l].push_back(static_cast<std::int32_t>(i));
  }
  PcaParams pca = params.pca;
  pca.up = plane.head<3>();
  std::vector<std::int32_t> relabel(members.size(), -1);
  Points obj_pts;
  for (std::size_t k = 0; k < members.size(); ++k) {
    check_cancel(cancel);
    const auto& idx = members[k];
    obj_pts.resize(static_cast<long>(idx.size()), 3);
    SceneObject obj;
    obj.min_height = std::numeric_limits<double>::infinity();
    obj.max_height = -obj.min_height;
    int u0 = width, v0 = height, u1 = -1, v1 = -1;
    for (std::size_t j = 0; j < idx.size(); ++j) {
      obj_pts.row(static_cast<long>(j)) = pts.row(idx[j]);
      const double h = plane.head<3>().dot(pts.row(idx[j]).cast<double>().transpose()) + plane[3];
      obj.min_height = std::min(obj.min_height, h);
      obj.max_height = std::max(obj.max_height, h);
      const int u = idx[j] % width, v = idx[j] / width;
      u0 = std::min(u0, u);
      u1 = std::max(u1, u);
      v0 = std::min(v0, v);
      v1 = std::max(v1, v);
    }
    try {
      obj.frame = pca_frame(PointsView(obj_pts.data(), obj_pts.rows(), 3), pca);
    } catch (const std::invalid_argument&) {
      continue;  // a degenerate (flat line) cluster is not an object
    }
    if (height > 1) obj.bbox = {u0, v0, u1, v1};
    obj.indices = idx;
    relabel[k] = static_cast<std::int32_t>(out.objects.size());
    out.objects.push_back(std::move(obj));
  }
  for (auto& l : seg.labels) {
    if (l >= 0) l = relabel[l];
  }
  seg.num_objects = static_cast<int>(out.objects.size());
  out.segmentation = std::move(seg);
  out.timings_ms["frames"] = ms_since(t0);
  out.timings_ms["total"] = ms_since(t_start);
  return out;
}

namespace {

void put_number(std::ostringstream& os, double v) {
  if (!std::isfinite(v)) {
    os << "null";
    return;
  }
  os << std::setprecision(9) << v;
}

template <typename Vec>
void put_array(std::ostringstream& os, const Vec& v, long n) {
  os << "[";
  for (long i = 0; i < n; ++i) {
    if (i) os << ", ";
    put_number(os, static_cast<double>(v[i]));
  }
  os << "]";
}

}  // namespace

std::string to_json(const SceneSegmentation& scene, int indent) {
  const std::string pad1(static_cast<std::size_t>(std::max(indent, 0)), ' ');
  const std::string pad2 = pad1 + pad1, pad3 = pad2 + pad1;
  const char* nl = indent > 0 ? "\n" : "";
  std::ostringstream os;
  os << "{" << nl << pad1 << "\"plane\": ";
  put_array(os, scene.plane.coefficients, 4);
  os << "," << nl << pad1 << "\"num_plane_inliers\": " << scene.plane.num_inliers << ",";
  os << nl << pad1 << "\"objects\": [";
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const SceneObject& o = scene.objects[k];
    const Eigen::Matrix4d& T = o.frame.T_camera_object;
    os << (k ? "," : "") << nl << pad2 << "{" << nl;
    os << pad3 << "\"id\": " << k << "," << nl;
    os << pad3 << "\"num_points\": " << o.indices.size() << "," << nl;
    os << pad3 << "\"centroid\": ";
    put_array(os, T.block<3, 1>(0, 3), 3);
    os << "," << nl << pad3 << "\"T_camera_object\": [";
    for (int r = 0; r < 4; ++r) {
      if (r) os << ", ";
      Eigen::Vector4d row = T.row(r).transpose();
      put_array(os, row, 4);
    }
    os << "]," << nl << pad3 << "\"extents\": ";
    put_array(os, o.frame.extents, 3);
    os << "," << nl << pad3 << "\"eigenvalues\": ";
    put_array(os, o.frame.eigenvalues, 3);
    os << "," << nl << pad3 << "\"bbox\": ";
    put_array(os, o.bbox, 4);
    os << "," << nl << pad3 << "\"min_height\": ";
    put_number(os, o.min_height);
    os << "," << nl << pad3 << "\"max_height\": ";
    put_number(os, o.max_height);
    os << nl << pad2 << "}";
  }
  os << (scene.objects.empty() ? "" : nl) << (scene.objects.empty() ? "" : pad1) << "]," << nl;
  os << pad1 << "\"timings_ms\": {";
  bool first = true;
  for (const auto& [key, value] : scene.timings_ms) {
    os << (first ? "" : ", ") << "\"" << key << "\": ";
    put_number(os, value);
    first = false;
  }
  os << "}" << nl << "}" << nl;
  return os.str();
}

}  // namespace catmanip::perception
