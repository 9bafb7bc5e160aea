#include "keepout/surface/grid_mesh.h"

#include <cmath>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/fixtures/surface_samples.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

// An organised view (f = 150 px) of depth(x, y) along each pixel's ray; NaN where depth is NaN.
template <typename Depth>
PointCloud View(std::size_t w, std::size_t h, Depth depth) {
  return testing::OrganisedView(w, h, 150, depth);
}

void ExpectFacesTheCamera(const TriangleMesh& mesh) {
  for (const auto& t : mesh.triangles) {
    const V a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
            c = mesh.vertices[t[2]].cast<double>();
    ASSERT_GT((b - a).cross(c - a).dot(-(a + b + c) / 3), 0.0);
  }
  for (const auto& n : mesh.normals) ASSERT_LT(n.z(), 0.0f);
}

TEST(GridMeshTest, AFlatViewGivesTwoTrianglesAQuad) {
  const PointCloud cloud = View(40, 30, [](std::size_t, std::size_t) { return 0.08; });
  const TriangleMesh mesh = TriangulateGrid(cloud, {});
  EXPECT_EQ(mesh.triangles.size(), 2u * 39 * 29);
  EXPECT_EQ(mesh.vertices.size(), 40u * 30);
  ExpectFacesTheCamera(mesh);
  for (const auto& n : mesh.normals) ASSERT_NEAR(n.z(), -1.0f, 1e-5f);
}

TEST(GridMeshTest, DoesNotBridgeADepthJump) {
  // Tissue at 80 mm; an artery 10 mm in front of it over columns 15-24.
  const PointCloud cloud =
      View(40, 30, [](std::size_t, std::size_t c) { return c >= 15 && c < 25 ? 0.07 : 0.08; });
  const TriangleMesh mesh = TriangulateGrid(cloud, {});
  for (const auto& t : mesh.triangles) {
    const float z0 = mesh.vertices[t[0]].z();
    ASSERT_EQ(mesh.vertices[t[1]].z(), z0);
    ASSERT_EQ(mesh.vertices[t[2]].z(), z0);
  }
  EXPECT_EQ(mesh.triangles.size(), 2u * 29 * (14 + 9 + 14));  // the quads across the edges go
  // A looser jump bridges it.
  GridMeshParams loose;
  loose.max_relative_jump = 0.2;
  EXPECT_EQ(TriangulateGrid(cloud, {}, loose).triangles.size(), 2u * 39 * 29);
}

TEST(GridMeshTest, KeepsTheSelectionsBoundaryAndHoles) {
  PointCloud cloud = View(40, 30, [](std::size_t r, std::size_t c) {
    return 0.08 +
           0.002 * std::sin(0.3 * static_cast<double>(c)) * std::cos(0.2 * static_cast<double>(r));
  });
  cloud.points[15 * 40 + 20].setConstant(NAN);  // a specular hole in the middle
  std::vector<std::uint32_t> disc;
  for (std::uint32_t i = 0; i < cloud.size(); ++i) {
    const std::uint32_t row = i / 40, col = i % 40;
    const double dr = static_cast<double>(row) - 14.5, dc = static_cast<double>(col) - 19.5;
    if (dr * dr + dc * dc < 10.0 * 10.0) disc.push_back(i);
  }
  const TriangleMesh mesh = TriangulateGrid(cloud, disc);
  ExpectFacesTheCamera(mesh);
  // Brute force: count quads with 4 and with 3 usable corners.
  std::vector<char> use(cloud.size(), 0);
  for (const std::uint32_t i : disc) use[i] = cloud.points[i].allFinite();
  std::size_t expected = 0;
  for (std::size_t r = 0; r + 1 < 30; ++r) {
    for (std::size_t c = 0; c + 1 < 40; ++c) {
      const int k =
          use[r * 40 + c] + use[r * 40 + c + 1] + use[(r + 1) * 40 + c] + use[(r + 1) * 40 + c + 1];
      expected += k == 4 ? 2 : (k == 3 ? 1 : 0);
    }
  }
  EXPECT_EQ(mesh.triangles.size(), expected);
  // Every vertex is a selected, valid point.
  for (const auto& v : mesh.vertices) {
    ASSERT_TRUE(v.allFinite());
    bool found = false;
    for (const std::uint32_t i : disc) found = found || cloud.points[i] == v;
    ASSERT_TRUE(found);
  }
}

TEST(GridMeshTest, BadInputIsNamed) {
  const PointCloud cloud = View(10, 8, [](std::size_t, std::size_t) { return 0.08; });
  EXPECT_THROW(TriangulateGrid(PointCloud::Unorganized(cloud.points), {}), InputError);
  EXPECT_THROW(TriangulateGrid(cloud, {0, 1, 80}), InputError);
  GridMeshParams bad;
  bad.max_relative_jump = 0;
  EXPECT_THROW(TriangulateGrid(cloud, {}, bad), InputError);
  EXPECT_TRUE(TriangulateGrid(cloud, {0, 1, 2}).triangles.empty());  // a row makes no face
}

}  // namespace
}  // namespace keepout
