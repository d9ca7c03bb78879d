// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/scene.hpp"

#include "common.hpp"

namespace catmanip::bindings {

void bind_scene(py::module_& m) {
  py::class_<perception::SceneParams>(m, "SceneParams")
      .def(py::init<>())
      .def_readwrite("plane", &perception::SceneParams::plane)
      .def_readwrite("segmentation", &perception::SceneParams::segmentation)
      .def_readwrite("pca", &perception::SceneParams::pca);
  m.def(
      "segment_scene",
      [](const py::object& points, const perception::SceneParams& params) {
        const PointsArg p = points_arg(points, "points", true);
        perception::SceneSegmentation s = interruptible([&](const perception::CancelCheck& cancel) {
          return perception::segment_scene(p.view(), p.width, p.height, params, cancel);
        });
        std::vector<py::ssize_t> shape = p.organized ? std::vector<py::ssize_t>{p.height, p.width}
                                                     : std::vector<py::ssize_t>{p.rows};
        py::list objects;
        for (auto& o : s.objects) {
          const auto n = static_cast<py::ssize_t>(o.indices.size());
          objects.append(py::dict(py::arg("indices") = vector_to_numpy(std::move(o.indices), {n}),
                                  py::arg("T_camera_object") = o.frame.T_camera_object,
                                  py::arg("eigenvalues") = o.frame.eigenvalues, py::arg("extents") = o.frame.extents,
                                  py::arg("box_center") = o.frame.box_center, py::arg("bbox") = o.bbox,
                                  py::arg("min_height") = o.min_height, py::arg("max_height") = o.max_height));
        }
        py::dict out;
        out["plane"] = s.plane.coefficients;
        out["plane_inliers"] = vector_to_numpy(std::move(s.plane.inliers), shape).attr("view")("bool");
        out["num_plane_inliers"] = s.plane.num_inliers;
        out["plane_rms"] = s.plane.rms;
        out["labels"] = vector_to_numpy(std::move(s.segmentation.labels), shape);
        out["objects"] = objects;
        out["timings_ms"] = s.timings_ms;
        return out;
      },
      py::arg("points"), py::arg("params"), "Whole-frame segmentation (raw results; see catmanip.perception).");
}

}  // namespace catmanip::bindings
