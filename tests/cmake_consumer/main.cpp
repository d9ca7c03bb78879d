// SPDX-License-Identifier: BSD-3-Clause
// Consumer of the installed catmanip::perception package: builds a synthetic table + box cloud, runs
// fit_plane, pca_frame and knn_self, prints the results and returns 0 only if they match the known answers.
#include <catmanip/perception/knn.hpp>
#include <catmanip/perception/pca_frame.hpp>
#include <catmanip/perception/plane.hpp>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <vector>

namespace cp = catmanip::perception;

namespace {

int failures = 0;

void check(bool ok, const char* what) {
  std::printf("  [%s] %s\n", ok ? " ok " : "FAIL", what);
  if (!ok) ++failures;
}

cp::PointsView view(const cp::Points& p) { return cp::PointsView(p.data(), p.rows(), 3); }

/// Points on the surface of an axis-aligned box (all six faces, a symmetric grid of spacing h).
std::vector<Eigen::Vector3d> box_surface(const Eigen::Vector3d& centre, const Eigen::Vector3d& size, double h) {
  std::vector<Eigen::Vector3d> out;
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const int nb = static_cast<int>(std::lround(size[b] / h)), nc = static_cast<int>(std::lround(size[c] / h));
    for (int s = -1; s <= 1; s += 2) {
      for (int i = 0; i <= nb; ++i) {
        for (int j = 0; j <= nc; ++j) {
          Eigen::Vector3d p = centre;
          p[a] += 0.5 * s * size[a];
          p[b] += -0.5 * size[b] + size[b] * i / nb;
          p[c] += -0.5 * size[c] + size[c] * j / nc;
          out.push_back(p);
        }
      }
    }
  }
  return out;
}

}  // namespace

int main() {
  try {
    // Camera frame (x right, y down, z forward). Table: the plane y = 0.5 (normal toward the camera
    // (0, -1, 0), d = 0.5), sampled on a 61 x 61 grid. Box: 0.12 x 0.04 x 0.08 m (x, y, z) standing on it.
    std::vector<Eigen::Vector3d> table, box;
    for (int i = 0; i <= 60; ++i) {
      for (int j = 0; j <= 60; ++j) table.emplace_back(-0.3 + 0.01 * i, 0.5, 0.6 + 0.01 * j);
    }
    const Eigen::Vector3d centre(0.05, 0.48, 0.9), size(0.12, 0.04, 0.08);
    box = box_surface(centre, size, 0.01);
    cp::Points cloud(static_cast<long>(table.size() + box.size()), 3);
    long row = 0;
    for (const auto& p : table) cloud.row(row++) = p.cast<float>().transpose();
    for (const auto& p : box) cloud.row(row++) = p.cast<float>().transpose();
    // Reference inlier count: every point within the 1 cm threshold of the true plane.
    long expected_inliers = 0;
    for (long i = 0; i < cloud.rows(); ++i) expected_inliers += std::fabs(cloud(i, 1) - 0.5f) <= 0.01f ? 1 : 0;

    std::printf("fit_plane on %ld points (%zu table, %zu box)\n", static_cast<long>(cloud.rows()), table.size(),
                box.size());
    const cp::PlaneFit fit = cp::fit_plane(view(cloud));
    const Eigen::Vector4d& c = fit.coefficients;
    std::printf("  plane (%.6f, %.6f, %.6f, %.6f), %ld inliers (expected %ld), rms %.2e m\n", c[0], c[1], c[2], c[3],
                fit.num_inliers, expected_inliers, fit.rms);
    const double angle = std::acos(std::min(1.0, -c[1])) * 180.0 / M_PI;
    check(angle < 0.1, "normal within 0.1 deg of (0, -1, 0)");
    // The least-squares refinement also sees the lowest centimetre of the box sides (inliers within 1 cm),
    // which pulls d by about 0.1 mm.
    check(std::fabs(c[3] - 0.5) < 5e-4, "d = 0.5 m within 0.5 mm");
    check(fit.num_inliers == expected_inliers, "inlier count matches the points within 1 cm of y = 0.5");

    // PCA of the (symmetric) box surface: x = +sensor x (rule 4: perpendicular to the view), y = the
    // 0.08 m edge toward the sensor (-z, rule 3), z = x cross y = +y (down).
    cp::Points box_pts(static_cast<long>(box.size()), 3);
    for (std::size_t i = 0; i < box.size(); ++i) box_pts.row(static_cast<long>(i)) = box[i].cast<float>().transpose();
    const cp::PcaFrame f = cp::pca_frame(view(box_pts));
    const Eigen::Matrix4d& T = f.T_camera_object;
    std::printf("pca_frame on %d box points\n  x (%.6f, %.6f, %.6f)  y (%.6f, %.6f, %.6f)  z (%.6f, %.6f, %.6f)\n",
                f.num_points, T(0, 0), T(1, 0), T(2, 0), T(0, 1), T(1, 1), T(2, 1), T(0, 2), T(1, 2), T(2, 2));
    std::printf("  centroid (%.6f, %.6f, %.6f)  extents (%.6f, %.6f, %.6f)\n", T(0, 3), T(1, 3), T(2, 3),
                f.extents[0], f.extents[1], f.extents[2]);
    Eigen::Matrix3d R_want;
    R_want.col(0) = Eigen::Vector3d(1, 0, 0);
    R_want.col(1) = Eigen::Vector3d(0, 0, -1);
    R_want.col(2) = Eigen::Vector3d(0, 1, 0);
    check((T.block<3, 3>(0, 0) - R_want).cwiseAbs().maxCoeff() < 1e-6, "axes (1,0,0), (0,0,-1), (0,1,0)");
    check(std::fabs(T.block<3, 3>(0, 0).determinant() - 1.0) < 1e-9, "right-handed, det = +1");
    check((T.block<3, 1>(0, 3) - centre).norm() < 1e-6, "centroid = box centre");
    check((f.extents - Eigen::Vector3d(0.12, 0.08, 0.04)).cwiseAbs().maxCoeff() < 1e-6, "extents 0.12, 0.08, 0.04");

    // kNN on a 5 x 5 grid of spacing 0.5 (exact in float): the centre point (index 12) has itself, then its
    // four neighbours at squared distance 0.25, ties broken by index.
    cp::Points grid(25, 3);
    for (int i = 0; i < 25; ++i) grid.row(i) << 0.5f * static_cast<float>(i % 5), 0.5f * static_cast<float>(i / 5), 1.f;
    const cp::KnnResult nn = cp::knn_self(view(grid), 5);
    const cp::KnnResult nx = cp::knn_self(view(grid), 3, true);
    std::printf("knn_self k=5 of point 12: %d %d %d %d %d (d2 %g %g %g %g %g)\n", nn.indices(12, 0), nn.indices(12, 1),
                nn.indices(12, 2), nn.indices(12, 3), nn.indices(12, 4), nn.sq_distances(12, 0),
                nn.sq_distances(12, 1), nn.sq_distances(12, 2), nn.sq_distances(12, 3), nn.sq_distances(12, 4));
    const int want[5] = {12, 7, 11, 13, 17};
    bool same = true;
    for (int j = 0; j < 5; ++j) {
      same = same && nn.indices(12, j) == want[j] && nn.sq_distances(12, j) == (j ? 0.25f : 0.f);
    }
    check(same, "neighbours 12, 7, 11, 13, 17 at 0, 0.25, 0.25, 0.25, 0.25");
    // Corner 0 without itself: 1 and 5 at 0.25, then 6 at 0.5.
    std::printf("knn_self k=3 exclude_self of point 0: %d %d %d (d2 %g %g %g)\n", nx.indices(0, 0), nx.indices(0, 1),
                nx.indices(0, 2), nx.sq_distances(0, 0), nx.sq_distances(0, 1), nx.sq_distances(0, 2));
    check(nx.indices(0, 0) == 1 && nx.indices(0, 1) == 5 && nx.indices(0, 2) == 6 && nx.sq_distances(0, 2) == 0.5f,
          "corner neighbours 1, 5, 6");
  } catch (const std::exception& e) {
    std::printf("unexpected exception: %s\n", e.what());
    return 2;
  }
  std::printf("%s\n", failures == 0 ? "catmanip consumer: all known answers match" : "catmanip consumer: FAILED");
  return failures == 0 ? 0 : 1;
}
