// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/pcd_io.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace catmanip::perception {
namespace {

struct PcdHeader {
  std::vector<std::string> fields;
  long point_size = 0;
  long width = 0, height = 0, points = 0;
  std::string data;
  std::streamoff data_offset = 0;
};

/// Replaces bytes outside printable ASCII, so that text copied from a corrupt file stays valid UTF-8.
std::string printable(const std::string& text) {
  std::string out = text.substr(0, 200);
  for (char& c : out) {
    if (c < 32 || c > 126) c = '?';
  }
  return out;
}

std::runtime_error bad_file(const std::string& path, const std::string& why) {
  return std::runtime_error("read_pcd: cannot read '" + path + "': " + printable(why) +
                            "; expected a PCD v0.7 file with x, y, z (and optionally rgb/rgba) fields");
}

/// Parses and checks the header, and that the file holds as many bytes as the header promises.
PcdHeader check_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw bad_file(path, "the file does not exist or is not readable");
  in.seekg(0, std::ios::end);
  const std::streamoff file_size = in.tellg();
  in.seekg(0);
  PcdHeader h;
  std::vector<long> sizes, counts;
  std::vector<std::string> types;
  std::string line;
  bool have_data = false;
  int lines = 0;
  while (!have_data && std::getline(in, line)) {
    if (++lines > 64) throw bad_file(path, "no DATA line in the first 64 lines (not a PCD file?)");
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "FIELDS") {
      for (std::string f; ls >> f;) h.fields.push_back(f);
    } else if (key == "SIZE") {
      for (long v; ls >> v;) sizes.push_back(v);
    } else if (key == "TYPE") {
      for (std::string t; ls >> t;) types.push_back(t);
    } else if (key == "COUNT") {
      for (long v; ls >> v;) counts.push_back(v);
    } else if (key == "WIDTH") {
      ls >> h.width;
    } else if (key == "HEIGHT") {
      ls >> h.height;
    } else if (key == "POINTS") {
      ls >> h.points;
    } else if (key == "DATA") {
      ls >> h.data;
      have_data = true;
    }
  }
  if (!have_data) throw bad_file(path, "the header has no DATA line");
  h.data_offset = in.tellg();
  if (h.fields.empty() || sizes.size() != h.fields.size()) {
    throw bad_file(path, "FIELDS and SIZE do not match");
  }
  if (counts.empty()) counts.assign(h.fields.size(), 1);
  if (counts.size() != h.fields.size()) throw bad_file(path, "FIELDS and COUNT do not match");
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    if (sizes[i] < 1 || sizes[i] > 8 || counts[i] < 1 || counts[i] > 1 << 16) {
      throw bad_file(path, "a field has an invalid SIZE or COUNT");
    }
    h.point_size += sizes[i] * counts[i];
  }
  if (h.width < 0 || h.height < 1 || h.width > (1L << 28) || h.height > (1L << 28) ||
      h.width * h.height > (1L << 30)) {
    throw bad_file(path, "invalid WIDTH/HEIGHT " + std::to_string(h.width) + "x" + std::to_string(h.height));
  }
  if (h.points == 0) h.points = h.width * h.height;
  if (h.points != h.width * h.height) {
    throw bad_file(path, "POINTS " + std::to_string(h.points) + " differs from WIDTH*HEIGHT");
  }
  auto has = [&](const char* f) {
    for (const auto& x : h.fields) {
      if (x == f) return true;
    }
    return false;
  };
  if (!has("x") || !has("y") || !has("z")) throw bad_file(path, "it has no x, y, z fields");
  if (!types.empty() && types.size() != h.fields.size()) throw bad_file(path, "FIELDS and TYPE do not match");
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    const std::string& f = h.fields[i];
    if ((f == "x" || f == "y" || f == "z") && (sizes[i] != 4 || counts[i] != 1 || (!types.empty() && types[i] != "F"))) {
      throw bad_file(path, "field '" + f + "' is not a float32 scalar (SIZE 4, TYPE F, COUNT 1)");
    }
  }
  const long expected = h.points * h.point_size;
  const std::streamoff avail = file_size - h.data_offset;
  if (h.data == "binary") {
    if (avail < expected) {
      throw bad_file(path, "truncated: " + std::to_string(avail) + " data bytes, expected " + std::to_string(expected));
    }
  } else if (h.data == "binary_compressed") {
    std::uint32_t sz[2] = {0, 0};
    if (avail < 8) throw bad_file(path, "truncated before the compressed block");
    in.clear();
    in.seekg(h.data_offset);
    in.read(reinterpret_cast<char*>(sz), sizeof(sz));
    if (!in) throw bad_file(path, "truncated before the compressed block");
    if (static_cast<long>(sz[1]) != expected) {
      throw bad_file(path, "the compressed block unpacks to " + std::to_string(sz[1]) + " bytes, expected " +
                               std::to_string(expected));
    }
    if (avail < 8 + static_cast<std::streamoff>(sz[0])) {
      throw bad_file(path, "truncated: compressed block of " + std::to_string(sz[0]) + " bytes, only " +
                               std::to_string(avail - 8) + " present");
    }
  } else if (h.data != "ascii") {
    throw bad_file(path, "unknown DATA type '" + h.data + "'");
  }
  return h;
}

}  // namespace

OrganizedCloud read_pcd(const std::string& path) {
  const PcdHeader h = check_header(path);
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  int rc = -1;
  try {
    rc = reader.read(path, blob);
  } catch (const std::exception& e) {
    throw bad_file(path, e.what());
  }
  if (rc < 0) throw bad_file(path, "PCL could not parse it (code " + std::to_string(rc) + ")");
  if (static_cast<long>(blob.width) * blob.height != h.points) throw bad_file(path, "PCL read fewer points than declared");
  bool color = false;
  for (const auto& f : blob.fields) color = color || f.name == "rgb" || f.name == "rgba";
  OrganizedCloud cloud;
  cloud.width = static_cast<int>(blob.width);
  cloud.height = static_cast<int>(blob.height);
  const long n = static_cast<long>(blob.width) * blob.height;
  cloud.points.resize(n, 3);
  if (color) {
    pcl::PointCloud<pcl::PointXYZRGBA> pc;
    pcl::fromPCLPointCloud2(blob, pc);
    cloud.colors.resize(n, 3);
    for (long i = 0; i < n; ++i) {
      const auto& p = pc.points[static_cast<std::size_t>(i)];
      cloud.points.row(i) << p.x, p.y, p.z;
      cloud.colors.row(i) << p.r, p.g, p.b;
    }
  } else {
    pcl::PointCloud<pcl::PointXYZ> pc;
    pcl::fromPCLPointCloud2(blob, pc);
    for (long i = 0; i < n; ++i) {
      const auto& p = pc.points[static_cast<std::size_t>(i)];
      cloud.points.row(i) << p.x, p.y, p.z;
    }
  }
  // A PCD stores invalid points as NaN; normalise +-inf the same way.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (long i = 0; i < n; ++i) {
    if (!cloud.points.row(i).allFinite()) cloud.points.row(i).setConstant(nan);
  }
  return cloud;
}

void write_pcd(const std::string& path, const OrganizedCloud& cloud, const std::string& format) {
  if (format != "ascii" && format != "binary" && format != "binary_compressed") {
    throw std::invalid_argument("write_pcd: expected format 'ascii', 'binary' or 'binary_compressed', got '" +
                                format + "'");
  }
  const long n = static_cast<long>(cloud.width) * cloud.height;
  if (cloud.width < 1 || cloud.height < 1 || cloud.points.rows() != n) {
    throw std::invalid_argument("write_pcd: expected width*height = " + std::to_string(n) + " points, got " +
                                std::to_string(cloud.points.rows()));
  }
  if (cloud.colors.rows() != 0 && cloud.colors.rows() != n) {
    throw std::invalid_argument("write_pcd: expected one colour per point, got " + std::to_string(cloud.colors.rows()));
  }
  auto save = [&](const auto& pc) {
    int rc = -1;
    try {
      if (format == "ascii") {
        pcl::PCDWriter writer;
        rc = writer.writeASCII(path, pc, std::numeric_limits<float>::max_digits10);
      } else if (format == "binary") {
        rc = pcl::io::savePCDFileBinary(path, pc);
      } else {
        rc = pcl::io::savePCDFileBinaryCompressed(path, pc);
      }
    } catch (const std::exception& e) {
      throw std::runtime_error("write_pcd: cannot write '" + path + "': " + e.what());
    }
    if (rc < 0) throw std::runtime_error("write_pcd: cannot write '" + path + "' (check the folder exists and is writable)");
  };
  if (cloud.has_colors()) {
    pcl::PointCloud<pcl::PointXYZRGBA> pc(static_cast<std::uint32_t>(cloud.width), static_cast<std::uint32_t>(cloud.height));
    for (long i = 0; i < n; ++i) {
      auto& p = pc.points[static_cast<std::size_t>(i)];
      p.x = cloud.points(i, 0);
      p.y = cloud.points(i, 1);
      p.z = cloud.points(i, 2);
      p.r = cloud.colors(i, 0);
      p.g = cloud.colors(i, 1);
      p.b = cloud.colors(i, 2);
      p.a = 255;
    }
    pc.is_dense = false;
    save(pc);
  } else {
    pcl::PointCloud<pcl::PointXYZ> pc(static_cast<std::uint32_t>(cloud.width), static_cast<std::uint32_t>(cloud.height));
    for (long i = 0; i < n; ++i) {
      auto& p = pc.points[static_cast<std::size_t>(i)];
      p.x = cloud.points(i, 0);
      p.y = cloud.points(i, 1);
      p.z = cloud.points(i, 2);
    }
    pc.is_dense = false;
    save(pc);
  }
}

}  // namespace catmanip::perception
