// SPDX-License-Identifier: BSD-3-Clause
// Conversions between numpy arrays and the perception core's types. Every array that crosses the
// boundary is checked here (dtype, shape, C-contiguity) so that a bad array is a catmanip error, never a
// crash or a silent copy.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <utility>
#include <vector>

#include "catmanip/perception/cancel.hpp"
#include "catmanip/perception/types.hpp"

namespace catmanip::bindings {

namespace py = pybind11;
using perception::Colors;
using perception::Points;

/// A checked (N, 3) float32 view of a numpy array; organized (H, W, 3) arrays are accepted where
/// `allow_organized` and report their H, W.
struct PointsArg {
  const float* data = nullptr;
  long rows = 0;
  int height = 1;  ///< 1 for (N, 3) input
  int width = 0;   ///< W, or N (capped at 2^30, which the core then rejects) for (N, 3) input
  bool organized = false;
  perception::PointsView view() const { return perception::PointsView(data, rows, 3); }
};

std::string describe(const py::array& a);
PointsArg points_arg(const py::object& obj, const char* name, bool allow_organized);
/// (N, 3) uint8 colours matching `rows`; None gives nullptr data.
const std::uint8_t* colors_arg(const py::object& obj, const char* name, long rows);
/// A (4,) finite float64 plane.
Eigen::Vector4d plane_arg(const py::object& obj, const char* name);

/// Runs `fn(cancel)` with the GIL released. Now and then (see perception::CancelCheck) `cancel` takes the
/// GIL for a moment and runs Python's signal handlers; when one raises (Ctrl-C: KeyboardInterrupt), the
/// computation stops and that exception reaches Python, as after a call that returned.
template <typename F>
auto interruptible(F&& fn) -> decltype(fn(std::declval<const perception::CancelCheck&>())) {
  const perception::CancelCheck cancel = [] {
    py::gil_scoped_acquire gil;
    return PyErr_CheckSignals() != 0;  // the handler's exception stays set for error_already_set
  };
  try {
    py::gil_scoped_release release;
    return fn(cancel);
  } catch (const perception::Cancelled&) {
    throw py::error_already_set();
  }
}

/// Hands an Eigen matrix to numpy without a copy; `shape` must hold rows*cols elements.
template <typename M>
py::array to_numpy(M&& m, std::vector<py::ssize_t> shape) {
  using Plain = std::decay_t<M>;
  auto* heap = new Plain(std::forward<M>(m));
  py::capsule owner(heap, [](void* p) { delete static_cast<Plain*>(p); });
  using Scalar = typename Plain::Scalar;
  return py::array_t<Scalar>(shape, heap->data(), owner);
}

template <typename T>
py::array vector_to_numpy(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  auto* heap = new std::vector<T>(std::move(v));
  py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, heap->data(), owner);
}

void bind_errors(py::module_& m);
void bind_depth(py::module_& m);
void bind_voxel_grid(py::module_& m);
void bind_plane(py::module_& m);
void bind_segmentation(py::module_& m);
void bind_knn(py::module_& m);
void bind_pca_frame(py::module_& m);
void bind_resample(py::module_& m);
void bind_pcd_io(py::module_& m);
void bind_scene(py::module_& m);
void bind_stock_pipeline(py::module_& m);

}  // namespace catmanip::bindings
