// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/pca_frame.hpp"

#include "common.hpp"

namespace catmanip::bindings {

void bind_pca_frame(py::module_& m) {
  py::class_<perception::PcaParams>(m, "PcaParams")
      .def(py::init<>())
      .def_readwrite("reference_axes", &perception::PcaParams::reference_axes)
      .def_readwrite("reference_threshold", &perception::PcaParams::reference_threshold)
      .def_readwrite("up", &perception::PcaParams::up)
      .def_readwrite("skew_threshold", &perception::PcaParams::skew_threshold)
      .def_readwrite("up_threshold", &perception::PcaParams::up_threshold)
      .def_readwrite("view_threshold", &perception::PcaParams::view_threshold);
  m.def(
      "pca_frame",
      [](const py::object& points, const perception::PcaParams& params) {
        const PointsArg p = points_arg(points, "points", false);
        perception::PcaFrame f;
        {
          py::gil_scoped_release release;
          f = perception::pca_frame(p.view(), params);
        }
        return py::make_tuple(f.T_camera_object, f.eigenvalues, f.extents, f.box_center);
      },
      py::arg("points"), py::arg("params"),
      "PCA frame: ((4, 4) T_camera_object, (3,) eigenvalues, (3,) extents, (3,) box centre).");
}

}  // namespace catmanip::bindings
