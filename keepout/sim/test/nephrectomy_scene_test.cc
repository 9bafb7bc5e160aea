#include "keepout/sim/nephrectomy_scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/sim/site_map.h"
#include "keepout/sim/virtual_endoscope.h"

namespace keepout {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Smallest passage within `half_width` degrees of direction `bin`.
double NarrowestNear(const SiteMap& map, int bin, int half_width) {
  double narrowest = std::numeric_limits<double>::infinity();
  for (int k = bin - half_width; k <= bin + half_width; ++k) {
    narrowest = std::min(narrowest, map.passage[static_cast<std::size_t>((k + 360) % 360)]);
  }
  return narrowest;
}

TEST(NephrectomySceneTest, MeshesAreClosedAndFaceOut) {
  const NephrectomyScene scene = MakeNephrectomyScene();
  const ProceduralScene params;
  const Eigen::Vector3d& a = params.kidney_semi_axes_m;
  // Inscribed polyhedra hold a little less than the closed forms.
  EXPECT_NEAR(scene.kidney.SignedVolume() / (4.0 / 3 * kPi * a.prod()), 1.0, 2e-3);
  EXPECT_NEAR(scene.tumour.SignedVolume() / (4.0 / 3 * kPi * std::pow(0.01, 3)), 1.0, 2e-3);
  for (const TriangleMesh& artery : scene.arteries) {
    EXPECT_GT(artery.SignedVolume(), 0);
    EXPECT_EQ(MeshVolume(artery, Eigen::Vector3d::Zero(), MeshVolume::Orientation::kWinding)
                  .boundary_edge_count(),
              0u);
  }
  EXPECT_EQ(MeshVolume(scene.kidney, Eigen::Vector3d::Zero(), MeshVolume::Orientation::kWinding)
                .boundary_edge_count(),
            0u);
}

// The passages are what the scene promises: measured on the top-down map (a rasterization of the
// meshes, independent of the curves the arteries were built from), within two map cells.
TEST(NephrectomySceneTest, ArteriesLeaveTheNarrowPassagesAsked) {
  ProceduralScene params;
  for (const auto& [below, right] : {std::pair{0.0015, 0.0025}, std::pair{0.001, 0.003}}) {
    params.passage_below_m = below;
    params.passage_right_m = right;
    const NephrectomyScene scene = MakeNephrectomyScene(params);
    const SiteMap map = MapSite(scene);
    const double tolerance = 2 * map.cell_m;
    // v points up the image, so "below" is −90° (bin 270), "right" is bin 0.
    EXPECT_NEAR(NarrowestNear(map, 270, 20), below, tolerance);
    EXPECT_NEAR(NarrowestNear(map, 0, 20), right, tolerance);
    // Every passage is 1-3 mm wide or open (no artery within 15 mm).
    for (const double gap : map.passage) {
      EXPECT_TRUE(gap >= below - tolerance) << gap;
    }
    // The tumour's visible footprint against the analytic shapes: the points (u, v) of the plane
    // whose point on the ellipsoid's front lies inside the sphere.
    const Eigen::Vector3d a = params.kidney_semi_axes_m;
    const Eigen::Vector3d centre(0, 0, params.camera_distance_m + 0.004);
    double analytic = 0;
    const double cell = 2e-5;
    for (double u = -0.012; u < 0.012; u += cell) {
      for (double v = -0.012; v < 0.012; v += cell) {
        const double s = 1 - u * u / (a.x() * a.x()) - v * v / (a.y() * a.y());
        const Eigen::Vector3d p(u, -v, params.camera_distance_m + a.z() * (1 - std::sqrt(s)));
        if ((p - centre).norm() < 0.01) analytic += cell * cell;
      }
    }
    EXPECT_NEAR(map.tumour_area_m2 / analytic, 1.0, 0.01);
    std::printf("tumour footprint %.1f mm² (analytic %.1f), passages %.2f and %.2f mm\n",
                map.tumour_area_m2 * 1e6, analytic * 1e6, NarrowestNear(map, 270, 20) * 1e3,
                NarrowestNear(map, 0, 20) * 1e3);
  }
}

TEST(NephrectomySceneTest, EndoscopeDepthIsExactAndStereoRecoversIt) {
  const NephrectomyScene scene = MakeNephrectomyScene();
  const StereoRig rig = DefaultEndoscopeRig();
  const auto [left, right] = RenderEndoscopePair(scene, rig);
  // The tumour's top faces the camera 80 − 6 = 74 mm away, on the optical axis.
  const Eigen::Vector3f centre = left.cloud.points[240 * 640 + 320];
  EXPECT_EQ(left.object.at<std::uint8_t>(240, 320), static_cast<int>(SceneObject::kTumour));
  EXPECT_NEAR(centre.z(), 0.074, 2e-5);
  // Every valid point lies on the ray of its pixel, and on a mesh: its distance to the nearest
  // surface of the scene (exact closest points) is tiny.
  const MeshVolume kidney(scene.kidney, Eigen::Vector3d::Zero(), MeshVolume::Orientation::kWinding);
  const MeshVolume tumour(scene.tumour, Eigen::Vector3d::Zero(), MeshVolume::Orientation::kWinding);
  int checked = 0;
  for (std::size_t i = 0; i < left.cloud.points.size(); i += 997) {
    const Eigen::Vector3d p = left.cloud.points[i].cast<double>();
    if (!p.allFinite()) continue;
    const int row = static_cast<int>(i / 640), col = static_cast<int>(i % 640);
    const Eigen::Vector2d pixel = rig.left.Project(p);
    EXPECT_NEAR(pixel.x(), col, 1e-3);
    EXPECT_NEAR(pixel.y(), row, 1e-3);
    const auto object = static_cast<SceneObject>(left.object.at<std::uint8_t>(row, col));
    if (object == SceneObject::kKidney) {
      EXPECT_LT(std::abs(kidney.Query(p).d_m), 1e-6);
    }
    if (object == SceneObject::kTumour) {
      EXPECT_LT(std::abs(tumour.Query(p).d_m), 1e-6);
    }
    ++checked;
  }
  EXPECT_GT(checked, 200);
  // The stereo pipeline on the textured pair: SGBM's depth against the exact one.
  const PointCloud stereo = StereoCloud(rig, left, right);
  std::vector<double> error;
  for (std::size_t i = 0; i < stereo.points.size(); ++i) {
    if (stereo.points[i].allFinite() && left.cloud.points[i].allFinite()) {
      error.push_back(std::abs(stereo.points[i].z() - left.cloud.points[i].z()));
    }
  }
  ASSERT_GT(error.size(), 0.5 * 640 * 480);
  std::nth_element(error.begin(), error.begin() + static_cast<long>(error.size() / 2), error.end());
  const double median = error[error.size() / 2];
  std::printf("stereo on the virtual endoscope: %zu points, median |dz| %.3f mm\n", error.size(),
              median * 1e3);
  EXPECT_LT(median, 4.6e-4);  // a quarter pixel of disparity at 80 mm
}

TEST(NephrectomySceneTest, RejectsBadParameters) {
  ProceduralScene params;
  params.passage_below_m = 0;
  EXPECT_THROW(MakeNephrectomyScene(params), InputError);
  params = {};
  params.tumour_protrusion_m = 0.03;
  EXPECT_THROW(MakeNephrectomyScene(params), InputError);
  EXPECT_THROW(TubeMesh({Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}, 0.001), InputError);
  EXPECT_THROW(LoadNephrectomyScene(SceneMeshes{}), InputError);
}

// The organ meshes from outside: SciKit-Surgery's kidney (millimetres) and ATAR's (metres), each
// with a tumour placed on it and arteries with the asked passages. SciKit-Surgery's tumours lie
// inside its kidney, which the task cannot use: that is an error that says so.
TEST(NephrectomySceneTest, LoadsSharedOrganMeshes) {
  const std::filesystem::path data(KEEPOUT_SHARED_DATA_DIR);
  const std::filesystem::path sks = data / "anatomy-sksurgeryvtk" / "Kidney";
  const std::filesystem::path atar = data / "atar-kidney";
  if (!std::filesystem::exists(sks / "kidney.vtk") ||
      !std::filesystem::exists(atar / "kidney.obj")) {
    GTEST_SKIP() << "shared data absent: " << data;
  }
  for (const SceneMeshes& files :
       {SceneMeshes{sks / "kidney.vtk", {}, {}, 0}, SceneMeshes{atar / "kidney.obj", {}, {}, 0}}) {
    const NephrectomyScene scene = LoadNephrectomyScene(files);
    const SiteMap map = MapSite(scene);
    const auto [left, right] = RenderEndoscopePair(scene, DefaultEndoscopeRig());
    std::size_t tumour_pixels = 0;
    for (int r = 0; r < left.object.rows; ++r) {
      for (int c = 0; c < left.object.cols; ++c) {
        tumour_pixels +=
            left.object.at<std::uint8_t>(r, c) == static_cast<int>(SceneObject::kTumour);
      }
    }
    std::printf("%s: tumour %.1f mm² on the map, %zu pixels in view; passages %.2f / %.2f mm\n",
                files.kidney.filename().c_str(), map.tumour_area_m2 * 1e6, tumour_pixels,
                NarrowestNear(map, 270, 30) * 1e3, NarrowestNear(map, 0, 30) * 1e3);
    EXPECT_GT(tumour_pixels, 500u);
    EXPECT_NEAR(NarrowestNear(map, 270, 30), 0.0015, 0.0006);
    EXPECT_NEAR(NarrowestNear(map, 0, 30), 0.0025, 0.0006);
  }
  try {
    LoadNephrectomyScene(SceneMeshes{sks / "kidney.vtk", sks / "tumors.vtk", {}, 0});
    ADD_FAILURE() << "an endophytic tumour was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("hidden inside the kidney"), std::string::npos);
  }
}

}  // namespace
}  // namespace keepout
