// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/depth.hpp"

#include <stdexcept>

#include "common.hpp"

namespace catmanip::bindings {

void bind_depth(py::module_& m) {
  m.def(
      "depth_to_cloud",
      [](const py::object& depth_obj, int width, int height, double fx, double fy, double cx, double cy,
         double depth_scale, double min_depth, double max_depth) {
        if (!py::isinstance<py::array>(depth_obj)) {
          throw std::invalid_argument("depth: expected a (H, W) uint16 or float32 array");
        }
        auto depth = py::reinterpret_borrow<py::array>(depth_obj);
        const bool u16 = depth.dtype().is(py::dtype::of<std::uint16_t>());
        const bool f32 = depth.dtype().is(py::dtype::of<float>());
        if (depth.ndim() != 2 || !(u16 || f32) || !(depth.flags() & py::array::c_style)) {
          throw std::invalid_argument("depth: expected a C-contiguous (H, W) uint16 or float32 array, got an " +
                                      describe(depth));
        }
        const perception::CameraIntrinsics K{width, height, fx, fy, cx, cy};
        K.check_image_size(static_cast<long>(depth.shape(1)), static_cast<long>(depth.shape(0)), "depth");
        perception::OrganizedCloud cloud;
        {
          py::gil_scoped_release release;
          cloud = u16 ? perception::depth_to_cloud(static_cast<const std::uint16_t*>(depth.data()), K, depth_scale,
                                                   min_depth, max_depth)
                      : perception::depth_to_cloud(static_cast<const float*>(depth.data()), K, depth_scale, min_depth,
                                                   max_depth);
        }
        return to_numpy(std::move(cloud.points), {height, width, 3});
      },
      py::arg("depth"), py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"), py::arg("cx"),
      py::arg("cy"), py::arg("depth_scale"), py::arg("min_depth") = 0.0, py::arg("max_depth") = 1e9,
      "Back-projects a (H, W) depth image to an organized (H, W, 3) float32 cloud (NaN where invalid).");
}

}  // namespace catmanip::bindings
