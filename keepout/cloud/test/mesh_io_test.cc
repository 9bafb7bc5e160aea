#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "keepout/cloud/mesh_io.h"
#include "keepout/common/error.h"
#include "keepout/common/read_limits.h"

namespace keepout {
namespace {

// An open box without its top: 8 vertices, 10 triangles, some shared corners.
TriangleMesh Box(bool normals) {
  TriangleMesh mesh;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.emplace_back(i & 1 ? 0.01f : -0.01f, i & 2 ? 0.02f : -0.02f,
                               i & 4 ? 0.09f : 0.08f);
  }
  mesh.triangles = {{0, 2, 3}, {0, 3, 1}, {0, 1, 5}, {0, 5, 4}, {2, 6, 7},
                    {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  if (normals) {
    for (const auto& v : mesh.vertices) mesh.normals.push_back(v.normalized());
  }
  return mesh;
}

void ExpectSame(const TriangleMesh& a, const TriangleMesh& b) {
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  // Compare by corner positions: a format may renumber the vertices (STL has none).
  for (std::size_t t = 0; t < a.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(a.vertices[a.triangles[t][k]], b.vertices[b.triangles[t][k]]) << t << " " << k;
    }
  }
}

TEST(MeshIoTest, RoundTripsThroughPlyObjAndStl) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "keepout_mesh_io";
  std::filesystem::create_directories(dir);
  for (const char* ext : {".ply", ".obj", ".stl"}) {
    const TriangleMesh mesh = Box(std::string(ext) != ".stl");
    const std::filesystem::path path = dir / (std::string("box") + ext);
    WriteMesh(path, mesh);
    const TriangleMesh back = ReadMesh(path);
    ExpectSame(mesh, back);
    EXPECT_EQ(back.vertices.size(), 8u) << ext;  // STL's corners merged back into 8 vertices
    if (std::string(ext) != ".stl") {
      ASSERT_EQ(back.normals.size(), 8u) << ext;
      EXPECT_NEAR((back.normals[5] - mesh.normals[5]).norm(), 0.0f, 1e-6f) << ext;
    }
  }
  std::filesystem::remove_all(dir);
}

// The box has 8 vertices and 10 triangles: at the limits every format reads it, one below either
// limit every format refuses it with an error that names the limit and the option.
TEST(MeshIoTest, EveryFormatHonoursTheReadLimits) {
  const TriangleMesh box = Box(false);
  const std::string vtk =
      "# vtk DataFile Version 3.0\nbox\nASCII\nDATASET POLYDATA\nPOINTS 8 float\n" +
      [&] {
        std::string points;
        for (const auto& v : box.vertices)
          points += std::to_string(v.x()) + " " + std::to_string(v.y()) + " " +
                    std::to_string(v.z()) + "\n";
        points += "POLYGONS 10 40\n";
        for (const auto& t : box.triangles)
          points += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " +
                    std::to_string(t[2]) + "\n";
        return points;
      }();
  struct Format {
    const char* name;
    std::function<TriangleMesh()> read;
    std::size_t vertices;  // what the format stores (STL's 30 corners become 8 shared vertices)
  };
  const std::string ply = FormatPlyMesh(box), obj = FormatObj(box), stl = FormatStl(box);
  const std::vector<Format> formats = {{"PLY", [&] { return ParsePlyMesh(ply); }, 8},
                                       {"OBJ", [&] { return ParseObj(obj); }, 8},
                                       {"STL", [&] { return ParseStl(stl); }, 0},
                                       {"VTK", [&] { return ParseLegacyVtk(vtk); }, 8}};
  // With `limits`, reading must fail with an error that names `option`.
  const auto expect_refused = [](const Format& f, const ReadLimits& limits, const char* option) {
    const ScopedReadLimits limit(limits);
    try {
      f.read();
      ADD_FAILURE() << "read with limits of " << limits.max_points << " points, "
                    << limits.max_faces << " faces";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(option), std::string::npos) << e.what();
    }
  };
  for (const Format& f : formats) {
    SCOPED_TRACE(f.name);
    {
      const ScopedReadLimits limit({8, 10});
      EXPECT_EQ(f.read().triangles.size(), 10u);
    }
    expect_refused(f, {8, 9}, "--max-faces");                      // 10 faces
    if (f.vertices > 0) expect_refused(f, {7, 10}, "--max-points");  // 8 vertices
  }
}

TEST(MeshIoTest, ReadsObjPolygonsNegativeIndicesAndAsciiStl) {
  const TriangleMesh quad = ParseObj(
      "# a quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 4/1\nf -4 -3 -2\n");
  ASSERT_EQ(quad.triangles.size(), 3u);  // a fan of 2, then one more
  EXPECT_EQ(quad.triangles[1], (std::array<std::uint32_t, 3>{0, 2, 3}));
  EXPECT_EQ(quad.triangles[2], (std::array<std::uint32_t, 3>{0, 1, 2}));
  const TriangleMesh stl = ParseStl(
      "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
      "endloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\n"
      "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
  EXPECT_EQ(stl.triangles.size(), 2u);
  EXPECT_EQ(stl.vertices.size(), 4u);
}

TEST(MeshIoTest, MalformedMeshesAreNamed) {
  auto expect = [](auto parse, const std::string& text, const std::string& words) {
    try {
      parse(text);
      ADD_FAILURE() << "no error for: " << words;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  auto obj = [](const std::string& t) { return ParseObj(t, "m.obj"); };
  auto stl = [](const std::string& t) { return ParseStl(t, "m.stl"); };
  expect(obj, "v 0 0 0\nv 1 0 0\nf 1 2 3\n", "line 3: vertex 3 of 2");
  expect(obj, "v 0 0 x\n", "line 1: 'x' is not a finite number");
  expect(obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2\n", "needs 3 or more");
  expect(obj, "# nothing\n", "no vertices");
  expect(stl, "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nendloop\n",
         "needs 3 vertices");
  expect(stl, std::string(100, 'x'), "neither ascii STL");
  std::string binary(84 + 50, '\0');
  binary[80] = 1;
  const float nan = NAN;
  std::memcpy(binary.data() + 84 + 12, &nan, 4);
  expect(stl, binary, "non-finite corner");
  EXPECT_THROW(ReadMesh("mesh.off"), InputError);
  EXPECT_THROW(WriteMesh("mesh.off", Box(false)), InputError);
  TriangleMesh bad = Box(false);
  bad.triangles[0][2] = 99;
  EXPECT_THROW(WriteMesh(std::filesystem::temp_directory_path() / "bad.stl", bad), InputError);
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::temp_directory_path() / "bad.stl"));
}

}  // namespace
}  // namespace keepout

namespace keepout {
namespace {

// The thesis lab's own meshes (ATAR): the kidney as Blender OBJ, the kidney-with-tumour task as
// binary STL.
TEST(MeshIoTest, ReadsTheAtarKidneyMeshes) {
  const std::filesystem::path dir = std::filesystem::path(KEEPOUT_SHARED_DATA_DIR) / "atar-kidney";
  if (!std::filesystem::exists(dir / "kidney.obj")) GTEST_SKIP() << "shared data absent: " << dir;
  for (const char* name : {"kidney.obj", "task_kidney_tumor2.stl"}) {
    const TriangleMesh mesh = ReadMesh(dir / name);
    Eigen::AlignedBox3f box;
    for (const auto& v : mesh.vertices) box.extend(v);
    std::printf("%s: %zu vertices, %zu triangles, %.1f x %.1f x %.1f mm\n", name,
                mesh.vertices.size(), mesh.triangles.size(), 1e3 * box.sizes().x(),
                1e3 * box.sizes().y(), 1e3 * box.sizes().z());
    EXPECT_GT(mesh.triangles.size(), 1000u) << name;
    EXPECT_LT(mesh.vertices.size(), 3 * mesh.triangles.size()) << name;  // corners are shared
  }
}

}  // namespace
}  // namespace keepout

namespace keepout {
namespace {

// A unit cube as legacy VTK: 8 points, 6 quads (split into 12 triangles), with point data after
// the geometry that the reader must skip.
std::string CubeVtk(bool binary) {
  const float points[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                              {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                           {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}};
  std::string out = "# vtk DataFile Version 3.0\ncube\n";
  out += binary ? "BINARY\n" : "ASCII\n";
  out += "DATASET POLYDATA\nPOINTS 8 float\n";
  auto big_endian = [&out](const void* value) {
    const auto* b = static_cast<const unsigned char*>(value);
    for (int i = 3; i >= 0; --i) out.push_back(static_cast<char>(b[i]));
  };
  for (const auto& p : points) {
    for (const float v : p) {
      if (binary) {
        big_endian(&v);
      } else {
        out += std::to_string(v) + " ";
      }
    }
  }
  out += "\nPOLYGONS 6 30\n";
  for (const auto& q : quads) {
    const int cell[5] = {4, q[0], q[1], q[2], q[3]};
    for (const int v : cell) {
      if (binary) {
        big_endian(&v);
      } else {
        out += std::to_string(v) + " ";
      }
    }
  }
  out += "\nPOINT_DATA 8\nSCALARS s float 1\nLOOKUP_TABLE default\n0 1 2 3 4 5 6 7\n";
  return out;
}

TEST(MeshIoTest, ReadsLegacyVtkAsciiAndBinary) {
  for (const bool binary : {false, true}) {
    const TriangleMesh mesh = ParseLegacyVtk(CubeVtk(binary), "cube.vtk");
    EXPECT_EQ(mesh.vertices.size(), 8u);
    ASSERT_EQ(mesh.triangles.size(), 12u) << "binary " << binary;
    EXPECT_NEAR(mesh.SignedVolume(), 1.0, 1e-6) << "binary " << binary;
    EXPECT_EQ(mesh.vertices[6], Eigen::Vector3f(1, 1, 1));
  }
}

TEST(MeshIoTest, RejectsBadLegacyVtkByName) {
  // The limits off, so that the checks against the bytes present are what this test sees.
  const ScopedReadLimits no_limits(ReadLimits::None());
  auto message = [](const std::string& text) {
    try {
      ParseLegacyVtk(text, "x.vtk");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string cube = CubeVtk(false);
  EXPECT_NE(message("hello\n").find("not a legacy VTK"), std::string::npos);
  std::string grid = cube;
  grid.replace(grid.find("POLYDATA"), 8, "STRUCTURED_GRID");
  EXPECT_NE(message(grid).find("only DATASET POLYDATA"), std::string::npos);
  std::string out_of_range = cube;
  out_of_range.replace(out_of_range.find("4 0 3 2 1"), 9, "4 0 3 2 9");
  EXPECT_NE(message(out_of_range).find("uses point 9 of 8"), std::string::npos);
  EXPECT_NE(message(cube.substr(0, cube.find("POLYGONS") + 20)).find("x.vtk: "), std::string::npos);
  const std::string binary = CubeVtk(true);
  EXPECT_NE(message(binary.substr(0, 90)).find("POINTS declares 24 values, more than the"),
            std::string::npos);
  EXPECT_NE(message(binary.substr(0, 200)).find("ends inside"), std::string::npos);  // in POLYGONS
  // Ids and sizes are checked before they are converted: 2^32 would wrap to point 0, -1 and
  // nan are no index at all.
  for (const char* bad : {"4 0 3 2 4294967296", "4 0 3 2 -1", "4 0 3 2 nan", "nan 0 3 2 1"}) {
    std::string text = cube;
    text.replace(text.find("4 0 3 2 1"), 9, bad);
    EXPECT_NE(message(text).find("must be a whole number in [0, "), std::string::npos) << bad;
  }
  // Counts the file cannot hold are errors before anything is sized from them (2^31 points
  // were 24 GB of vertices, then an error).
  std::string many = cube;
  many.replace(many.find("POINTS 8"), 8, "POINTS 2147483648");
  EXPECT_NE(message(many).find("more than the"), std::string::npos);
  many = cube;
  many.replace(many.find("POINTS 8"), 8, "POINTS 1000000000000");
  EXPECT_NE(message(many).find("bad POINTS count '1000000000000' (must be a whole number from 0 "
                               "to 2147483648)"),
            std::string::npos)
      << message(many);
  // VTK 5.1's OFFSETS and CONNECTIVITY arrays: a too-large offset or id is named.
  const std::string vtk51_head =
      "# vtk DataFile Version 5.1\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 "
      "0\nPOLYGONS 2 3\nOFFSETS vtktypeint64\n";
  EXPECT_EQ(ParseLegacyVtk(vtk51_head + "0 3\nCONNECTIVITY vtktypeint64\n0 1 2\n", "t.vtk")
                .triangles.size(),
            1u);
  EXPECT_NE(message(vtk51_head + "0 1e300\nCONNECTIVITY vtktypeint64\n0 1 2\n").find("bad offset"),
            std::string::npos);
  EXPECT_NE(message(vtk51_head + "0 3\nCONNECTIVITY vtktypeint64\n0 1 4294967296\n")
                .find("bad point id"),
            std::string::npos);
  EXPECT_NE(message(vtk51_head.substr(0, vtk51_head.find("POLYGONS")) +
                    "POLYGONS 2000000000 3\nOFFSETS vtktypeint64\n0 3\n")
                .find("OFFSETS declares 2000000000 values"),
            std::string::npos);
}

// SciKit-Surgery's kidney and tumours: binary legacy VTK, surfaces in millimetres.
TEST(MeshIoTest, ReadsTheSciKitSurgeryKidney) {
  const std::filesystem::path dir =
      std::filesystem::path(KEEPOUT_SHARED_DATA_DIR) / "anatomy-sksurgeryvtk" / "Kidney";
  if (!std::filesystem::exists(dir / "kidney.vtk")) GTEST_SKIP() << "shared data absent: " << dir;
  const TriangleMesh kidney = ReadMesh(dir / "kidney.vtk");
  EXPECT_EQ(kidney.vertices.size(), 8905u);
  EXPECT_EQ(kidney.triangles.size(), 17794u);
  const TriangleMesh tumours = ReadMesh(dir / "tumors.vtk");
  EXPECT_EQ(tumours.vertices.size(), 4943u);
  EXPECT_EQ(tumours.triangles.size(), 10000u);
  Eigen::AlignedBox3f box;
  for (const auto& v : kidney.vertices) box.extend(v);
  std::printf("kidney.vtk %.1f x %.1f x %.1f (mm), enclosed %.0f mm^3\n", box.sizes().x(),
              box.sizes().y(), box.sizes().z(), std::abs(kidney.SignedVolume()));
  EXPECT_GT(box.sizes().maxCoeff(), 50.0f);  // a human kidney, 10-13 cm long, in mm
  EXPECT_LT(box.sizes().maxCoeff(), 200.0f);
}

}  // namespace
}  // namespace keepout
