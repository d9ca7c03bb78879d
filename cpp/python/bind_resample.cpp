// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/resample.hpp"

#include "common.hpp"

namespace catmanip::bindings {

void bind_resample(py::module_& m) {
  m.def(
      "farthest_point_sampling",
      [](const py::object& points, long count) {
        const PointsArg p = points_arg(points, "points", false);
        std::vector<std::int64_t> idx = interruptible([&](const perception::CancelCheck& cancel) {
          return perception::farthest_point_sampling(p.view(), count, cancel);
        });
        const auto n = static_cast<py::ssize_t>(idx.size());
        return vector_to_numpy(std::move(idx), {n});
      },
      py::arg("points"), py::arg("count"), "Farthest point sampling: (count,) int64 indices.");
  m.def(
      "random_sampling",
      [](long num_points, long count, std::uint64_t seed) {
        std::vector<std::int64_t> idx = perception::random_sampling(num_points, count, seed);
        const auto n = static_cast<py::ssize_t>(idx.size());
        return vector_to_numpy(std::move(idx), {n});
      },
      py::arg("num_points"), py::arg("count"), py::arg("seed"), "Seeded random sampling: (count,) int64 indices.");
}

}  // namespace catmanip::bindings
