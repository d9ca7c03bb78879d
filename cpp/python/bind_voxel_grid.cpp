// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/voxel_grid.hpp"

#include "common.hpp"

namespace catmanip::bindings {

void bind_voxel_grid(py::module_& m) {
  m.def(
      "voxel_grid",
      [](const py::object& points, const py::object& colors, double leaf_size) {
        const PointsArg p = points_arg(points, "points", true);
        const std::uint8_t* c = colors_arg(colors, "colors", p.rows);
        perception::VoxelGridResult r = interruptible([&](const perception::CancelCheck& cancel) {
          perception::ColorsView cv(c, c ? p.rows : 0, 3);
          return perception::voxel_grid(p.view(), c ? &cv : nullptr, leaf_size, cancel);
        });
        const auto rows = static_cast<py::ssize_t>(r.points.rows());
        py::object colors_out = py::none();
        if (c) colors_out = to_numpy(std::move(r.colors), {rows, 3});
        return py::make_tuple(to_numpy(std::move(r.points), {rows, 3}), colors_out);
      },
      py::arg("points"), py::arg("colors"), py::arg("leaf_size"),
      "Voxel-grid filter: (points (M, 3) float32, colors (M, 3) uint8 or None).");
}

}  // namespace catmanip::bindings
