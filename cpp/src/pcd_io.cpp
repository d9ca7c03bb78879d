// SPDX-License-Identifier: BSD-3-Clause
#include "catmanip/perception/pcd_io.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace catmanip::perception {
namespace {

// The header check follows the grammar of PCL 1.13's pcl::PCDReader::readHeader, so that what it accepts
// PCL reads the same way. PCL reads line by line: empty lines and lines whose first word starts with '#'
// are skipped, a line is recognised by the *prefix* of its first word (FIELDS or COLUMNS, SIZE, TYPE,
// COUNT, WIDTH, HEIGHT, VIEWPOINT, POINTS, DATA; VERSION is ignored), values are the words split at spaces,
// tabs and carriage returns, and the first line it does not recognise ends the header, silently, wherever
// it is; it goes on reading lines after DATA too. Every key also overwrites state that later keys
// depend on (offsets, the row step), so order matters. We accept a strict subset: each key once, exactly
// spelled, in the order FIELDS < SIZE < TYPE < [COUNT] < {WIDTH, HEIGHT, [VIEWPOINT], POINTS} < DATA,
// [VERSION] and comments anywhere before DATA, printable ASCII values, plain decimal numbers in range;
// everything else is refused with the line it is on. PCL's own view of the header is then compared with
// ours before it reads any data.

struct PcdField {
  std::string name;
  long size = 4;
  char type = 'F';
  long count = 1;
};

struct PcdHeader {
  std::vector<PcdField> fields;
  long point_size = 0;  ///< bytes per point
  long values = 0;      ///< values per point (sum of COUNT)
  long width = 0, height = 0, points = 0;
  std::string data;
  std::streamoff data_offset = -1;  ///< -1 when the file ends on the DATA line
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

/// What `std::istream >> std::string` skips and stops at (the classic locale's isspace).
bool stream_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r'; }

/// The first word of a line as PCL sees it (`stringstream >> word`).
std::string first_word(const std::string& line) {
  std::size_t b = 0;
  while (b < line.size() && stream_space(line[b])) ++b;
  std::size_t e = b;
  while (e < line.size() && !stream_space(line[e])) ++e;
  return line.substr(b, e - b);
}

/// The words of a line as PCL splits them (at spaces, tabs and carriage returns; empty words dropped).
std::vector<std::string> words(const std::string& line) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t e = i;
    while (e < line.size() && line[e] != ' ' && line[e] != '\t' && line[e] != '\r') ++e;
    if (e > i) out.push_back(line.substr(i, e - i));
    i = e;
  }
  return out;
}

/// Printable ASCII and tabs, with an optional carriage return at the end (CRLF files).
bool plain_text(const std::string& line) {
  const std::size_t n = !line.empty() && line.back() == '\r' ? line.size() - 1 : line.size();
  for (std::size_t i = 0; i < n; ++i) {
    const char c = line[i];
    if ((c < 32 || c > 126) && c != '\t') return false;
  }
  return true;
}

/// A decimal number of at most 10 digits, no sign; -1 otherwise.
long decimal(const std::string& word) {
  if (word.empty() || word.size() > 10) return -1;
  long v = 0;
  for (const char c : word) {
    if (c < '0' || c > '9') return -1;
    v = 10 * v + (c - '0');
  }
  return v;
}

/// A number as text, whatever the C locale: [+-] digits [. digits] [e [+-] digits], or nan / inf /
/// infinity in any case (what PCL's ascii reader reads as a number; the rest it reads as atof() does).
bool number_text(const std::string& word, bool finite_only = false) {
  if (word.empty() || word.size() > 64) return false;
  std::size_t i = word[0] == '+' || word[0] == '-' ? 1 : 0;
  std::string rest = word.substr(i);
  for (char& c : rest) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (rest == "nan" || rest == "inf" || rest == "infinity") return !finite_only;
  auto digits = [&]() {
    const std::size_t start = i;
    while (i < word.size() && word[i] >= '0' && word[i] <= '9') ++i;
    return i - start;
  };
  std::size_t mantissa = digits();
  if (i < word.size() && word[i] == '.') {
    ++i;
    mantissa += digits();
  }
  if (mantissa == 0) return false;
  if (i < word.size() && (word[i] == 'e' || word[i] == 'E')) {
    ++i;
    if (i < word.size() && (word[i] == '+' || word[i] == '-')) ++i;
    if (digits() == 0) return false;
  }
  return i == word.size();
}

/// Keys PCL recognises by the prefix of a line's first word (see the grammar note above).
bool pcl_key_prefix(const std::string& word) {
  for (const char* key :
       {"FIELDS", "COLUMNS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"}) {
    if (word.compare(0, std::strlen(key), key) == 0) return true;
  }
  return false;
}

/// PCL's data type for a SIZE and TYPE pair (pcl::getFieldType), or -1.
int field_datatype(long size, char type) {
  switch (type) {
    case 'F':
      return size == 4 ? pcl::PCLPointField::FLOAT32 : size == 8 ? pcl::PCLPointField::FLOAT64 : -1;
    case 'I':
      return size == 1 ? pcl::PCLPointField::INT8 : size == 2 ? pcl::PCLPointField::INT16
           : size == 4 ? pcl::PCLPointField::INT32 : size == 8 ? pcl::PCLPointField::INT64 : -1;
    case 'U':
      return size == 1 ? pcl::PCLPointField::UINT8 : size == 2 ? pcl::PCLPointField::UINT16
           : size == 4 ? pcl::PCLPointField::UINT32 : size == 8 ? pcl::PCLPointField::UINT64 : -1;
    default:
      return -1;
  }
}

/// The largest output of an LZF block per input byte (a 3-byte back reference copies at most 264 bytes).
constexpr long kLzfMaxExpansion = 88;
/// Largest data block read (PCL holds it in one buffer indexed by 32-bit sizes).
constexpr long kMaxDataBytes = 1L << 31;

/// Parses the header lines up to DATA by the grammar above; throws for anything outside it.
PcdHeader parse_header(std::istream& in, const std::string& path) {
  enum Stage { kStart, kFields, kSize, kType, kCount, kShape, kData };
  PcdHeader h;
  Stage stage = kStart;
  bool version = false, width = false, height = false, viewpoint = false, points = false;
  std::string line;
  int number = 0;
  auto fail = [&](const std::string& why) {
    return bad_file(path, "line " + std::to_string(number) + " ('" + printable(line.substr(0, 60)) + "'): " + why);
  };
  auto values = [&](const std::vector<std::string>& w) {
    if (w.size() != h.fields.size() + 1) {
      throw fail(std::to_string(w.size() - 1) + " values for " + std::to_string(h.fields.size()) + " FIELDS");
    }
  };
  auto single = [&](const std::vector<std::string>& w, long max, const char* what) {
    const long v = w.size() == 2 ? decimal(w[1]) : -1;
    if (v < 0 || v > max) {
      throw fail(std::string("expected one ") + what + " from 0 to " + std::to_string(max));
    }
    return v;
  };
  while (stage != kData) {
    if (!std::getline(in, line)) {
      throw bad_file(path, number == 0 ? "the file is empty" : "the header has no DATA line");
    }
    if (++number > 64) throw bad_file(path, "no DATA line in the first 64 lines (not a PCD file?)");
    if (line.empty()) continue;  // PCL skips empty lines (but not blank ones: those end its header)
    const std::string key = first_word(line);
    if (!key.empty() && key[0] == '#') continue;  // a comment
    if (!plain_text(line)) throw fail("a header line holds a byte that is not printable ASCII");
    const std::vector<std::string> w = words(line);
    if (w.empty()) throw fail("a blank line in the header (PCL stops reading the header there)");
    if (key == "VERSION") {
      if (version) throw fail("VERSION given twice");
      version = true;
    } else if (key == "FIELDS") {
      if (stage != kStart) throw fail("FIELDS must come first, once");
      if (w.size() < 2 || w.size() > 257) throw fail("expected 1 to 256 field names");
      for (std::size_t i = 1; i < w.size(); ++i) h.fields.push_back(PcdField{w[i]});
      stage = kFields;
    } else if (key == "SIZE") {
      if (stage != kFields) throw fail("SIZE must follow FIELDS, once");
      values(w);
      for (std::size_t i = 1; i < w.size(); ++i) {
        const long v = decimal(w[i]);
        if (v != 1 && v != 2 && v != 4 && v != 8) throw fail("a SIZE is not 1, 2, 4 or 8 bytes");
        h.fields[i - 1].size = v;
      }
      stage = kSize;
    } else if (key == "TYPE") {
      if (stage != kSize) throw fail("TYPE must follow SIZE, once");
      values(w);
      for (std::size_t i = 1; i < w.size(); ++i) {
        PcdField& f = h.fields[i - 1];
        f.type = w[i].size() == 1 ? w[i][0] : '?';
        if (field_datatype(f.size, f.type) < 0) {
          throw fail("field '" + f.name + "' has TYPE '" + w[i] + "' with SIZE " + std::to_string(f.size) +
                     " (expected F with 4 or 8, I or U with 1, 2, 4 or 8)");
        }
      }
      stage = kType;
    } else if (key == "COUNT") {
      if (stage != kType) throw fail("COUNT must follow TYPE, once");
      values(w);
      for (std::size_t i = 1; i < w.size(); ++i) {
        const long v = decimal(w[i]);
        if (v < 1 || v > (1L << 16)) throw fail("a COUNT is not from 1 to 65536");
        h.fields[i - 1].count = v;
      }
      stage = kCount;
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "VIEWPOINT" || key == "POINTS") {
      if (stage < kType) throw fail(key + " must follow FIELDS, SIZE, TYPE (and COUNT)");
      bool& seen = key == "WIDTH" ? width : key == "HEIGHT" ? height : key == "VIEWPOINT" ? viewpoint : points;
      if (seen) throw fail(key + " given twice");
      seen = true;
      if (key == "WIDTH") {
        h.width = single(w, 1L << 28, "width");
      } else if (key == "HEIGHT") {
        h.height = single(w, 1L << 28, "height");
      } else if (key == "POINTS") {
        h.points = single(w, 1L << 30, "number of points");
      } else {
        bool ok = w.size() == 8;
        for (std::size_t i = 1; ok && i < w.size(); ++i) ok = number_text(w[i], true);
        if (!ok) throw fail("expected VIEWPOINT tx ty tz qw qx qy qz (7 finite numbers)");
      }
      stage = kShape;
    } else if (key == "DATA") {
      if (!width || !height || !points) throw fail("DATA before WIDTH, HEIGHT and POINTS");
      if (w.size() != 2 || (w[1] != "ascii" && w[1] != "binary" && w[1] != "binary_compressed")) {
        throw fail("expected DATA ascii, binary or binary_compressed");
      }
      h.data = w[1];
      stage = kData;
    } else {
      throw fail("not a PCD header line (PCL stops reading the header there)");
    }
  }
  if (in.eof()) return h;  // nothing after the DATA line
  h.data_offset = in.tellg();
  // PCL reads on after DATA for as long as the lines look like header lines: refuse data that does.
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const std::string key = first_word(line);
    if ((!key.empty() && key[0] == '#') || key.compare(0, 7, "VERSION") == 0) continue;
    if (pcl_key_prefix(key)) {
      throw bad_file(path, "the data after DATA starts with what PCL reads as a header line ('" +
                               printable(line.substr(0, 60)) + "')");
    }
    break;
  }
  in.clear();
  return h;
}

/// Parses and checks the header, and that the file holds as much data as the header promises.
PcdHeader check_header(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw bad_file(path, "the file does not exist or is not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw bad_file(path, "the file is not readable");
  in.seekg(0, std::ios::end);
  const std::streamoff file_size = in.tellg();
  in.seekg(0);
  PcdHeader h = parse_header(in, path);
  for (const PcdField& f : h.fields) {
    h.point_size += f.size * f.count;
    h.values += f.count;
  }
  if (h.height < 1 || h.width * h.height > (1L << 30)) {
    throw bad_file(path, "invalid WIDTH/HEIGHT " + std::to_string(h.width) + "x" + std::to_string(h.height));
  }
  if (h.points != h.width * h.height) {
    throw bad_file(path, "POINTS " + std::to_string(h.points) + " differs from WIDTH*HEIGHT");
  }
  auto has = [&](const char* f) {
    for (const auto& x : h.fields) {
      if (x.name == f) return true;
    }
    return false;
  };
  if (!has("x") || !has("y") || !has("z")) throw bad_file(path, "it has no x, y, z fields");
  for (const PcdField& f : h.fields) {
    if ((f.name == "x" || f.name == "y" || f.name == "z") && (f.size != 4 || f.count != 1 || f.type != 'F')) {
      throw bad_file(path, "field '" + f.name + "' is not a float32 scalar (SIZE 4, TYPE F, COUNT 1)");
    }
    // PCL matches rgb as float32 or uint32 and rgba as uint32 only; anything else would read as black.
    if ((f.name == "rgb" && (f.size != 4 || f.count != 1 || (f.type != 'F' && f.type != 'U'))) ||
        (f.name == "rgba" && (f.size != 4 || f.count != 1 || f.type != 'U'))) {
      throw bad_file(path, "field '" + f.name + "' is not a packed 32-bit colour (SIZE 4, COUNT 1, TYPE U" +
                               (f.name == "rgb" ? " or F)" : ")"));
    }
  }
  if (h.points > 0 && h.point_size > kMaxDataBytes / h.points) {
    throw bad_file(path, "the data would take more than 2 GiB");
  }
  const long expected = h.points * h.point_size;
  if (h.data_offset < 0) {
    if (h.points == 0 && h.data == "ascii") return h;
    throw bad_file(path, "truncated: nothing follows the DATA line");
  }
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
    // PCL's decompressor reads at least one byte, even of an empty block.
    if (avail < 8 + std::max<std::streamoff>(sz[0], 1)) {
      throw bad_file(path, "truncated: compressed block of " + std::to_string(sz[0]) + " bytes, only " +
                               std::to_string(avail - 8) + " present");
    }
    if (static_cast<long>(sz[1]) > kLzfMaxExpansion * static_cast<long>(sz[0])) {
      throw bad_file(path, "a compressed block of " + std::to_string(sz[0]) + " bytes cannot unpack to " +
                               std::to_string(sz[1]) + " bytes");
    }
  } else {
    // PCL counts every non-empty line as a point and fills one with the wrong number of values with
    // zeros: check each point's line (this also bounds the memory a short file can make PCL allocate).
    in.clear();
    in.seekg(h.data_offset);
    std::string line;
    long read = 0;
    while (read < h.points && std::getline(in, line)) {
      if (line.empty()) continue;
      ++read;
      const std::vector<std::string> w = words(line);
      if (static_cast<long>(w.size()) != h.values) {
        throw bad_file(path, "point " + std::to_string(read) + " of the ascii data has " + std::to_string(w.size()) +
                                 " values, the header declares " + std::to_string(h.values));
      }
      // PCL reads a word that is not a number as atof() does (mostly 0): refuse it.
      for (const std::string& v : w) {
        if (!number_text(v)) {
          throw bad_file(path, "point " + std::to_string(read) + " of the ascii data holds '" + v.substr(0, 40) +
                                   "', not a number");
        }
      }
    }
    if (read < h.points) {
      throw bad_file(path, "truncated: " + std::to_string(read) + " of " + std::to_string(h.points) +
                               " points in the ascii data");
    }
  }
  return h;
}

/// Reads the header with PCL and checks that PCL sees what check_header() checked.
void check_pcl_agrees(const std::string& path, const PcdHeader& h) {
  pcl::PCLPointCloud2 cloud;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = -1;
  unsigned int data_idx = 0;
  pcl::PCDReader reader;
  if (reader.readHeader(path, cloud, origin, orientation, version, data_type, data_idx, 0) < 0) {
    throw bad_file(path, "PCL could not parse the header");
  }
  std::string differs;
  if (cloud.fields.size() != h.fields.size()) differs = "the fields";
  long offset = 0;
  for (std::size_t i = 0; differs.empty() && i < h.fields.size(); ++i) {
    const pcl::PCLPointField& f = cloud.fields[i];
    if (f.name != h.fields[i].name || f.offset != offset || f.count != h.fields[i].count ||
        f.datatype != field_datatype(h.fields[i].size, h.fields[i].type)) {
      differs = "field " + std::to_string(i);
    }
    offset += h.fields[i].size * h.fields[i].count;
  }
  const int want_type = h.data == "ascii" ? 0 : h.data == "binary" ? 1 : 2;
  if (differs.empty() && (cloud.width != h.width || cloud.height != h.height)) differs = "the size";
  if (differs.empty() && (cloud.point_step != h.point_size || cloud.row_step != h.point_size * h.width)) {
    differs = "the point layout";
  }
  if (differs.empty() && (static_cast<long>(cloud.data.size()) != h.points * h.point_size || data_type != want_type)) {
    differs = "the data";
  }
  if (differs.empty() && h.data_offset >= 0 && static_cast<std::streamoff>(data_idx) != h.data_offset) {
    differs = "where the data starts";
  }
  if (!differs.empty()) throw bad_file(path, "PCL reads " + differs + " of this header differently");
}

}  // namespace

OrganizedCloud read_pcd(const std::string& path) {
  const PcdHeader h = check_header(path);
  check_pcl_agrees(path, h);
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
  if (cloud.width < 1 || cloud.height < 1) {
    throw std::invalid_argument("write_pcd: expected a cloud of at least one point, got an empty one (" +
                                std::to_string(cloud.width) + "x" + std::to_string(cloud.height) + ")");
  }
  if (cloud.points.rows() != n) {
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
