// SPDX-License-Identifier: BSD-3-Clause
// segment_scene() end to end: the synthetic table scene, the real sensor frames, to_json().
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "catmanip/perception/pcd_io.hpp"
#include "catmanip/perception/scene.hpp"
#include "test_helpers.hpp"

namespace {

using catmanip::perception::OrganizedCloud;
using catmanip::perception::read_pcd;
using catmanip::perception::SceneParams;
using catmanip::perception::SceneSegmentation;
using catmanip::perception::segment_scene;
using catmanip::perception::to_json;
using catmanip::test::angle_deg;
using catmanip::test::RenderedScene;
using catmanip::test::render_table_scene;
using catmanip::test::three_boxes;
using catmanip::test::view;
using catmanip::test::visible_box_pixels;

/// Minimal JSON syntax checker (RFC 8259 values; no unicode escapes validation beyond \uXXXX shape).
class JsonChecker {
 public:
  explicit JsonChecker(const std::string& s) : s_(s) {}
  bool valid() {
    ws();
    if (!value()) return false;
    ws();
    return i_ == s_.size();
  }

 private:
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\t' || s_[i_] == '\r')) ++i_;
  }
  bool lit(const char* w) {
    const std::string t(w);
    if (s_.compare(i_, t.size(), t) != 0) return false;
    i_ += t.size();
    return true;
  }
  bool string() {
    if (s_[i_] != '"') return false;
    for (++i_; i_ < s_.size(); ++i_) {
      const char c = s_[i_];
      if (c == '"') {
        ++i_;
        return true;
      }
      if (static_cast<unsigned char>(c) < 0x20) return false;
      if (c == '\\') ++i_;
    }
    return false;
  }
  bool number() {
    const std::size_t start = i_;
    if (s_[i_] == '-') ++i_;
    if (i_ >= s_.size() || !std::isdigit(static_cast<unsigned char>(s_[i_]))) return false;
    if (s_[i_] == '0') {
      ++i_;
    } else {
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    if (i_ < s_.size() && s_[i_] == '.') {
      ++i_;
      if (i_ >= s_.size() || !std::isdigit(static_cast<unsigned char>(s_[i_]))) return false;
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
      ++i_;
      if (i_ < s_.size() && (s_[i_] == '+' || s_[i_] == '-')) ++i_;
      if (i_ >= s_.size() || !std::isdigit(static_cast<unsigned char>(s_[i_]))) return false;
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    return i_ > start;
  }
  bool value() {
    if (i_ >= s_.size()) return false;
    const char c = s_[i_];
    if (c == '{') return container('}', true);
    if (c == '[') return container(']', false);
    if (c == '"') return string();
    if (c == 't') return lit("true");
    if (c == 'f') return lit("false");
    if (c == 'n') return lit("null");
    return number();
  }
  bool container(char close, bool object) {
    ++i_;
    ws();
    if (i_ < s_.size() && s_[i_] == close) {
      ++i_;
      return true;
    }
    for (;;) {
      ws();
      if (object) {
        if (i_ >= s_.size() || !string()) return false;
        ws();
        if (i_ >= s_.size() || s_[i_] != ':') return false;
        ++i_;
        ws();
      }
      if (!value()) return false;
      ws();
      if (i_ >= s_.size()) return false;
      if (s_[i_] == ',') {
        ++i_;
        continue;
      }
      if (s_[i_] == close) {
        ++i_;
        return true;
      }
      return false;
    }
  }
  const std::string& s_;
  std::size_t i_ = 0;
};

long count_of(const std::string& s, const std::string& what) {
  long n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
  return n;
}

Eigen::Vector3d centroid(const SceneSegmentation& s, std::size_t k) {
  return s.objects[k].frame.T_camera_object.block<3, 1>(0, 3);
}

/// The object whose centroid is nearest to `c`, and its distance.
std::size_t nearest_object(const SceneSegmentation& s, const Eigen::Vector3d& c, double& dist) {
  std::size_t best = 0;
  dist = 1e9;
  for (std::size_t k = 0; k < s.objects.size(); ++k) {
    const double d = (centroid(s, k) - c).norm();
    if (d < dist) {
      dist = d;
      best = k;
    }
  }
  return best;
}

void expect_consistent(const SceneSegmentation& s, long n_points) {
  EXPECT_EQ(s.segmentation.num_objects, static_cast<int>(s.objects.size()));
  EXPECT_EQ(static_cast<long>(s.segmentation.labels.size()), n_points);
  for (std::size_t k = 0; k < s.objects.size(); ++k) {
    const auto& o = s.objects[k];
    EXPECT_TRUE(std::is_sorted(o.indices.begin(), o.indices.end()));
    EXPECT_EQ(o.frame.num_points, static_cast<int>(o.indices.size()));
    for (const auto i : o.indices) ASSERT_EQ(s.segmentation.labels[static_cast<std::size_t>(i)], static_cast<int>(k));
    EXPECT_LE(o.min_height, o.max_height);
  }
  long labelled = 0;
  for (const auto l : s.segmentation.labels) labelled += l >= 0 ? 1 : 0;
  long members = 0;
  for (const auto& o : s.objects) members += static_cast<long>(o.indices.size());
  EXPECT_EQ(labelled, members);
  for (const char* key : {"plane", "segmentation", "frames", "total"}) EXPECT_EQ(s.timings_ms.count(key), 1u) << key;
}

TEST(Scene, SyntheticTableFindsTheThreeBoxes) {
  const RenderedScene r = render_table_scene(three_boxes());
  const SceneSegmentation s = segment_scene(r.cloud);
  EXPECT_LT(angle_deg(s.plane.coefficients.head<3>(), r.plane.head<3>()), 1.0);
  EXPECT_NEAR(s.plane.coefficients[3], r.plane[3], 0.002);
  ASSERT_EQ(s.objects.size(), 3u);
  expect_consistent(s, r.cloud.points.rows());
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE("box " + std::to_string(k));
    const std::vector<long> ref = visible_box_pixels(r, k);
    const Eigen::Vector3d c_ref = catmanip::test::mean_of(r.cloud.points, ref);
    double dist = 0;
    const std::size_t o = nearest_object(s, c_ref, dist);
    EXPECT_LT(dist, 0.003) << centroid(s, o).transpose() << " vs " << c_ref.transpose();
    EXPECT_NEAR(static_cast<double>(s.objects[o].indices.size()), static_cast<double>(ref.size()), 0.01 * ref.size());
    // Heights: from just above min_height to the box top.
    const auto boxes = three_boxes();
    const auto& box = boxes[static_cast<std::size_t>(k)];
    EXPECT_NEAR(s.objects[o].max_height, box.size.z(), 0.002);
    EXPECT_GT(s.objects[o].min_height, 0.01 - 0.002);
    EXPECT_LT(s.objects[o].min_height, 0.015);
    // bbox in pixels holds all pixels of the object.
    const auto& bb = s.objects[o].bbox;
    for (const auto i : s.objects[o].indices) {
      const int u = i % r.cloud.width, v = i / r.cloud.width;
      ASSERT_TRUE(u >= bb[0] && u <= bb[2] && v >= bb[1] && v <= bb[3]);
    }
    // The frame is pca_frame() of the object's points with `up` = the fitted plane normal.
    catmanip::perception::PcaParams pp;
    pp.up = s.plane.coefficients.head<3>();
    const catmanip::perception::PcaFrame ref_frame =
        catmanip::perception::pca_frame(view(catmanip::test::take_rows(r.cloud.points, s.objects[o].indices)), pp);
    EXPECT_LT((s.objects[o].frame.T_camera_object - ref_frame.T_camera_object).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((s.objects[o].frame.extents - ref_frame.extents).cwiseAbs().maxCoeff(), 1e-12);
    // The first axis of every box is close to one of the box's edges (within about 25 degrees: only the
    // visible faces above min_height are seen, which tilts the axes of the near-cubic box 2).
    const Eigen::Matrix3d Rb = s.objects[o].frame.T_camera_object.block<3, 3>(0, 0);
    const Eigen::Matrix3d box_axes = r.R_cw * box.rotation();
    EXPECT_GT((box_axes.transpose() * Rb.col(0)).cwiseAbs().maxCoeff(), 0.9);
  }
}

TEST(Scene, SyntheticTableUnorganizedGivesTheSameObjects) {
  const RenderedScene r = render_table_scene(three_boxes());
  const SceneSegmentation org = segment_scene(r.cloud);
  const SceneSegmentation s = segment_scene(view(r.cloud.points), static_cast<int>(r.cloud.points.rows()), 1);
  ASSERT_EQ(s.objects.size(), 3u);
  expect_consistent(s, r.cloud.points.rows());
  for (std::size_t k = 0; k < 3; ++k) {
    double dist = 0;
    const std::size_t o = nearest_object(org, centroid(s, k), dist);
    EXPECT_LT(dist, 0.001);
    EXPECT_EQ(s.objects[k].indices, org.objects[o].indices);
    EXPECT_EQ(s.objects[k].bbox, (std::array<int, 4>{0, 0, 0, 0}));
  }
  EXPECT_THROW(segment_scene(view(r.cloud.points), 640, 481), std::invalid_argument);
}

TEST(Scene, OnlyAPlaneGivesNoObjects) {
  const RenderedScene r = render_table_scene({});
  const SceneSegmentation s = segment_scene(r.cloud);
  EXPECT_TRUE(s.objects.empty());
  EXPECT_EQ(s.segmentation.num_objects, 0);
  EXPECT_LT(angle_deg(s.plane.coefficients.head<3>(), r.plane.head<3>()), 1.0);
  EXPECT_EQ(s.plane.num_inliers, catmanip::test::count_finite(r.cloud.points));
  const std::string json = to_json(s);
  EXPECT_TRUE(JsonChecker(json).valid()) << json;
  EXPECT_NE(json.find("\"objects\": []"), std::string::npos) << json;
}

TEST(Scene, NoPlaneAndBadParamsThrow) {
  OrganizedCloud empty;
  empty.width = 4;
  empty.height = 4;
  empty.points = catmanip::test::Points::Constant(16, 3, catmanip::test::kNaN);
  EXPECT_THROW(segment_scene(empty), std::invalid_argument);  // fewer than 3 finite points
  const RenderedScene r = render_table_scene(three_boxes());
  SceneParams p;
  p.segmentation.cluster_tolerance = 0.0;
  EXPECT_THROW(segment_scene(r.cloud, p), std::invalid_argument);
  p = SceneParams{};
  p.plane.min_inlier_fraction = 0.99;
  EXPECT_THROW(segment_scene(r.cloud, p), std::runtime_error);
}

TEST(Scene, ToJsonHasTheDocumentedKeysAndParses) {
  const RenderedScene r = render_table_scene(three_boxes());
  const SceneSegmentation s = segment_scene(r.cloud);
  ASSERT_EQ(s.objects.size(), 3u);
  for (const int indent : {2, 0, 4}) {
    SCOPED_TRACE("indent " + std::to_string(indent));
    const std::string json = to_json(s, indent);
    EXPECT_TRUE(JsonChecker(json).valid()) << json;
    for (const char* key : {"\"plane\": [", "\"num_plane_inliers\"", "\"objects\"", "\"timings_ms\""}) {
      EXPECT_EQ(count_of(json, key), 1) << key;
    }
    for (const char* key : {"\"id\"", "\"num_points\"", "\"centroid\"", "\"T_camera_object\"", "\"extents\"",
                            "\"eigenvalues\"", "\"bbox\"", "\"min_height\"", "\"max_height\""}) {
      EXPECT_EQ(count_of(json, key), 3) << key;
    }
    for (const char* key : {"\"plane\":", "\"segmentation\":", "\"frames\":", "\"total\":"}) {
      EXPECT_GE(count_of(json, key), 1) << key;
    }
    EXPECT_EQ(count_of(json, "nan"), 0);
    EXPECT_EQ(count_of(json, "inf"), 0);
    EXPECT_EQ(count_of(json, "\"num_plane_inliers\": " + std::to_string(s.plane.num_inliers)), 1);
    EXPECT_EQ(count_of(json, "\"num_points\": " + std::to_string(s.objects[1].indices.size())), 1);
    if (indent == 0) {
      EXPECT_EQ(count_of(json, "\n"), 0);  // a single line
    }
  }
}

const OrganizedCloud* real_frame(const char* rel) {
  static std::map<std::string, OrganizedCloud> cache;
  const std::string path = catmanip::test::shared_data(rel);
  if (!std::ifstream(path).good()) return nullptr;
  auto it = cache.find(path);
  if (it == cache.end()) it = cache.emplace(path, read_pcd(path)).first;
  return &it->second;
}

TEST(Scene, RealMilkCartonFrameHasThreeObjects) {
  const OrganizedCloud* cloud = real_frame("real/milk_cartoon_all_small_clorox.pcd");
  if (cloud == nullptr) GTEST_SKIP() << "shared data missing";
  SceneParams p;
  p.segmentation.max_depth = 1.4;  // drops the clutter far behind the containers (z > 1.4 m)
  const SceneSegmentation s = segment_scene(*cloud, p);
  expect_consistent(s, cloud->points.rows());
  ASSERT_EQ(s.objects.size(), 3u) << to_json(s);
  struct Expected {
    const char* name;
    double x, z;
  };
  const Expected want[3] = {
      {"detergent bottle", -0.22, 0.65}, {"milk carton", -0.06, 0.77}, {"bleach bottle", 0.17, 0.69}};
  std::vector<bool> used(3, false);
  for (const auto& w : want) {
    SCOPED_TRACE(w.name);
    std::size_t best = 0;
    double dist = 1e9;
    for (std::size_t k = 0; k < 3; ++k) {
      const Eigen::Vector3d c = centroid(s, k);
      const double d = std::hypot(c.x() - w.x, c.z() - w.z);
      if (d < dist) {
        dist = d;
        best = k;
      }
    }
    EXPECT_LT(dist, 0.05) << centroid(s, best).transpose();
    EXPECT_FALSE(used[best]);
    used[best] = true;
    EXPECT_GT(s.objects[best].indices.size(), 1000u);
    EXPECT_GT(s.objects[best].max_height, 0.1);  // containers, not clutter
  }
  // The floor normal points toward the camera and up in the image (-y).
  EXPECT_GT(s.plane.coefficients[3], 0.0);
  EXPECT_LT(s.plane.coefficients[1], -0.5);
  EXPECT_TRUE(JsonChecker(to_json(s)).valid());
}

TEST(Scene, RealMugFrameHasOneObject) {
  const OrganizedCloud* cloud = real_frame("real/table_scene_mug_stereo_textured.pcd");
  if (cloud == nullptr) GTEST_SKIP() << "shared data missing";
  SceneParams p;
  p.segmentation.min_points = 300;
  const SceneSegmentation s = segment_scene(*cloud, p);
  expect_consistent(s, cloud->points.rows());
  ASSERT_EQ(s.objects.size(), 1u) << to_json(s);
  const Eigen::Vector3d c = centroid(s, 0);
  EXPECT_LT((c - Eigen::Vector3d(0.064, 0.065, 0.755)).norm(), 0.03) << c.transpose();
  EXPECT_GT(s.objects[0].max_height, 0.05);  // a mug is about 10 cm tall
  EXPECT_LT(s.objects[0].max_height, 0.15);
}

}  // namespace
