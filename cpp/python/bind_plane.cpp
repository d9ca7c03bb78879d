// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/plane.hpp"

#include "common.hpp"

namespace catmanip::bindings {

void bind_plane(py::module_& m) {
  py::class_<perception::PlaneFitParams>(m, "PlaneFitParams")
      .def(py::init<>())
      .def_readwrite("distance_threshold", &perception::PlaneFitParams::distance_threshold)
      .def_readwrite("max_iterations", &perception::PlaneFitParams::max_iterations)
      .def_readwrite("seed", &perception::PlaneFitParams::seed)
      .def_readwrite("max_samples", &perception::PlaneFitParams::max_samples)
      .def_readwrite("min_inlier_fraction", &perception::PlaneFitParams::min_inlier_fraction)
      .def_readwrite("axis", &perception::PlaneFitParams::axis)
      .def_readwrite("eps_angle", &perception::PlaneFitParams::eps_angle);
  m.def(
      "fit_plane",
      [](const py::object& points, const perception::PlaneFitParams& params) {
        const PointsArg p = points_arg(points, "points", true);
        perception::PlaneFit fit;
        {
          py::gil_scoped_release release;
          fit = perception::fit_plane(p.view(), params);
        }
        std::vector<py::ssize_t> shape = p.organized ? std::vector<py::ssize_t>{p.height, p.width}
                                                     : std::vector<py::ssize_t>{p.rows};
        py::array mask = vector_to_numpy(std::move(fit.inliers), shape).attr("view")("bool");
        return py::make_tuple(fit.coefficients, mask, fit.num_inliers, fit.rms);
      },
      py::arg("points"), py::arg("params"),
      "RANSAC plane: ((4,) float64 plane, inlier mask (bool), number of inliers, rms).");
}

}  // namespace catmanip::bindings
