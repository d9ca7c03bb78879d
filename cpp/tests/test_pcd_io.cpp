// SPDX-License-Identifier: BSD-3-Clause
// read_pcd() / write_pcd(): exact round trips in all formats, broken files are errors (never crashes),
// and the real sensor frames of the shared data folder.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "catmanip/perception/pcd_io.hpp"
#include "test_helpers.hpp"

namespace {

using catmanip::perception::OrganizedCloud;
using catmanip::perception::read_pcd;
using catmanip::perception::write_pcd;
using catmanip::test::kNaN;

std::string temp_path(const std::string& name) {
  return testing::TempDir() + "catmanip_pcd_" + std::to_string(::getpid()) + "_" + name;
}

struct TempFile {
  explicit TempFile(const std::string& name) : path(temp_path(name)) {}
  ~TempFile() { std::remove(path.c_str()); }
  std::string path;
};

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_bytes(const std::string& path, const std::vector<char>& bytes, std::size_t n) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(n));
}

/// Random cloud (width x height) with full-precision floats, ~10% NaN rows, optionally colours.
OrganizedCloud random_cloud(int width, int height, bool colors, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  std::uniform_int_distribution<int> c(0, 255), nan_pick(0, 9);
  OrganizedCloud cloud;
  cloud.width = width;
  cloud.height = height;
  const long n = static_cast<long>(width) * height;
  cloud.points.resize(n, 3);
  for (long i = 0; i < n; ++i) {
    if (nan_pick(rng) == 0) {
      cloud.points.row(i).setConstant(kNaN);
    } else {
      cloud.points.row(i) << u(rng), u(rng), 0.3f + std::fabs(u(rng));
    }
  }
  cloud.points.row(0) << 1e-30f, -3.4e38f, 123456.789f;  // extreme magnitudes survive too
  if (colors) {
    cloud.colors.resize(n, 3);
    for (long i = 0; i < n; ++i) {
      cloud.colors.row(i) << static_cast<std::uint8_t>(c(rng)), static_cast<std::uint8_t>(c(rng)),
          static_cast<std::uint8_t>(c(rng));
    }
  }
  return cloud;
}

void expect_identical(const OrganizedCloud& got, const OrganizedCloud& want) {
  ASSERT_EQ(got.width, want.width);
  ASSERT_EQ(got.height, want.height);
  ASSERT_EQ(got.points.rows(), want.points.rows());
  ASSERT_EQ(got.has_colors(), want.has_colors());
  long bad = 0;
  for (long i = 0; i < want.points.rows(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const float g = got.points(i, a), w = want.points(i, a);
      const bool same = (std::isnan(g) && std::isnan(w)) || g == w;
      if (!same && ++bad <= 5) ADD_FAILURE() << "point " << i << " axis " << a << ": " << g << " != " << w;
    }
  }
  EXPECT_EQ(bad, 0);
  if (want.has_colors()) {
    EXPECT_EQ(got.colors, want.colors);
  }
}

class PcdRoundTrip : public testing::TestWithParam<std::string> {};

TEST_P(PcdRoundTrip, OrganizedWithNaNAndColoursIsExact) {
  for (const bool colors : {true, false}) {
    SCOPED_TRACE(colors ? "with colours" : "without colours");
    const OrganizedCloud cloud = random_cloud(40, 30, colors, colors ? 1 : 2);
    TempFile f("organized_" + GetParam() + (colors ? "_rgb" : "") + ".pcd");
    write_pcd(f.path, cloud, GetParam());
    expect_identical(read_pcd(f.path), cloud);
  }
}

TEST_P(PcdRoundTrip, UnorganizedIsExact) {
  const OrganizedCloud cloud = random_cloud(1234, 1, true, 3);
  TempFile f("unorganized_" + GetParam() + ".pcd");
  write_pcd(f.path, cloud, GetParam());
  const OrganizedCloud back = read_pcd(f.path);
  EXPECT_EQ(back.height, 1);
  expect_identical(back, cloud);
}

INSTANTIATE_TEST_SUITE_P(Formats, PcdRoundTrip, testing::Values("binary", "binary_compressed"),
                         [](const testing::TestParamInfo<std::string>& i) { return i.param; });
// Known library bug (see the test report): write_pcd(..., "ascii") goes through pcl::io::savePCDFileASCII,
// which prints 8 significant digits; a float needs 9 (max_digits10) to read back exactly.
INSTANTIATE_TEST_SUITE_P(Ascii, PcdRoundTrip, testing::Values("ascii"),
                         [](const testing::TestParamInfo<std::string>& i) { return i.param; });

TEST(PcdIo, AsciiRoundTripIsWithinEightDigits) {
  // Until the bug above is fixed: ascii keeps shapes, NaN and colours exactly, and values to 8 significant
  // digits, which is within one float ulp (the decimal rounding is at most 0.67 ulp).
  for (const bool colors : {true, false}) {
    const OrganizedCloud cloud = random_cloud(40, 30, colors, 12);
    TempFile f(std::string("ascii_8digits") + (colors ? "_rgb" : "") + ".pcd");
    write_pcd(f.path, cloud, "ascii");
    const OrganizedCloud back = read_pcd(f.path);
    ASSERT_EQ(back.width, cloud.width);
    ASSERT_EQ(back.height, cloud.height);
    ASSERT_EQ(back.has_colors(), colors);
    if (colors) {
      EXPECT_EQ(back.colors, cloud.colors);
    }
    for (long i = 0; i < cloud.points.rows(); ++i) {
      for (int a = 0; a < 3; ++a) {
        const float g = back.points(i, a), w = cloud.points(i, a);
        ASSERT_EQ(std::isnan(g), std::isnan(w)) << "point " << i;
        if (std::isnan(w)) continue;
        const float ulp = std::nextafter(std::fabs(w), std::numeric_limits<float>::infinity()) - std::fabs(w);
        ASSERT_LE(std::fabs(g - w), ulp) << "point " << i << " axis " << a;
      }
    }
  }
  // Values with at most 7 significant digits come back exactly.
  OrganizedCloud short_values;
  short_values.width = 3;
  short_values.height = 2;
  short_values.points.resize(6, 3);
  short_values.points << 0.5f, -1.25f, 0.001f, 1.234567f, -0.7654321f, 2.f, kNaN, kNaN, kNaN, 0.1f, 0.2f, 0.3f,
      -3.5f, 1e-3f, 12.5f, 0.f, -0.f, 1.f;
  TempFile f("ascii_short.pcd");
  write_pcd(f.path, short_values, "ascii");
  expect_identical(read_pcd(f.path), short_values);
}

TEST(PcdIo, TruncatedFilesThrowRuntimeError) {
  const OrganizedCloud cloud = random_cloud(64, 48, true, 4);
  for (const std::string format : {"binary_compressed", "binary", "ascii"}) {
    SCOPED_TRACE(format);
    TempFile full("full_" + format + ".pcd"), cut("cut_" + format + ".pcd");
    write_pcd(full.path, cloud, format);
    const std::vector<char> bytes = read_bytes(full.path);
    ASSERT_GT(bytes.size(), 1000u);
    // Cut everywhere from inside the header to one byte short of the end.
    for (const double frac : {0.01, 0.05, 0.3, 0.5, 0.9, 0.99}) {
      write_bytes(cut.path, bytes, static_cast<std::size_t>(frac * static_cast<double>(bytes.size())));
      EXPECT_THROW(read_pcd(cut.path), std::runtime_error) << "cut at " << frac;
    }
    if (format != "ascii") {  // an ascii file one byte short only loses its last newline
      write_bytes(cut.path, bytes, bytes.size() - 1);
      EXPECT_THROW(read_pcd(cut.path), std::runtime_error) << "one byte short";
    }
    write_bytes(cut.path, bytes, bytes.size());
    EXPECT_NO_THROW(read_pcd(cut.path));
  }
}

TEST(PcdIo, GarbageAndMalformedFilesThrowRuntimeError) {
  TempFile f("garbage.pcd");
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<char> junk(4096);
  for (auto& b : junk) b = static_cast<char>(byte(rng));
  write_bytes(f.path, junk, junk.size());
  EXPECT_THROW(read_pcd(f.path), std::runtime_error);
  write_bytes(f.path, junk, 0);  // empty file
  EXPECT_THROW(read_pcd(f.path), std::runtime_error);
  const std::vector<std::string> headers = {
      "hello world\n",
      // POINTS disagrees with WIDTH*HEIGHT
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 3\nDATA ascii\n"
      "1 2 3\n4 5 6\n",
      // no z field
      "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n",
      // SIZE does not match FIELDS
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
      // unknown DATA
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA zip\n1 2 3\n",
      // huge WIDTH
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 99999999999\nHEIGHT 99\nDATA binary\n",
      // binary with too few bytes
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100\nHEIGHT 1\nPOINTS 100\nDATA binary\n"
      "0123456789",
      // compressed block claims a wrong unpacked size
      std::string("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n"
                  "DATA binary_compressed\n") +
          std::string("\x04\0\0\0\x40\0\0\0abcd", 12),
      // ascii with fewer rows than declared
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n"
      "1 2 3\n",
  };
  for (std::size_t k = 0; k < headers.size(); ++k) {
    std::vector<char> b(headers[k].begin(), headers[k].end());
    write_bytes(f.path, b, b.size());
    EXPECT_THROW(read_pcd(f.path), std::runtime_error) << "case " << k;
  }
  // A well-formed minimal ascii file reads.
  const std::string ok = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
                         "POINTS 2\nDATA ascii\n1 2 3\nnan nan nan\n";
  write_bytes(f.path, std::vector<char>(ok.begin(), ok.end()), ok.size());
  const OrganizedCloud c = read_pcd(f.path);
  ASSERT_EQ(c.points.rows(), 2);
  EXPECT_EQ(c.points(0, 2), 3.f);
  EXPECT_TRUE(std::isnan(c.points(1, 0)));
  EXPECT_FALSE(c.has_colors());
}

// The header is read by PCL 1.13's grammar (lines recognised by the prefix of their first word, the first
// unknown line silently ending the header, every key overwriting the layout): what read_pcd accepts PCL
// reads the same way; the rest is refused with the line it is on (an unknown line before the header used
// to make PCL read out of bounds).
std::string header_of(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& l : lines) text += l + "\n";
  return text;
}

const std::vector<std::string> kHeader = {
    "# .PCD v0.7 - Point Cloud Data file format",
    "VERSION 0.7",
    "FIELDS x y z rgb",
    "SIZE 4 4 4 4",
    "TYPE F F F U",
    "COUNT 1 1 1 1",
    "WIDTH 2",
    "HEIGHT 1",
    "VIEWPOINT 0 0 0 1 0 0 0",
    "POINTS 2",
    "DATA ascii",
};
const std::string kAsciiData = "1 2 3 4278190335\n4 5 6 16711935\n";

void expect_two_points(const std::string& path) {
  const OrganizedCloud c = read_pcd(path);
  ASSERT_EQ(c.width, 2);
  ASSERT_EQ(c.height, 1);
  EXPECT_EQ(c.points(0, 0), 1.f);
  EXPECT_EQ(c.points(1, 2), 6.f);
  ASSERT_TRUE(c.has_colors());
  EXPECT_EQ(c.colors(0, 2), 255);
}

void expect_refused(const std::string& path, const std::string& text, const std::string& says) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
  try {
    read_pcd(path);
    ADD_FAILURE() << "read:\n" << text;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what() << "\nfor:\n" << text;
  }
}

TEST(PcdHeader, WhatPclReadsTheSameWayIsAccepted) {
  TempFile f("header_ok.pcd");
  auto accept = [&](std::vector<std::string> lines, const std::string& data = kAsciiData) {
    std::ofstream(f.path, std::ios::binary | std::ios::trunc) << header_of(lines) << data;
    SCOPED_TRACE(header_of(lines));
    expect_two_points(f.path);
  };
  accept(kHeader);
  std::vector<std::string> h = kHeader;
  h.insert(h.begin() + 4, "# a comment between keys");
  h.insert(h.begin() + 2, "");  // an empty line (PCL skips those)
  h.insert(h.begin() + 7, "   #indented comment \xff\xfe (any bytes)");
  accept(h);
  h = kHeader;
  h.erase(h.begin() + 8);  // no VIEWPOINT
  h.erase(h.begin() + 5);  // no COUNT
  h.erase(h.begin() + 1);  // no VERSION
  h.erase(h.begin());      // no comment
  accept(h);
  h = kHeader;
  std::swap(h[6], h[7]);  // HEIGHT before WIDTH
  std::swap(h[8], h[9]);  // POINTS before VIEWPOINT
  accept(h);
  h = kHeader;
  for (std::string& l : h) l += "\r";  // CRLF
  accept(h, "1 2 3 4278190335\r\n4 5 6 16711935\r\n");
  h = kHeader;
  h[2] = "  FIELDS\tx  y\t z rgb  ";  // blanks and tabs around the words
  h[6] = "WIDTH 02";
  accept(h, "\n1 2 3 4278190335\n\n4 5 6 16711935");  // empty data lines, no final newline
}

TEST(PcdHeader, EverythingElseIsRefusedWithItsLine) {
  TempFile f("header_bad.pcd");
  struct Case {
    std::vector<std::string> lines;
    std::string says;
  };
  auto with = [](int at, const std::string& line) {
    std::vector<std::string> h = kHeader;
    h.insert(h.begin() + at, line);
    return h;
  };
  auto replaced = [](int at, const std::string& line) {
    std::vector<std::string> h = kHeader;
    h[static_cast<std::size_t>(at)] = line;
    return h;
  };
  auto without = [](int at) {
    std::vector<std::string> h = kHeader;
    h.erase(h.begin() + at);
    return h;
  };
  std::vector<std::string> swapped = kHeader;
  std::swap(swapped[3], swapped[4]);
  std::vector<std::string> late_width = kHeader;
  late_width.erase(late_width.begin() + 6);
  late_width.insert(late_width.begin() + 3, "WIDTH 2");
  const std::vector<Case> cases = {
      {with(1, "FOO bar"), "line 2 ('FOO bar'): not a PCD header line"},  // the segfault of issue 9
      {with(0, "FOO bar"), "line 1"},
      {with(6, "FOO bar"), "line 7"},
      {with(10, "junk"), "line 11"},
      {with(3, " "), "a blank line"},
      {with(3, "\t\r"), "a blank line"},
      {with(3, "\x0b"), "not printable ASCII"},
      {with(3, "\xc3\xa9t\xc3\xa9"), "not printable ASCII"},
      {replaced(6, "WIDTH 2\xff"), "not printable ASCII"},
      {with(3, "COLUMNS x y z rgb"), "not a PCD header line"},
      {with(3, "WIDTHS 2"), "not a PCD header line"},  // PCL would read it as WIDTH
      {with(3, "VERSION 0.6"), "VERSION given twice"},
      {with(9, "WIDTH 2"), "WIDTH given twice"},
      {with(10, "POINTS 2"), "POINTS given twice"},
      {with(3, "FIELDS x y z rgb"), "FIELDS must come first"},
      {swapped, "line 4 ('TYPE F F F U'): TYPE must follow SIZE"},
      {late_width, "WIDTH must follow FIELDS, SIZE, TYPE"},  // PCL's row step would be wrong
      {without(2), "SIZE must follow FIELDS"},
      {without(4), "COUNT must follow TYPE"},
      {without(6), "DATA before WIDTH, HEIGHT and POINTS"},
      {without(7), "DATA before WIDTH, HEIGHT and POINTS"},
      {without(9), "DATA before WIDTH, HEIGHT and POINTS"},
      {without(10), "line 11 ('1 2 3 4278190335'): not a PCD header line"},
      {replaced(3, "SIZE 4 4 4"), "3 values for 4 FIELDS"},
      {replaced(3, "SIZE 4 4 4 3"), "not 1, 2, 4 or 8"},
      {replaced(3, "SIZE 4 4 4 -4"), "not 1, 2, 4 or 8"},
      {replaced(4, "TYPE F F F X"), "field 'rgb' has TYPE 'X'"},
      {replaced(4, "TYPE F F F FLOAT"), "has TYPE 'FLOAT'"},
      {replaced(3, "SIZE 4 4 4 1"), "not a packed 32-bit colour"},
      {replaced(5, "COUNT 1 1 1 0"), "not from 1 to 65536"},
      {replaced(5, "COUNT 1 1 1 4294967297"), "not from 1 to 65536"},
      {replaced(6, "WIDTH -1"), "expected one width"},
      {replaced(6, "WIDTH 4294967298"), "expected one width"},
      {replaced(6, "WIDTH 2 2"), "expected one width"},
      {replaced(6, "WIDTH 2.0"), "expected one width"},
      {replaced(6, "WIDTH +2"), "expected one width"},
      {replaced(6, "WIDTH"), "expected one width"},
      {replaced(7, "HEIGHT 0"), "invalid WIDTH/HEIGHT"},
      {replaced(9, "POINTS 0"), "differs from WIDTH*HEIGHT"},
      {replaced(9, "POINTS 18446744073709551615"), "expected one number of points"},
      {replaced(8, "VIEWPOINT 0 0 0"), "VIEWPOINT tx ty tz"},
      {replaced(8, "VIEWPOINT 0 0 0 1 0 0 nan"), "VIEWPOINT tx ty tz"},
      {replaced(10, "DATA"), "expected DATA ascii, binary"},
      {replaced(10, "DATA binaryX"), "expected DATA ascii, binary"},
      {with(11, "DATA ascii"), "what PCL reads as a header line"},
      {with(11, "#comment"), "point 1 of the ascii data has 1 values, the header declares 4"},
      {with(11, "1 2 3"), "has 3 values, the header declares 4"},
      {with(11, "\t"), "has 0 values"},
  };
  for (const Case& c : cases) expect_refused(f.path, header_of(c.lines) + kAsciiData, c.says);
  expect_refused(f.path, header_of(kHeader) + "1 2 3 x\n4 5 6 7\n", "holds 'x', not a number");
  expect_refused(f.path, header_of(kHeader) + "1 2 3 4\n#4 5 6 7\n", "holds '#4', not a number");
  expect_refused(f.path, header_of(kHeader) + "1 2 3 4\n", "truncated: 1 of 2 points");
  std::string no_newline = header_of(kHeader);
  no_newline.pop_back();
  expect_refused(f.path, no_newline, "nothing follows the DATA line");
  expect_refused(f.path, "", "the file is empty");
  expect_refused(f.path, std::string(100, '\n'), "no DATA line in the first 64 lines");
  // A binary block may not start with what PCL reads as one more header line, nor be too short for the
  // declared points; a compressed block may not claim more than LZF can unpack from it.
  std::vector<std::string> bin = kHeader;
  bin[10] = "DATA binary";
  expect_refused(f.path, header_of(bin) + "WIDTH 1\n" + std::string(32, 'a'), "what PCL reads as a header line");
  expect_refused(f.path, header_of(bin) + std::string(31, 'a'), "truncated: 31 data bytes, expected 32");
  bin[10] = "DATA binary_compressed";
  expect_refused(f.path, header_of(bin) + std::string("\x01\0\0\0\x20\0\0\0", 8), "truncated: compressed block");
  expect_refused(f.path, header_of(bin) + std::string("\x01\0\0\0\x20\0\0\0\0", 9), "PCL could not parse it");
  bin[6] = "WIDTH 10000";
  bin[9] = "POINTS 10000";
  expect_refused(f.path, header_of(bin) + std::string("\x02\0\0\0\x00\x71\x02\0\x01\x02", 10),
                 "cannot unpack to 160000 bytes");
  if (::access("/dev/null", R_OK) == 0) expect_refused("/dev/null", "", "not a regular file");
}

TEST(PcdHeader, ZeroPointsStillRead) {
  // As before: an empty cloud (WIDTH 0) reads as 0 points of the given height.
  TempFile f("zero.pcd");
  for (const std::string data : {"ascii", "binary"}) {
    std::ofstream(f.path, std::ios::binary | std::ios::trunc)
        << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA "
        << data << "\n";
    const OrganizedCloud c = read_pcd(f.path);
    EXPECT_EQ(c.points.rows(), 0);
    EXPECT_EQ(c.height, 1);
  }
}

// Known library bug (see the test report): x, y, z stored as double (or integers) do not match PCL's
// float fields, pcl::fromPCLPointCloud2 only prints "Failed to find match for field 'x'" and read_pcd
// returns zeros. Either reading the values or a std::runtime_error is acceptable; silent zeros are not.
TEST(PcdIo, NonFloatXyzIsReadOrRejectedNotZeroed) {
  TempFile f("double_xyz.pcd");
  for (const std::string fields : {"SIZE 8 8 8\nTYPE F F F\n", "SIZE 2 2 2\nTYPE U U U\n"}) {
    SCOPED_TRACE(fields);
    const std::string text = "VERSION 0.7\nFIELDS x y z\n" + fields +
                             "COUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n";
    write_bytes(f.path, std::vector<char>(text.begin(), text.end()), text.size());
    try {
      const OrganizedCloud c = read_pcd(f.path);
      ASSERT_EQ(c.points.rows(), 2);
      EXPECT_EQ(c.points(0, 0), 1.f);
      EXPECT_EQ(c.points(1, 2), 6.f);
    } catch (const std::runtime_error&) {
      SUCCEED();
    }
  }
}

TEST(PcdIo, CorruptedCompressedPayloadNeverCrashes) {
  const OrganizedCloud cloud = random_cloud(64, 48, true, 6);
  TempFile full("payload.pcd"), bad("payload_bad.pcd");
  write_pcd(full.path, cloud, "binary_compressed");
  const std::vector<char> bytes = read_bytes(full.path);
  std::mt19937 rng(7);
  int errors = 0;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<char> b = bytes;
    std::uniform_int_distribution<std::size_t> pos(bytes.size() / 4, bytes.size() - 1);
    for (int k = 0; k < 8; ++k) b[pos(rng)] ^= static_cast<char>(0x5A);
    write_bytes(bad.path, b, b.size());
    try {
      const OrganizedCloud c = read_pcd(bad.path);
      EXPECT_EQ(c.points.rows(), cloud.points.rows());  // garbage values are possible, not a wrong size
    } catch (const std::runtime_error&) {
      ++errors;
    }
  }
  SUCCEED() << errors << " of 20 corrupted files were rejected";
}

TEST(PcdIo, MissingFileAndBadWritesThrow) {
  EXPECT_THROW(read_pcd("/nonexistent/catmanip/none.pcd"), std::runtime_error);
  EXPECT_THROW(read_pcd(temp_path("does_not_exist.pcd")), std::runtime_error);
  const OrganizedCloud cloud = random_cloud(4, 3, false, 8);
  EXPECT_THROW(write_pcd("/nonexistent/catmanip/out.pcd", cloud, "binary"), std::runtime_error);
  TempFile f("bad_write.pcd");
  EXPECT_THROW(write_pcd(f.path, cloud, "json"), std::invalid_argument);
  OrganizedCloud wrong = cloud;
  wrong.width = 5;
  EXPECT_THROW(write_pcd(f.path, wrong, "binary"), std::invalid_argument);
  wrong = cloud;
  wrong.colors.resize(5, 3);
  EXPECT_THROW(write_pcd(f.path, wrong, "binary"), std::invalid_argument);
  OrganizedCloud empty;
  EXPECT_THROW(write_pcd(f.path, empty, "binary"), std::invalid_argument);
}

struct RealFrame {
  const char* file;
  long finite_points;  ///< expected finite points (about)
};

TEST(PcdIo, RealFramesReadAsOrganizedColourClouds) {
  for (const RealFrame& r : {RealFrame{"real/milk_cartoon_all_small_clorox.pcd", 241000},
                             RealFrame{"real/table_scene_mug_stereo_textured.pcd", 209000}}) {
    const std::string path = catmanip::test::shared_data(r.file);
    if (!std::ifstream(path).good()) GTEST_SKIP() << "shared data missing: " << path;
    SCOPED_TRACE(path);
    const OrganizedCloud c = read_pcd(path);
    EXPECT_EQ(c.width, 640);
    EXPECT_EQ(c.height, 480);
    EXPECT_EQ(c.points.rows(), 640L * 480L);
    EXPECT_TRUE(c.has_colors());
    const long finite = catmanip::test::count_finite(c.points);
    EXPECT_NEAR(static_cast<double>(finite), static_cast<double>(r.finite_points), 1000.0);
    // Metres in the camera frame: depth positive and within a few metres.
    double zmin = 1e9, zmax = -1e9;
    for (long i = 0; i < c.points.rows(); ++i) {
      if (!c.points.row(i).allFinite()) continue;
      zmin = std::min<double>(zmin, c.points(i, 2));
      zmax = std::max<double>(zmax, c.points(i, 2));
    }
    EXPECT_GT(zmin, 0.2);
    EXPECT_LT(zmax, 10.0);
    // Not a single colour everywhere.
    EXPECT_GT((c.colors.cast<int>().colwise().maxCoeff() - c.colors.cast<int>().colwise().minCoeff()).minCoeff(), 100);
    // The frame survives a round trip through every format.
    for (const std::string format : {"binary_compressed", "binary"}) {
      TempFile f("real_" + format + ".pcd");
      write_pcd(f.path, c, format);
      expect_identical(read_pcd(f.path), c);
    }
  }
}

}  // namespace
