// SPDX-License-Identifier: BSD-3-Clause
// segment_organized() and euclidean_clusters() on a ray-cast table scene with boxes at known places.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <vector>

#include "catmanip/perception/segmentation.hpp"
#include "test_helpers.hpp"

namespace {

using catmanip::perception::euclidean_clusters;
using catmanip::perception::segment_organized;
using catmanip::perception::Segmentation;
using catmanip::perception::SegmentationParams;
using catmanip::test::Box;
using catmanip::test::mean_of;
using catmanip::test::RenderedScene;
using catmanip::test::render_table_scene;
using catmanip::test::three_boxes;
using catmanip::test::view;
using catmanip::test::visible_box_pixels;
using catmanip::test::with_label;

const RenderedScene& scene3() {
  static const RenderedScene s = render_table_scene(three_boxes());
  return s;
}

/// The label that the pixels `idx` carry; fails unless they all carry the same one.
int common_label(const Segmentation& seg, const std::vector<long>& idx) {
  std::map<int, long> votes;
  for (const long i : idx) ++votes[seg.labels[static_cast<std::size_t>(i)]];
  EXPECT_EQ(votes.size(), 1u) << "the pixels of one box carry " << votes.size() << " labels";
  return votes.begin()->first;
}

/// Checks that `seg` holds exactly the boxes of `s` (by their visible pixels) and returns box -> label.
std::vector<int> expect_boxes_found(const RenderedScene& s, const Segmentation& seg, int num_boxes) {
  EXPECT_EQ(seg.num_objects, num_boxes);
  EXPECT_EQ(seg.labels.size(), s.hit.size());
  std::vector<int> label_of(static_cast<std::size_t>(num_boxes), -1);
  std::set<int> used;
  for (int k = 0; k < num_boxes; ++k) {
    SCOPED_TRACE("box " + std::to_string(k));
    const std::vector<long> ref = visible_box_pixels(s, k);
    EXPECT_GT(ref.size(), 100u);
    const int l = common_label(seg, ref);
    EXPECT_GE(l, 0);
    EXPECT_LT(l, seg.num_objects);
    EXPECT_TRUE(used.insert(l).second) << "two boxes share label " << l;
    label_of[static_cast<std::size_t>(k)] = l;
    const std::vector<long> got = with_label(seg.labels, l);
    EXPECT_EQ(got, ref);  // the object is exactly the visible part of the box above min_height
    const Eigen::Vector3d c_ref = mean_of(s.cloud.points, ref), c_got = mean_of(s.cloud.points, got);
    EXPECT_LT((c_got - c_ref).norm(), 0.003) << "centroid " << c_got.transpose() << " vs " << c_ref.transpose();
  }
  // Table and empty pixels are not objects.
  for (std::size_t i = 0; i < s.hit.size(); ++i) {
    if (s.hit[i] < 0) {
      EXPECT_EQ(seg.labels[i], -1) << "pixel " << i << " (hit " << s.hit[i] << ")";
      if (seg.labels[i] != -1) break;
    }
  }
  return label_of;
}

TEST(Segmentation, OrganizedFindsTheThreeBoxes) {
  const RenderedScene& s = scene3();
  const Segmentation seg = segment_organized(s.cloud, s.plane);
  expect_boxes_found(s, seg, 3);
  // Objects are numbered in the row-major order of their first pixel.
  std::vector<long> first(3, -1);
  for (long i = 0; i < static_cast<long>(seg.labels.size()); ++i) {
    const int l = seg.labels[static_cast<std::size_t>(i)];
    if (l >= 0 && first[static_cast<std::size_t>(l)] < 0) first[static_cast<std::size_t>(l)] = i;
  }
  EXPECT_LT(first[0], first[1]);
  EXPECT_LT(first[1], first[2]);
  // The view overload gives the same labels.
  const Segmentation seg2 = segment_organized(view(s.cloud.points), s.cloud.width, s.cloud.height, s.plane);
  EXPECT_EQ(seg2.labels, seg.labels);
}

TEST(Segmentation, EuclideanClustersFindTheSameObjectsUnorganized) {
  const RenderedScene& s = scene3();
  const Segmentation org = segment_organized(s.cloud, s.plane);
  const Segmentation seg = euclidean_clusters(view(s.cloud.points), s.plane);
  const std::vector<int> label_of = expect_boxes_found(s, seg, 3);
  // Numbered by decreasing size.
  std::vector<std::size_t> sizes;
  for (int l = 0; l < seg.num_objects; ++l) sizes.push_back(with_label(seg.labels, l).size());
  EXPECT_TRUE(std::is_sorted(sizes.rbegin(), sizes.rend()));
  // Same point sets as the organized path.
  for (int k = 0; k < 3; ++k) {
    const std::vector<long> ref = visible_box_pixels(s, k);
    EXPECT_EQ(with_label(seg.labels, label_of[static_cast<std::size_t>(k)]),
              with_label(org.labels, org.labels[static_cast<std::size_t>(ref.front())]));
  }
}

TEST(Segmentation, MinPointsDropsATinyObject) {
  std::vector<Box> boxes = three_boxes();
  boxes.push_back(Box{Eigen::Vector2d(0.05, -0.15), 0.0, Eigen::Vector3d(0.02, 0.02, 0.025)});
  const RenderedScene s = render_table_scene(boxes);
  const long tiny = static_cast<long>(visible_box_pixels(s, 3).size());
  long smallest_box = 1 << 30;
  for (int k = 0; k < 3; ++k) smallest_box = std::min<long>(smallest_box, visible_box_pixels(s, k).size());
  ASSERT_GT(tiny, 10);
  ASSERT_GT(smallest_box, tiny + 1);
  SegmentationParams p;
  p.min_points = static_cast<int>(tiny);  // just kept
  expect_boxes_found(s, segment_organized(s.cloud, s.plane, p), 4);
  expect_boxes_found(s, euclidean_clusters(view(s.cloud.points), s.plane, p), 4);
  p.min_points = static_cast<int>(tiny + 1);  // just dropped
  for (const Segmentation& seg : {segment_organized(s.cloud, s.plane, p),
                                  euclidean_clusters(view(s.cloud.points), s.plane, p)}) {
    EXPECT_EQ(seg.num_objects, 3);
    for (const long i : visible_box_pixels(s, 3)) ASSERT_EQ(seg.labels[static_cast<std::size_t>(i)], -1);
    for (int k = 0; k < 3; ++k) EXPECT_GE(common_label(seg, visible_box_pixels(s, k)), 0);
  }
  // max_points drops the biggest clusters the same way.
  long largest_box = 0;
  for (int k = 0; k < 3; ++k) largest_box = std::max<long>(largest_box, visible_box_pixels(s, k).size());
  p.min_points = static_cast<int>(tiny);
  p.max_points = static_cast<int>(largest_box - 1);
  EXPECT_EQ(segment_organized(s.cloud, s.plane, p).num_objects, 3);
  EXPECT_EQ(euclidean_clusters(view(s.cloud.points), s.plane, p).num_objects, 3);
}

TEST(Segmentation, BridgeJoinsAnObjectCutByABandOfMissingDepth) {
  RenderedScene s = render_table_scene(three_boxes());
  // Columns of box 0, and a 4-pixel band of NaN through its middle (all rows).
  const std::vector<long> box0 = visible_box_pixels(s, 0);
  int u_min = s.cloud.width, u_max = 0;
  for (const long i : box0) {
    u_min = std::min(u_min, static_cast<int>(i % s.cloud.width));
    u_max = std::max(u_max, static_cast<int>(i % s.cloud.width));
  }
  const int u0 = (u_min + u_max) / 2 - 2;
  for (int v = 0; v < s.cloud.height; ++v) {
    for (int u = u0; u < u0 + 4; ++u) {
      const long i = static_cast<long>(v) * s.cloud.width + u;
      s.cloud.points.row(i).setConstant(catmanip::test::kNaN);
      s.hit[static_cast<std::size_t>(i)] = -2;
    }
  }
  const std::vector<long> left_right = visible_box_pixels(s, 0);
  long left = 0;
  for (const long i : left_right) left += (i % s.cloud.width) < u0 ? 1 : 0;
  ASSERT_GT(left, 200);
  ASSERT_GT(static_cast<long>(left_right.size()) - left, 200);

  SegmentationParams p;  // max_pixel_gap 2 cannot step over 4 missing columns, bridge_radius 6 can
  const Segmentation joined = segment_organized(s.cloud, s.plane, p);
  EXPECT_EQ(joined.num_objects, 3);
  expect_boxes_found(s, joined, 3);

  p.bridge_radius = 0;
  const Segmentation split = segment_organized(s.cloud, s.plane, p);
  EXPECT_EQ(split.num_objects, 4);
  std::set<int> labels;
  for (const long i : left_right) labels.insert(split.labels[static_cast<std::size_t>(i)]);
  EXPECT_EQ(labels.size(), 2u);
  EXPECT_EQ(labels.count(-1), 0u);

  // A wide enough band (14 columns) defeats the bridge too.
  for (int v = 0; v < s.cloud.height; ++v) {
    for (int u = u0 - 5; u < u0 + 9; ++u) {
      s.cloud.points.row(static_cast<long>(v) * s.cloud.width + u).setConstant(catmanip::test::kNaN);
    }
  }
  p.bridge_radius = 6;
  EXPECT_EQ(segment_organized(s.cloud, s.plane, p).num_objects, 4);
}

TEST(Segmentation, DepthExtentAndPlaneSideFilters) {
  const RenderedScene& s = scene3();
  SegmentationParams p;
  p.max_depth = 0.5;  // every box is farther than 0.5 m
  const Segmentation near = segment_organized(s.cloud, s.plane, p);
  EXPECT_EQ(near.num_objects, 0);
  EXPECT_TRUE(std::all_of(near.labels.begin(), near.labels.end(), [](int l) { return l == -1; }));
  EXPECT_EQ(euclidean_clusters(view(s.cloud.points), s.plane, p).num_objects, 0);

  p = SegmentationParams{};
  p.max_extent = 0.05;  // every box is larger than 5 cm
  EXPECT_EQ(segment_organized(s.cloud, s.plane, p).num_objects, 0);
  EXPECT_EQ(euclidean_clusters(view(s.cloud.points), s.plane, p).num_objects, 0);

  // With the normal flipped the boxes are below the plane: no candidates at all.
  const catmanip::test::Plane flipped = -s.plane;
  EXPECT_EQ(segment_organized(s.cloud, flipped).num_objects, 0);
  EXPECT_EQ(euclidean_clusters(view(s.cloud.points), flipped).num_objects, 0);

  // max_height 0.08 cuts the tall box (0.15 m) to its lower part, which is still one object.
  p = SegmentationParams{};
  p.max_height = 0.08;
  const Segmentation low = segment_organized(s.cloud, s.plane, p);
  EXPECT_EQ(low.num_objects, 3);
  EXPECT_EQ(with_label(low.labels, low.labels[static_cast<std::size_t>(visible_box_pixels(s, 0, 0.01, 0.08).front())]),
            visible_box_pixels(s, 0, 0.01, 0.08));
}

TEST(Segmentation, InvalidParametersThrow) {
  const RenderedScene& s = scene3();
  std::vector<SegmentationParams> bad(13);
  bad[0].min_height = 0.5;
  bad[0].max_height = 0.5;
  bad[1].min_height = std::nan("");
  bad[2].cluster_tolerance = 0.0;
  bad[3].cluster_tolerance = -0.01;
  bad[4].min_points = 0;
  bad[5].min_points = 10;
  bad[5].max_points = 9;
  bad[6].max_extent = 0.0;
  bad[7].max_pixel_gap = 0;
  bad[8].max_pixel_gap = 5;
  bad[9].bridge_radius = -1;
  bad[10].bridge_radius = 17;
  bad[11].max_depth = 0.0;
  bad[12].max_height = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < bad.size(); ++k) {
    SCOPED_TRACE("case " + std::to_string(k));
    EXPECT_THROW(catmanip::perception::validate(bad[k]), std::invalid_argument);
    EXPECT_THROW(segment_organized(s.cloud, s.plane, bad[k]), std::invalid_argument);
    EXPECT_THROW(euclidean_clusters(view(s.cloud.points), s.plane, bad[k]), std::invalid_argument);
  }
  EXPECT_NO_THROW(catmanip::perception::validate(SegmentationParams{}));
  // Planes without a unit normal, and wrong sizes.
  const catmanip::test::Plane twice = 2.0 * s.plane, zero = catmanip::test::Plane::Zero();
  catmanip::test::Plane nan_plane = s.plane;
  nan_plane[3] = std::nan("");
  EXPECT_THROW(segment_organized(s.cloud, twice), std::invalid_argument);
  EXPECT_THROW(segment_organized(s.cloud, zero), std::invalid_argument);  // zero only allowed unorganized
  EXPECT_THROW(segment_organized(s.cloud, nan_plane), std::invalid_argument);
  EXPECT_THROW(euclidean_clusters(view(s.cloud.points), twice), std::invalid_argument);
  EXPECT_THROW(segment_organized(view(s.cloud.points), 640, 479, s.plane), std::invalid_argument);
  EXPECT_THROW(segment_organized(view(s.cloud.points), 0, 480, s.plane), std::invalid_argument);
}

}  // namespace
