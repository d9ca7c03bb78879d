// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/types.hpp"

#include <cmath>
#include <stdexcept>

namespace catmanip::perception {

void CameraIntrinsics::validate() const {
  if (width < 1 || height < 1) {
    throw std::invalid_argument("intrinsics: expected width >= 1 and height >= 1, got " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  if (!(std::isfinite(fx) && std::isfinite(fy) && fx > 0.0 && fy > 0.0)) {
    throw std::invalid_argument("intrinsics: expected finite fx, fy > 0, got fx=" + std::to_string(fx) +
                                " fy=" + std::to_string(fy));
  }
  if (!(std::isfinite(cx) && std::isfinite(cy))) {
    throw std::invalid_argument("intrinsics: expected finite cx, cy, got cx=" + std::to_string(cx) +
                                " cy=" + std::to_string(cy));
  }
}

void CameraIntrinsics::check_image_size(long image_width, long image_height, const std::string& what) const {
  if (image_width != width || image_height != height) {
    throw std::invalid_argument(what + ": expected a " + std::to_string(width) + "x" + std::to_string(height) +
                                " image (width x height) as the intrinsics say, got " +
                                std::to_string(image_width) + "x" + std::to_string(image_height) +
                                "; pass the camera.json recorded with this image");
  }
}

std::string shape_string(long rows, long cols) {
  return "(" + std::to_string(rows) + ", " + std::to_string(cols) + ")";
}

}  // namespace catmanip::perception
