// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/pcd_io.hpp"

#include "common.hpp"

namespace catmanip::bindings {

void bind_pcd_io(py::module_& m) {
  m.def(
      "read_pcd",
      [](const std::string& path) {
        perception::OrganizedCloud c;
        {
          py::gil_scoped_release release;
          c = perception::read_pcd(path);
        }
        const py::ssize_t h = c.height, w = c.width;
        py::object colors = py::none();
        if (c.has_colors()) colors = to_numpy(std::move(c.colors), {h, w, 3});
        return py::make_tuple(to_numpy(std::move(c.points), {h, w, 3}), colors);
      },
      py::arg("path"), "Reads a PCD: ((H, W, 3) float32 points, (H, W, 3) uint8 colours or None).");
  m.def(
      "write_pcd",
      [](const std::string& path, const py::object& points, const py::object& colors, const std::string& format) {
        const PointsArg p = points_arg(points, "points", true);
        const std::uint8_t* c = colors_arg(colors, "colors", p.rows);
        py::gil_scoped_release release;
        perception::OrganizedCloud cloud;
        cloud.width = p.width;
        cloud.height = p.height;
        cloud.points = p.view();
        if (c) cloud.colors = perception::ColorsView(c, p.rows, 3);
        perception::write_pcd(path, cloud, format);
      },
      py::arg("path"), py::arg("points"), py::arg("colors"), py::arg("format"), "Writes a PCD file.");
}

}  // namespace catmanip::bindings
