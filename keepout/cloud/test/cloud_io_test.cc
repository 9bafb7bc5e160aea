#include "keepout/cloud/cloud_io.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <random>

#include <gtest/gtest.h>

#include "keepout/cloud/mesh_io.h"
#include "keepout/common/error.h"
#include "keepout/common/read_limits.h"

namespace keepout {
namespace {

namespace fs = std::filesystem;

bool SameFloat(float a, float b) {
  return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b) ||
         (std::isnan(a) && std::isnan(b));
}

void ExpectSameCloud(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  ASSERT_EQ(a.has_normals(), b.has_normals());
  ASSERT_EQ(a.has_colors(), b.has_colors());
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(SameFloat(a.points[i][k], b.points[i][k]))
          << "point " << i << ": " << a.points[i][k] << " vs " << b.points[i][k];
      if (a.has_normals()) {
        ASSERT_TRUE(SameFloat(a.normals[i][k], b.normals[i][k])) << "normal " << i;
      }
      if (a.has_colors()) {
        ASSERT_EQ(a.colors[i][k], b.colors[i][k]) << "colour " << i;
      }
    }
  }
}

PointCloud RandomOrganisedCloud(std::size_t width, std::size_t height, bool normals, bool colours) {
  std::mt19937 rng(static_cast<std::uint32_t>(width * 31 + height));
  std::uniform_real_distribution<float> value(-0.2f, 0.2f), pick(0, 1);
  std::uniform_int_distribution<int> byte(0, 255);
  PointCloud cloud;
  cloud.width = width;
  cloud.height = height;
  for (std::size_t i = 0; i < width * height; ++i) {
    Eigen::Vector3f p(value(rng), value(rng), 0.05f + value(rng) * value(rng));
    if (pick(rng) < 0.1f) p.setConstant(NAN);
    cloud.points.push_back(p);
    if (normals)
      cloud.normals.push_back(Eigen::Vector3f(value(rng), value(rng), value(rng)).normalized());
    if (colours)
      cloud.colors.push_back({static_cast<std::uint8_t>(byte(rng)),
                              static_cast<std::uint8_t>(byte(rng)),
                              static_cast<std::uint8_t>(byte(rng))});
  }
  return cloud;
}

TEST(CloudIoTest, RoundTripsEveryFormat) {
  for (bool normals : {false, true}) {
    for (bool colours : {false, true}) {
      for (auto [w, h] : {std::pair<std::size_t, std::size_t>{17, 9}, {250, 1}}) {
        const PointCloud cloud = RandomOrganisedCloud(w, h, normals, colours);
        ExpectSameCloud(ParsePly(FormatPly(cloud, PlyFormat::kAscii)), cloud);
        ExpectSameCloud(ParsePly(FormatPly(cloud, PlyFormat::kBinaryLittleEndian)), cloud);
        ExpectSameCloud(ParsePcd(FormatPcd(cloud, PcdFormat::kAscii)), cloud);
        ExpectSameCloud(ParsePcd(FormatPcd(cloud, PcdFormat::kBinary)), cloud);
      }
    }
  }
}

// A 4 x 3 organised cloud: every format reads it at a limit of 12 points and refuses it at 11,
// naming the limit and the option that raises it.
TEST(CloudIoTest, EveryFormatHonoursThePointLimit) {
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 12; ++i) points.emplace_back(0.001f * static_cast<float>(i), 0, 0.05f);
  const PointCloud cloud = PointCloud::Organized(4, 3, points);
  const std::vector<std::pair<std::string, std::function<PointCloud()>>> formats = {
      {"PLY ascii", [&] { return ParsePly(FormatPly(cloud, PlyFormat::kAscii)); }},
      {"PLY binary", [&] { return ParsePly(FormatPly(cloud, PlyFormat::kBinaryLittleEndian)); }},
      {"PCD ascii", [&] { return ParsePcd(FormatPcd(cloud, PcdFormat::kAscii)); }},
      {"PCD binary", [&] { return ParsePcd(FormatPcd(cloud, PcdFormat::kBinary)); }}};
  for (const auto& [name, read] : formats) {
    SCOPED_TRACE(name);
    {
      const ScopedReadLimits limit({12, 1});
      EXPECT_EQ(read().size(), 12u);
    }
    const ScopedReadLimits limit({11, 1});
    try {
      read();
      ADD_FAILURE() << "12 points read with a limit of 11";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("declares 12 points; keepout reads at most 11 "
                                           "(--max-points raises the limit)"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(CloudIoTest, OrganisationSurvivesFiles) {
  const PointCloud cloud = RandomOrganisedCloud(64, 48, false, false);
  EXPECT_TRUE(ParsePly(FormatPly(cloud)).organized());
  EXPECT_TRUE(ParsePcd(FormatPcd(cloud)).organized());
  EXPECT_EQ(ParsePcd(FormatPcd(cloud)).width, 64u);
}

TEST(CloudIoTest, FilesOnDiskByExtension) {
  const fs::path dir = fs::temp_directory_path() / "keepout_cloud_io_test";
  fs::create_directories(dir);
  const PointCloud cloud = RandomOrganisedCloud(20, 10, true, true);
  for (const char* name : {"a.ply", "b.PCD"}) {
    WritePointCloud(dir / name, cloud);
    ExpectSameCloud(ReadPointCloud(dir / name), cloud);
  }
  EXPECT_THROW(WritePointCloud(dir / "c.xyz", cloud), InputError);
  EXPECT_THROW(ReadPointCloud(dir / "missing.ply"), InputError);
  EXPECT_THROW(WritePointCloud(dir / "no_dir" / "d.ply", cloud), InputError);
  EXPECT_FALSE(fs::exists(dir / "no_dir"));
  fs::remove_all(dir);
}

// A PLY as other tools write it: big endian, double coordinates, float colours, a face element
// before the vertices and a list property inside the vertex element.
TEST(CloudIoTest, ReadsForeignBinaryPly) {
  std::string bytes =
      "ply\r\nformat binary_big_endian 1.0\r\ncomment made by hand\r\nelement face 2\r\n"
      "property list uchar int vertex_indices\r\nelement vertex 2\r\nproperty double x\r\n"
      "property double y\r\nproperty double z\r\nproperty list uchar float extra\r\n"
      "property float red\r\nproperty float green\r\nproperty float blue\r\nend_header\r\n";
  auto put_be = [&](auto value) {
    unsigned char b[sizeof value];
    std::memcpy(b, &value, sizeof value);
    for (std::size_t i = sizeof value; i-- > 0;) bytes.push_back(static_cast<char>(b[i]));
  };
  for (int face = 0; face < 2; ++face) {
    put_be(std::uint8_t{3});
    for (int k = 0; k < 3; ++k) put_be(std::int32_t{k});
  }
  const double xyz[2][3] = {{0.1, -0.2, 0.3}, {1.5, 2.5, -3.5}};
  for (const auto& v : xyz) {
    for (double c : v) put_be(c);
    put_be(std::uint8_t{2});
    put_be(1.0f);
    put_be(2.0f);
    put_be(1.0f);
    put_be(0.5f);
    put_be(0.0f);
  }
  const PointCloud cloud = ParsePly(bytes);
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.points[0], Eigen::Vector3f(0.1f, -0.2f, 0.3f));
  EXPECT_EQ(cloud.points[1], Eigen::Vector3f(1.5f, 2.5f, -3.5f));
  ASSERT_TRUE(cloud.has_colors());
  EXPECT_EQ(cloud.colors[0][0], 255);
  EXPECT_EQ(cloud.colors[0][1], 128);
  EXPECT_EQ(cloud.colors[0][2], 0);
  EXPECT_FALSE(cloud.organized());
}

// A literal-only LZF encoder: valid LZF, written independently of the decoder.
std::string LzfLiterals(const std::string& raw) {
  std::string out;
  for (std::size_t i = 0; i < raw.size(); i += 32) {
    const std::size_t n = std::min<std::size_t>(32, raw.size() - i);
    out.push_back(static_cast<char>(n - 1));
    out.append(raw, i, n);
  }
  return out;
}

TEST(CloudIoTest, LzfBackReferences) {
  // "abc", then a back reference of length 6 at distance 3: ctrl = (6 - 2) << 5, distance - 1 = 2.
  const std::string compressed = std::string(
                                     "\x02"
                                     "abc",
                                     4) +
                                 std::string("\x80\x02", 2);
  EXPECT_EQ(LzfDecompress(compressed, 9), "abcabcabc");
  // A long reference (length byte): 7 + 3 + 2 = 12 copies of 'z'.
  const std::string long_ref = std::string("\x00z", 2) + std::string("\xE0\x03\x00", 3);
  EXPECT_EQ(LzfDecompress(long_ref, 13), std::string(13, 'z'));
  EXPECT_THROW(LzfDecompress(std::string("\x80\x05", 2), 4), InputError);  // before the start
  EXPECT_THROW(LzfDecompress(std::string("\x05"
                                         "ab",
                                         3),
                             6),
               InputError);  // truncated literal
  EXPECT_THROW(LzfDecompress(std::string("\x01"
                                         "ab",
                                         3),
                             5),
               InputError);  // too short
}

TEST(CloudIoTest, ReadsBinaryCompressedPcd) {
  const PointCloud cloud = RandomOrganisedCloud(12, 5, true, true);
  // Field-major layout, as PCL writes binary_compressed.
  std::string raw;
  auto append_floats = [&](auto get) {
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const float v = get(i);
      raw.append(reinterpret_cast<const char*>(&v), 4);
    }
  };
  for (int k = 0; k < 3; ++k) append_floats([&](std::size_t i) { return cloud.points[i][k]; });
  for (int k = 0; k < 3; ++k) append_floats([&](std::size_t i) { return cloud.normals[i][k]; });
  append_floats([&](std::size_t i) {
    const auto& c = cloud.colors[i];
    const std::uint32_t bits = (std::uint32_t(c[0]) << 16) | (std::uint32_t(c[1]) << 8) | c[2];
    return std::bit_cast<float>(bits);
  });
  const std::string compressed = LzfLiterals(raw);
  std::string bytes =
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z normal_x normal_y normal_z rgb\nSIZE 4 4 4 4 4 4 4\n"
      "TYPE F F F F F F F\nCOUNT 1 1 1 1 1 1 1\nWIDTH 12\nHEIGHT 5\nVIEWPOINT 0 0 0 1 0 0 0\n"
      "POINTS 60\nDATA binary_compressed\n";
  const std::uint32_t sizes[2] = {static_cast<std::uint32_t>(compressed.size()),
                                  static_cast<std::uint32_t>(raw.size())};
  bytes.append(reinterpret_cast<const char*>(sizes), 8);
  bytes += compressed;
  ExpectSameCloud(ParsePcd(bytes), cloud);
}

template <typename Parse>
void ExpectError(Parse parse, const std::string& bytes, const std::string& words) {
  try {
    parse(bytes, "f");
    ADD_FAILURE() << "expected an error containing '" << words << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(CloudIoTest, MalformedPlyFilesSayWhat) {
  // The limits off (as `--max-points` could set them), so that the checks against the bytes
  // that are really there are what this test sees.
  const ScopedReadLimits no_limits(ReadLimits::None());
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float "
      "z\nend_header\n";
  ExpectError(ParsePly, "plx\n", "not a PLY");
  ExpectError(ParsePly, "ply\nformat utf8 1.0\nend_header\n", "unknown format");
  ExpectError(ParsePly, "ply\nformat ascii 1.0\nelement vertex 2\n", "end_header");
  ExpectError(ParsePly, head + "1 2 3\n4 5\n", "truncated");
  ExpectError(ParsePly, head + "1 2 3\n4 five 6\n", "vertex 1, property y: 'five' is not a number");
  ExpectError(ParsePly,
              "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
              "no x, y and z");
  ExpectError(ParsePly, "ply\nformat ascii 1.0\nelement vertex 1\nproperty vec3 x\nend_header\n",
              "unknown property type");
  // An element with no properties holds nothing, whatever its count: 10^18 of them are skipped
  // at once (the reader looped over them for ever), in ascii and in binary.
  const std::string points = "property float x\nproperty float y\nproperty float z\n";
  EXPECT_EQ(ParsePly("ply\nformat ascii 1.0\nelement junk 1000000000000000000\nelement vertex 1\n" +
                     points + "end_header\n1 2 3\n")
                .size(),
            1u);
  EXPECT_EQ(ParsePly("ply\nformat binary_little_endian 1.0\nelement junk 1000000000000000000\n"
                     "element vertex 1\n" +
                     points + "end_header\n" + std::string(12, '\0'))
                .size(),
            1u);
  // List lengths the rest of the file cannot hold are errors before they are converted or
  // looped over: 1e300 words in ascii, 2^32 - 1 items in binary.
  ExpectError(ParsePly,
              "ply\nformat ascii 1.0\nelement vertex 1\n" + points +
                  "property list uchar int extra\nend_header\n1 2 3 1e300 0\n",
              "more than the file holds");
  std::string huge_list = "ply\nformat binary_little_endian 1.0\nelement vertex 1\n" + points +
                          "property list uint int extra\nend_header\n" + std::string(12, '\0');
  const std::uint32_t items = 0xFFFFFFFFu;
  huge_list.append(reinterpret_cast<const char*>(&items), 4);
  ExpectError(ParsePly, huge_list, "list data is truncated");
  // A vertex element with a list property and a count of 10^12 in a 20-byte body: an error,
  // not a reservation of 10^12 points.
  ExpectError(ParsePly,
              "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n" + points +
                  "property list uchar int extra\nend_header\n" + std::string(20, '\0'),
              "truncated");
  // An `organized` comment whose width x height wraps round 2^64 to the vertex count
  // ((2^63 + 1) x 2 = 2 modulo 2^64) is not an organisation: the two points stay a list.
  const PointCloud wrapped = ParsePly(
      "ply\nformat ascii 1.0\ncomment keepout organized 9223372036854775809 2\nelement vertex "
      "2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n");
  EXPECT_FALSE(wrapped.organized());
  EXPECT_EQ(wrapped.size(), 2u);
  // A huge declared count in a tiny binary file is caught before anything is allocated.
  ExpectError(ParsePly,
              "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float "
              "x\nproperty float y\nproperty float z\nend_header\n1234",
              "truncated");
}

TEST(CloudIoTest, MalformedPcdFilesSayWhat) {
  const std::string ok =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS "
      "2\nDATA ascii\n";
  EXPECT_EQ(ParsePcd(ok + "1 2 3\n4 5 6\n").size(), 2u);
  ExpectError(ParsePcd, "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
              "disagree");
  ExpectError(ParsePcd,
              "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nPOINTS 3\nDATA ascii\n",
              "POINTS = 3");
  ExpectError(ParsePcd, "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
              "field z has TYPE F with SIZE 2");
  ExpectError(ParsePcd, ok + "1 2 3\n", "truncated");
  ExpectError(ParsePcd, ok + "1 2 3\n4 x 6\n", "point 1, field y");
  ExpectError(ParsePcd, "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA binary\n0123456789",
              "truncated");
  ExpectError(ParsePcd, "FIELDS a b\nSIZE 4 4\nTYPE F F\nWIDTH 1\nDATA ascii\n1 2\n",
              "no x, y and z");
  ExpectError(ParsePcd, "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA lzma\n",
              "unknown data type");
  // Header products and sums that wrap round 2^64 are errors, not small numbers: 2^32 x 2^32
  // points would be 0 modulo 2^64 (equal to POINTS 0), and a COUNT of 2^64 - 4 one-byte values
  // would make a 12-byte record 8 bytes long, its fields past the record.
  ExpectError(ParsePcd,
              "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4294967296\nHEIGHT 4294967296\nPOINTS "
              "0\nDATA binary\n",
              "WIDTH x HEIGHT = 4294967296 x 4294967296 is more points than any file holds");
  ExpectError(ParsePcd,
              "FIELDS x y z pad\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 18446744073709551612\nWIDTH "
              "1\nDATA binary\n0123456789ab",
              "field pad (SIZE 1 x COUNT 18446744073709551612) makes the point record larger");
  const char sizes_and_bad_data[] = "\x05\x00\x00\x00\x0c\x00\x00\x00\x20\x01\x02\x03\x04";
  ExpectError(ParsePcd,
              "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA binary_compressed\n" +
                  std::string(sizes_and_bad_data, sizeof sizes_and_bad_data - 1),
              "corrupt");
}

TEST(CloudIoTest, ReadsMeshFaces) {
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float "
      "z\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 2\n";
  const TriangleMesh mesh = ParsePlyMesh(head + "4 0 1 2 3\n3 1 4 2\n");
  ASSERT_EQ(mesh.triangles.size(), 3u);  // the quad splits into a fan of two
  EXPECT_EQ(mesh.triangles[0], (std::array<std::uint32_t, 3>{0, 1, 2}));
  EXPECT_EQ(mesh.triangles[1], (std::array<std::uint32_t, 3>{0, 2, 3}));
  EXPECT_EQ(mesh.triangles[2], (std::array<std::uint32_t, 3>{1, 4, 2}));
  // The same mesh in binary, faces before vertices.
  std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uchar uint "
      "vertex_indices\n"
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  bin.push_back(3);
  for (std::uint32_t i : {2u, 1u, 0u}) bin.append(reinterpret_cast<const char*>(&i), 4);
  for (float f : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f})
    bin.append(reinterpret_cast<const char*>(&f), 4);
  const TriangleMesh binary = ParsePlyMesh(bin);
  ASSERT_EQ(binary.triangles.size(), 1u);
  EXPECT_EQ(binary.triangles[0], (std::array<std::uint32_t, 3>{2, 1, 0}));
  EXPECT_EQ(binary.vertices[1], Eigen::Vector3f(1, 0, 0));
  ExpectError(ParsePlyMesh, head + "4 0 1 2 3\n3 1 9 2\n", "triangle 2 uses vertex 9 of 5");
  ExpectError(ParsePlyMesh, head + "4 0 1 2 3\n2 1 4\n", "face 1 has 2 corners");
  EXPECT_TRUE(ParsePlyMesh(FormatPly(RandomOrganisedCloud(4, 3, false, false))).triangles.empty());
}

// Real files written by PCL and by the Stanford zipper tool (via trimesh).
TEST(CloudIoTest, ReadsPclBunnies) {
  const fs::path dir = fs::path(KEEPOUT_SHARED_DATA_DIR) / "pcl-bunny";
  if (!fs::exists(dir)) GTEST_SKIP() << "shared data absent: " << dir;
  const PointCloud bunny = ReadPcd(dir / "bunny.pcd");  // PCD v.5 header
  ASSERT_EQ(bunny.size(), 397u);
  EXPECT_EQ(bunny.points[0], Eigen::Vector3f(0.0054216f, 0.11349f, 0.040749f));
  const PointCloud bun0 = ReadPcd(dir / "bun0.pcd");  // v0.7 with normals and curvature
  ASSERT_EQ(bun0.size(), 397u);
  ASSERT_TRUE(bun0.has_normals());
  EXPECT_NEAR(bun0.normals[0].norm(), 1.0f, 1e-5f);
  EXPECT_NEAR(bun0.points[0].x(), 0.0054216f, 1e-7f);
  const PointCloud bun4 = ReadPcd(dir / "bun4.pcd");
  EXPECT_GT(bun4.size(), 100u);
  for (const auto& p : bun4.points) EXPECT_LT(p.norm(), 1.0f);  // metres, a 0.15 m object
}

TEST(CloudIoTest, ReadsStanfordBunnyMesh) {
  const fs::path path = fs::path(KEEPOUT_SHARED_DATA_DIR) / "stanford-bunny-mesh" / "bunny.ply";
  if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const PointCloud bunny = ReadPly(path);
  ASSERT_EQ(bunny.size(), 8171u);
  EXPECT_EQ(bunny.points[0], Eigen::Vector3f(-0.036872f, 0.127727f, 0.00440925f));
  // Round trip through both of our formats keeps every vertex.
  ExpectSameCloud(ParsePcd(FormatPcd(bunny)), bunny);
  ExpectSameCloud(ParsePly(FormatPly(bunny, PlyFormat::kAscii)), bunny);
}

}  // namespace
}  // namespace keepout
