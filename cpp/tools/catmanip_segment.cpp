// SPDX-License-Identifier: BSD-3-Clause
// catmanip-segment: segment an organized PCD into a support plane and the objects on it.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>

#include "catmanip/perception/pcd_io.hpp"
#include "catmanip/perception/scene.hpp"

namespace {

int usage(const char* argv0, int code) {
  (code == 0 ? std::cout : std::cerr)
      << "usage: " << argv0 << " INPUT.pcd [--json OUT.json] [--threshold M] [--tolerance M] [--min-points N]\n"
      << "       [--max-depth M] [--seed S]\n"
      << "Segments an organized (or unorganized) PCD into its support plane and the objects on it,\n"
      << "prints a table of the objects and writes them as JSON (camera frame, metres).\n";
  return code;
}

bool parse_double(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return end != s && *end == '\0';
}

}  // namespace

int main(int argc, char** argv) {
  using namespace catmanip::perception;
  std::string input, json_path;
  SceneParams params;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::cerr << "catmanip-segment: " << name << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    double v = 0;
    if (a == "-h" || a == "--help") return usage(argv[0], 0);
    if (a == "--json") {
      json_path = value("--json");
    } else if (a == "--threshold" && parse_double(value("--threshold"), v)) {
      params.plane.distance_threshold = v;
    } else if (a == "--tolerance" && parse_double(value("--tolerance"), v)) {
      params.segmentation.cluster_tolerance = v;
    } else if (a == "--min-points" && parse_double(value("--min-points"), v)) {
      params.segmentation.min_points = static_cast<int>(v);
    } else if (a == "--max-depth" && parse_double(value("--max-depth"), v)) {
      params.segmentation.max_depth = v;
    } else if (a == "--seed" && parse_double(value("--seed"), v) && v >= 0) {
      params.plane.seed = static_cast<unsigned>(v);
    } else if (!a.empty() && a[0] != '-' && input.empty()) {
      input = a;
    } else {
      std::cerr << "catmanip-segment: unexpected argument '" << a << "'\n";
      return usage(argv[0], 2);
    }
  }
  if (input.empty()) return usage(argv[0], 2);
  try {
    const OrganizedCloud cloud = read_pcd(input);
    const SceneSegmentation scene = segment_scene(cloud, params);
    const Plane& p = scene.plane.coefficients;
    std::printf("plane: %.4f %.4f %.4f %.4f (%ld inliers)\n", p[0], p[1], p[2], p[3], scene.plane.num_inliers);
    std::printf("%3s %8s %28s %24s\n", "id", "points", "centroid [m]", "extents [m]");
    for (std::size_t k = 0; k < scene.objects.size(); ++k) {
      const auto& o = scene.objects[k];
      const auto c = o.frame.T_camera_object.block<3, 1>(0, 3);
      std::printf("%3zu %8zu %9.4f %9.4f %9.4f %7.3f %7.3f %7.3f\n", k, o.indices.size(), c[0], c[1], c[2],
                  o.frame.extents[0], o.frame.extents[1], o.frame.extents[2]);
    }
    std::printf("%zu objects in %.2f ms\n", scene.objects.size(), scene.timings_ms.at("total"));
    if (!json_path.empty()) {
      std::ofstream out(json_path);
      if (!out) {
        std::cerr << "catmanip-segment: cannot write '" << json_path << "'\n";
        return 1;
      }
      out << to_json(scene);
    }
  } catch (const std::exception& e) {
    std::cerr << "catmanip-segment: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
