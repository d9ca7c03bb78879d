// SPDX-License-Identifier: BSD-3-Clause
// catmanip._perception: the private compiled module. Users import catmanip.perception instead.
#include "common.hpp"

PYBIND11_MODULE(_perception, m) {
  using namespace catmanip::bindings;
  m.doc() = "Private bindings of the catmanip C++ perception core; use catmanip.perception.";
  bind_errors(m);
  bind_depth(m);
  bind_voxel_grid(m);
  bind_plane(m);
  bind_segmentation(m);
  bind_knn(m);
  bind_pca_frame(m);
  bind_resample(m);
  bind_pcd_io(m);
  bind_scene(m);
  bind_stock_pipeline(m);
}
