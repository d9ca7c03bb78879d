// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/knn.hpp"

#include "common.hpp"

namespace catmanip::bindings {

namespace {
py::tuple result_tuple(perception::KnnResult&& r) {
  const auto q = static_cast<py::ssize_t>(r.indices.rows()), k = static_cast<py::ssize_t>(r.indices.cols());
  return py::make_tuple(to_numpy(std::move(r.indices), {q, k}), to_numpy(std::move(r.sq_distances), {q, k}));
}
}  // namespace

void bind_knn(py::module_& m) {
  m.def(
      "knn",
      [](const py::object& reference, const py::object& queries, int k) {
        const PointsArg r = points_arg(reference, "reference", false);
        const PointsArg q = points_arg(queries, "queries", false);
        perception::KnnResult out = interruptible([&](const perception::CancelCheck& cancel) {
          return perception::knn(r.view(), q.view(), k, perception::KnnMethod::kAuto, cancel);
        });
        return result_tuple(std::move(out));
      },
      py::arg("reference"), py::arg("queries"), py::arg("k"),
      "Exact kNN of queries among reference: ((Q, k) int32 indices, (Q, k) float32 squared distances); a kd-tree\n"
      "for small k, brute force for large k; Ctrl-C interrupts it.");
  m.def(
      "knn_self",
      [](const py::object& points, int k, bool exclude_self) {
        const PointsArg p = points_arg(points, "points", false);
        perception::KnnResult out = interruptible([&](const perception::CancelCheck& cancel) {
          return perception::knn_self(p.view(), k, exclude_self, perception::KnnMethod::kAuto, cancel);
        });
        return result_tuple(std::move(out));
      },
      py::arg("points"), py::arg("k"), py::arg("exclude_self") = false,
      "Exact kNN of every point among the same points.");
}

}  // namespace catmanip::bindings
