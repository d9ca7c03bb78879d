// SPDX-License-Identifier: BSD-3-Clause
#include "common.hpp"

#include <cmath>
#include <stdexcept>

namespace catmanip::bindings {

std::string describe(const py::array& a) {
  std::string s = "array of dtype " + std::string(py::str(a.dtype())) + " and shape (";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  s += a.ndim() == 1 ? ",)" : ")";
  if (!(a.flags() & py::array::c_style)) s += ", not C-contiguous";
  return s;
}

namespace {
py::array require_array(const py::object& obj, const char* name, const char* expected) {
  if (!py::isinstance<py::array>(obj)) {
    throw std::invalid_argument(std::string(name) + ": expected " + expected + ", got a " +
                                std::string(py::str(py::type::of(obj).attr("__name__"))));
  }
  return py::reinterpret_borrow<py::array>(obj);
}
}  // namespace

PointsArg points_arg(const py::object& obj, const char* name, bool allow_organized) {
  const char* expected = allow_organized ? "a C-contiguous float32 array of shape (N, 3) or (H, W, 3)"
                                         : "a C-contiguous float32 array of shape (N, 3)";
  py::array a = require_array(obj, name, expected);
  const bool shape_ok = (a.ndim() == 2 && a.shape(1) == 3) || (allow_organized && a.ndim() == 3 && a.shape(2) == 3);
  if (!shape_ok || !a.dtype().is(py::dtype::of<float>()) || !(a.flags() & py::array::c_style)) {
    throw std::invalid_argument(std::string(name) + ": expected " + expected + ", got an " + describe(a) +
                                "; use np.ascontiguousarray(x, dtype=np.float32)");
  }
  PointsArg p;
  p.data = static_cast<const float*>(a.data());
  if (a.ndim() == 3) {
    if (a.shape(0) > (1 << 20) || a.shape(1) > (1 << 20)) {
      throw std::invalid_argument(std::string(name) + ": organized cloud too large: " + describe(a));
    }
    p.height = static_cast<int>(a.shape(0));
    p.width = static_cast<int>(a.shape(1));
    p.rows = static_cast<long>(a.shape(0)) * a.shape(1);
    p.organized = true;
  } else {
    p.rows = static_cast<long>(a.shape(0));
    p.width = static_cast<int>(std::min<long>(p.rows, 1L << 30));
  }
  return p;
}

const std::uint8_t* colors_arg(const py::object& obj, const char* name, long rows) {
  if (obj.is_none()) return nullptr;
  py::array a = require_array(obj, name, "None or a C-contiguous uint8 array of shape (N, 3)");
  const bool shape_ok = (a.ndim() == 2 && a.shape(1) == 3 && a.shape(0) == rows) ||
                        (a.ndim() == 3 && a.shape(2) == 3 && a.shape(0) * a.shape(1) == rows);
  if (!shape_ok || !a.dtype().is(py::dtype::of<std::uint8_t>()) || !(a.flags() & py::array::c_style)) {
    throw std::invalid_argument(std::string(name) + ": expected a C-contiguous uint8 array with " +
                                std::to_string(rows) + " rows of 3 (one RGB colour per point), got an " + describe(a));
  }
  return static_cast<const std::uint8_t*>(a.data());
}

Eigen::Vector4d plane_arg(const py::object& obj, const char* name) {
  py::array a = require_array(obj, name, "a float64 array of shape (4,)");
  if (a.ndim() != 1 || a.shape(0) != 4 || !a.dtype().is(py::dtype::of<double>())) {
    throw std::invalid_argument(std::string(name) + ": expected a float64 array of shape (4,), got an " + describe(a));
  }
  auto v = a.unchecked<double, 1>();
  Eigen::Vector4d p(v(0), v(1), v(2), v(3));
  if (!p.allFinite()) throw std::invalid_argument(std::string(name) + ": expected finite plane coefficients");
  return p;
}

void bind_errors(py::module_& m) {
  // Map C++ exceptions onto the catmanip hierarchy (defined in Python, imported here).
  py::module_ exc = py::module_::import("catmanip.exceptions");
  static py::object input_error = exc.attr("InputError");
  static py::object perception_error = exc.attr("PerceptionError");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const std::invalid_argument& e) {
      py::set_error(input_error, e.what());
    } catch (const std::length_error& e) {
      py::set_error(input_error, e.what());
    } catch (const std::bad_alloc&) {
      py::set_error(perception_error, "out of memory in the perception core; use a smaller input");
    } catch (const std::runtime_error& e) {
      py::set_error(perception_error, e.what());
    }
  });
  (void)m;
}

}  // namespace catmanip::bindings
