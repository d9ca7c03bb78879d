// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/segmentation.hpp"

#include <stdexcept>

#include "common.hpp"

namespace catmanip::bindings {

void bind_segmentation(py::module_& m) {
  py::class_<perception::SegmentationParams>(m, "SegmentationParams")
      .def(py::init<>())
      .def_readwrite("min_height", &perception::SegmentationParams::min_height)
      .def_readwrite("max_height", &perception::SegmentationParams::max_height)
      .def_readwrite("cluster_tolerance", &perception::SegmentationParams::cluster_tolerance)
      .def_readwrite("min_points", &perception::SegmentationParams::min_points)
      .def_readwrite("max_points", &perception::SegmentationParams::max_points)
      .def_readwrite("max_extent", &perception::SegmentationParams::max_extent)
      .def_readwrite("max_pixel_gap", &perception::SegmentationParams::max_pixel_gap)
      .def_readwrite("bridge_radius", &perception::SegmentationParams::bridge_radius)
      .def_readwrite("max_depth", &perception::SegmentationParams::max_depth);
  m.def(
      "segment_organized",
      [](const py::object& points, const py::object& plane, const perception::SegmentationParams& params) {
        const PointsArg p = points_arg(points, "points", true);
        if (!p.organized) throw std::invalid_argument("points: expected an organized (H, W, 3) cloud, got (N, 3)");
        const Eigen::Vector4d pl = plane_arg(plane, "plane");
        perception::Segmentation seg = interruptible([&](const perception::CancelCheck& cancel) {
          return perception::segment_organized(p.view(), p.width, p.height, pl, params, cancel);
        });
        return py::make_tuple(vector_to_numpy(std::move(seg.labels), {p.height, p.width}), seg.num_objects);
      },
      py::arg("points"), py::arg("plane"), py::arg("params"),
      "Organized segmentation: ((H, W) int32 labels, -1 for none; number of objects).");
  m.def(
      "euclidean_clusters",
      [](const py::object& points, const py::object& plane, const perception::SegmentationParams& params) {
        const PointsArg p = points_arg(points, "points", false);
        const Eigen::Vector4d pl = plane.is_none() ? Eigen::Vector4d::Zero() : plane_arg(plane, "plane");
        perception::Segmentation seg = interruptible([&](const perception::CancelCheck& cancel) {
          return perception::euclidean_clusters(p.view(), pl, params, cancel);
        });
        return py::make_tuple(vector_to_numpy(std::move(seg.labels), {p.rows}), seg.num_objects);
      },
      py::arg("points"), py::arg("plane"), py::arg("params"),
      "PCL Euclidean clustering: ((N,) int32 labels, -1 for none; number of objects).");
}

}  // namespace catmanip::bindings
