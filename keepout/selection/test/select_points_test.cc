#include "keepout/selection/select_points.h"

#include <cmath>
#include <cstdio>
#include <random>

#include "lasso_generators.h"
#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/selection/pnpoly.h"

namespace keepout {
namespace {

using V = Eigen::Vector2d;

CameraModel TestCamera(bool distorted) {
  CameraModel camera = CameraModel::Pinhole(640, 480, 525.0, 523.0, 319.5, 239.5, 0.3);
  if (distorted) {
    camera.distortion_model = DistortionModel::kPlumbBob;
    camera.distortion = {-0.25, 0.08, 0.001, -0.0005, -0.01};
  }
  return camera;
}

// A random unorganised cloud at endoscope range, with NaN, infinite and behind-camera points mixed
// in.
PointCloud RandomCloud(std::mt19937& rng, std::size_t n) {
  std::uniform_real_distribution<float> xy(-0.8f, 0.8f), z(0.04f, 0.15f), pick(0.f, 1.f);
  std::vector<Eigen::Vector3f> points(n);
  for (auto& p : points) {
    const float depth = z(rng);
    p = {xy(rng) * depth, xy(rng) * depth, depth};
    const float r = pick(rng);
    if (r < 0.03f)
      p.x() = NAN;
    else if (r < 0.05f)
      p.z() = -p.z();
    else if (r < 0.06f)
      p.y() = INFINITY;
    else if (r < 0.07f)
      p.z() = 0.0f;
  }
  return PointCloud::Unorganized(std::move(points));
}

// An organised cloud from the camera: a wavy tissue surface, with holes (NaN) where stereo fails.
PointCloud OrganisedCloud(const CameraModel& camera, std::mt19937& rng) {
  std::uniform_real_distribution<float> pick(0.f, 1.f);
  std::vector<Eigen::Vector3f> points;
  for (int r = 0; r < camera.height; ++r) {
    for (int c = 0; c < camera.width; ++c) {
      const Eigen::Vector3d ray = *camera.Unproject({c, r});
      const double depth = 0.08 + 0.01 * std::sin(c * 0.05) * std::cos(r * 0.04);
      Eigen::Vector3f p = (ray * depth).cast<float>();
      if (pick(rng) < 0.05f) p.setConstant(NAN);
      points.push_back(p);
    }
  }
  return PointCloud::Organized(camera.width, camera.height, std::move(points));
}

// Every instruction set this CPU runs: the portable path always, AVX2 and AVX-512 where present
// (each must give PNPOLY's answer; the ones the CPU lacks are said once).
std::vector<SelectionIsa> Isas() {
  std::vector<SelectionIsa> isas = {SelectionIsa::kScalar};
  for (const SelectionIsa isa : {SelectionIsa::kAvx2, SelectionIsa::kAvx512}) {
    if (ResolveSelectionIsa(isa) == isa) {
      isas.push_back(isa);
    } else {
      static bool said[3] = {};
      if (!said[static_cast<int>(isa)])
        std::printf("this CPU has no %s: its selection path is not tested here\n",
                    SelectionIsaName(isa));
      said[static_cast<int>(isa)] = true;
    }
  }
  return isas;
}

std::vector<Lasso> RandomLassos(std::mt19937& rng) {
  std::vector<Lasso> lassos;
  for (int n : {3, 9, 45, 114, 523}) {
    lassos.push_back(Lasso::FromVertices(testing::StarLasso(rng, n, {320, 240}, 15, 260)));
  }
  lassos.push_back(Lasso::FromVertices(testing::SpikyLasso(rng, 200, {300, 220}, 300)));
  lassos.push_back(Lasso::FromVertices(testing::ScribbleLasso(rng, 31, {-40, -30}, {680, 510})));
  lassos.push_back(Lasso::FromVertices(testing::IntegerLasso(rng, 25, 640, 480)));
  return lassos;
}

TEST(SelectPointsTest, ProjectedPathEqualsPnpoly) {
  std::mt19937 rng(11);
  for (bool distorted : {false, true}) {
    const CameraModel camera = TestCamera(distorted);
    const PointCloud cloud = RandomCloud(rng, 60000);
    for (const Lasso& lasso : RandomLassos(rng)) {
      const auto expected = SelectPointsPnpoly(cloud, camera, lasso, false);
      for (int threads : {1, 2, 3}) {
        for (const SelectionIsa isa : Isas()) {
          SelectionOptions options;
          options.threads = threads;
          options.isa = isa;
          const SelectionResult result = SelectPoints(cloud, camera, lasso, options);
          EXPECT_EQ(result.path, SelectionPath::kProjected);
          // The raster path ran with the set asked for (PNPOLY alone for the smallest lassos).
          if (result.isa != SelectionIsa::kScalar) {
            EXPECT_EQ(result.isa, isa);
          }
          ASSERT_EQ(result.indices, expected)
              << lasso.size() << " vertices, " << threads << " threads, " << SelectionIsaName(isa);
        }
      }
    }
  }
}

TEST(SelectPointsTest, ValidCountsFiniteFrontPoints) {
  std::mt19937 rng(12);
  const PointCloud cloud = RandomCloud(rng, 5000);
  std::size_t valid = 0;
  for (const auto& p : cloud.points)
    valid += (std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()) && p.z() > 0);
  const SelectionResult result = SelectPoints(
      cloud, TestCamera(false), Lasso::FromVertices({{0, 0}, {639, 0}, {639, 479}, {0, 479}}));
  EXPECT_EQ(result.valid, valid);
  EXPECT_EQ(result.points, cloud.size());
  EXPECT_LT(result.valid, result.points);
}

TEST(SelectPointsTest, OrganisedPixelPathEqualsPnpolyAtPixelCentres) {
  std::mt19937 rng(13);
  const CameraModel camera = TestCamera(false);
  const PointCloud cloud = OrganisedCloud(camera, rng);
  for (const Lasso& lasso : RandomLassos(rng)) {
    const auto expected = SelectPointsPnpoly(cloud, camera, lasso, true);
    for (int threads : {1, 2}) {
      for (const SelectionIsa isa : Isas()) {
        SelectionOptions options;
        options.threads = threads;
        options.isa = isa;
        const SelectionResult result = SelectPoints(cloud, camera, lasso, options);
        EXPECT_EQ(result.path, SelectionPath::kPixelGrid);
        EXPECT_EQ(result.isa, isa);
        ASSERT_EQ(result.indices, expected)
            << lasso.size() << " vertices, " << threads << " threads, " << SelectionIsaName(isa);
        EXPECT_EQ(result.valid,
                  SelectPointsPnpoly(
                      cloud, camera,
                      Lasso::FromVertices({{-1, -1}, {700, -1}, {700, 500}, {-1, 500}}), true)
                      .size());
      }
    }
  }
}

// The organised path reads each point's validity with vector masks (AVX2: finiteness and z > 0 as
// bits of three loads): every kind of bad coordinate, in every lane position, must count as the
// portable test says.
TEST(SelectPointsTest, OrganisedPathTellsEveryKindOfInvalidPoint) {
  std::mt19937 rng(16);
  const CameraModel camera = TestCamera(false);
  PointCloud cloud = OrganisedCloud(camera, rng);
  const float specials[] = {NAN, INFINITY, -INFINITY, 0.0f, -0.0f, -0.01f, 1e-40f, 3e38f};
  std::uniform_int_distribution<int> coordinate(0, 2), special(0, 7);
  std::uniform_real_distribution<float> pick(0.f, 1.f);
  for (auto& p : cloud.points)
    if (pick(rng) < 0.3f) p[coordinate(rng)] = specials[special(rng)];
  std::size_t valid = 0;
  for (const auto& p : cloud.points)
    valid += (std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()) && p.z() > 0);
  for (const Lasso& lasso : RandomLassos(rng)) {
    const auto expected = SelectPointsPnpoly(cloud, camera, lasso, true);
    for (const SelectionIsa isa : Isas()) {
      SelectionOptions options;
      options.isa = isa;
      options.threads = 1;
      const SelectionResult result = SelectPoints(cloud, camera, lasso, options);
      ASSERT_EQ(result.indices, expected) << lasso.size() << " vertices, " << SelectionIsaName(isa);
      EXPECT_EQ(result.valid, valid) << SelectionIsaName(isa);
    }
  }
}

// A Selector keeps its buffers between calls; every answer is still the fresh one, whatever came
// before (a larger cloud, the other path, a lasso that selects nothing).
TEST(SelectPointsTest, ASelectorReusedAcrossCallsGivesEachCallsOwnAnswer) {
  std::mt19937 rng(17);
  const CameraModel camera = TestCamera(false);
  const PointCloud organised = OrganisedCloud(camera, rng);
  const PointCloud small = RandomCloud(rng, 5000), large = RandomCloud(rng, 200000);
  const std::vector<Lasso> lassos = RandomLassos(rng);
  Selector selector;
  for (int round = 0; round < 2; ++round) {
    for (const PointCloud* cloud : {&large, &organised, &small, &organised, &large}) {
      for (const Lasso& lasso : lassos) {
        const SelectionResult fresh = SelectPoints(*cloud, camera, lasso);
        const SelectionResult& reused = selector.Select(*cloud, camera, lasso);
        ASSERT_EQ(reused.indices, fresh.indices) << cloud->size() << " points";
        EXPECT_EQ(reused.valid, fresh.valid);
        EXPECT_EQ(reused.outcome, fresh.outcome);
        EXPECT_EQ(reused.path, fresh.path);
      }
    }
  }
  const Lasso corner = Lasso::FromVertices({{0, 0}, {2, 0}, {0, 2}});
  EXPECT_EQ(selector.Select(small, camera, corner).indices,
            SelectPointsPnpoly(small, camera, corner, false));
}

// The organised shortcut must mean the same as projecting: the cloud was made by back-projecting
// each pixel, so projecting it again lands on the pixel centre (up to rounding, hence points
// within 1e-6 px of an edge are left out of the comparison).
TEST(SelectPointsTest, OrganisedShortcutMatchesProjection) {
  std::mt19937 rng(14);
  for (bool distorted : {false, true}) {
    const CameraModel camera = TestCamera(distorted);
    const PointCloud cloud = OrganisedCloud(camera, rng);
    for (const Lasso& lasso : RandomLassos(rng)) {
      SelectionOptions project;
      project.organised_as_pixels = false;
      const auto grid = SelectPoints(cloud, camera, lasso).indices;
      const auto projected = SelectPoints(cloud, camera, lasso, project).indices;
      std::vector<bool> in_grid(cloud.size()), in_projected(cloud.size());
      for (auto i : grid) in_grid[i] = true;
      for (auto i : projected) in_projected[i] = true;
      std::size_t compared = 0;
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        if (in_grid[i] == in_projected[i]) {
          ++compared;
          continue;
        }
        const std::size_t row = i / cloud.width, col = i % cloud.width;
        const V pixel(static_cast<double>(col), static_cast<double>(row));
        const V projected_pixel = camera.Project(cloud.points[i].cast<double>());
        // Allowed only where the point sits on an edge: PNPOLY's answer flips within rounding.
        double nearest = INFINITY;
        const auto& vs = lasso.vertices();
        for (std::size_t k = 0; k < vs.size(); ++k) {
          const V a = vs[k], b = vs[(k + 1) % vs.size()];
          const double t = std::clamp((pixel - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
          nearest = std::min(nearest, (a + t * (b - a) - pixel).norm());
        }
        EXPECT_LT(nearest, 1e-3) << "point " << i << " at " << pixel.transpose() << " projects to "
                                 << projected_pixel.transpose();
      }
      EXPECT_GT(compared, cloud.size() * 99 / 100);
    }
  }
}

TEST(SelectPointsTest, OrganisedCloudOfAnotherSizeIsProjected) {
  std::mt19937 rng(15);
  const CameraModel big = TestCamera(false);
  PointCloud cloud = OrganisedCloud(big, rng);
  const CameraModel small = CameraModel::Pinhole(320, 240, 262.5, 261.5, 159.75, 119.75);
  const Lasso lasso = Lasso::FromVertices(testing::StarLasso(rng, 50, {160, 120}, 10, 110));
  const SelectionResult result = SelectPoints(cloud, small, lasso);
  EXPECT_EQ(result.path, SelectionPath::kProjected);
  EXPECT_EQ(result.indices, SelectPointsPnpoly(cloud, small, lasso, false));
  EXPECT_EQ(result.outcome, SelectionOutcome::kSelected);
}

TEST(SelectPointsTest, EmptyAndInvalidCloudsSayWhy) {
  const CameraModel camera = TestCamera(false);
  const Lasso lasso = Lasso::FromVertices({{100, 100}, {500, 120}, {300, 400}});
  const SelectionResult empty = SelectPoints(PointCloud::Unorganized({}), camera, lasso);
  EXPECT_EQ(empty.outcome, SelectionOutcome::kNoValidPoints);
  EXPECT_TRUE(empty.indices.empty());
  EXPECT_NE(empty.Describe().find("empty"), std::string::npos);

  const SelectionResult nan = SelectPoints(
      PointCloud::Unorganized(std::vector<Eigen::Vector3f>(1000, Eigen::Vector3f::Constant(NAN))),
      camera, lasso);
  EXPECT_EQ(nan.outcome, SelectionOutcome::kNoValidPoints);
  EXPECT_NE(nan.Describe().find("no valid point"), std::string::npos);

  const SelectionResult behind = SelectPoints(
      PointCloud::Unorganized(std::vector<Eigen::Vector3f>(100, Eigen::Vector3f(0, 0, -0.1f))),
      camera, lasso);
  EXPECT_EQ(behind.outcome, SelectionOutcome::kNoValidPoints);

  const SelectionResult miss =
      SelectPoints(PointCloud::Unorganized({Eigen::Vector3f(-0.05f, -0.04f, 0.1f)}), camera, lasso);
  EXPECT_EQ(miss.outcome, SelectionOutcome::kNothingInside);
  EXPECT_EQ(miss.valid, 1u);
}

TEST(SelectPointsTest, LassoOutsideTheImageIsAnError) {
  std::mt19937 rng(16);
  const PointCloud cloud = RandomCloud(rng, 1000);
  try {
    SelectPoints(cloud, TestCamera(false), Lasso::FromVertices({{700, 10}, {900, 10}, {800, 100}}));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("entirely outside the 640x480"), std::string::npos)
        << e.what();
  }
}

TEST(SelectPointsTest, LassoPartlyOutsideTheImageFollowsTheRule) {
  std::mt19937 rng(17);
  const CameraModel camera = TestCamera(false);
  const PointCloud cloud = RandomCloud(rng, 40000);  // some points project outside the image
  const Lasso lasso = Lasso::FromVertices({{-300, -200}, {400, 100}, {1000, 900}, {100, 300}});
  EXPECT_EQ(SelectPoints(cloud, camera, lasso).indices,
            SelectPointsPnpoly(cloud, camera, lasso, false));
}

// The vector paths project in float, which rounds by up to 1.5e-3 px at u = 16400 (float's step
// there is 2^-9 px). Here a lasso edge runs 1.03e-3 px left of the border between pixels 16400 and
// 16401 of a 16500-pixel-wide camera: just past the raster's own margin (1e-3), so without the
// float bound pixel 16401 would be trusted (outside). Points straddle the edge; a point inside it
// whose float pixel rounds onto the border must still be selected, as PNPOLY at the double pixel
// says.
TEST(SelectPointsTest, TheFloatProjectionIsExactWhereFloatRoundsPastTheMargin) {
  const CameraModel camera = CameraModel::Pinhole(16500, 64, 8250.0, 8250.0, 8250.3, 31.7);
  const double border = 16400.5, edge = border - 1.03e-3;
  const Lasso lasso = Lasso::FromVertices({{-20.0, 5.3}, {edge, 5.3}, {edge, 58.6}, {-20.0, 58.6}});
  std::mt19937 rng(18);
  std::uniform_real_distribution<double> u(edge - 1e-3, edge + 1e-3), v(10, 50), z(0.05, 0.15);
  std::vector<Eigen::Vector3f> points;
  int crossing =
      0;  // inside points whose float pixel (by a plain float formula) is past the border
  for (int i = 0; i < 200000; ++i) {
    const double depth = z(rng);
    const Eigen::Vector3f p(static_cast<float>((u(rng) - camera.cx) * depth / camera.fx),
                            static_cast<float>((v(rng) - camera.cy) * depth / camera.fy),
                            static_cast<float>(depth));
    const double exact = camera.fx * (double{p.x()} / p.z()) + camera.cx;
    const float rounded =
        static_cast<float>(camera.fx) * (p.x() * (1.0f / p.z())) + static_cast<float>(camera.cx);
    crossing += exact < edge && rounded >= border;
    points.push_back(p);
  }
  EXPECT_GT(crossing, 100) << "the data must exercise float rounding across the border";
  const PointCloud cloud = PointCloud::Unorganized(std::move(points));
  const auto expected = SelectPointsPnpoly(cloud, camera, lasso, false);
  ASSERT_GT(expected.size(), 1000u);
  ASSERT_LT(expected.size(), cloud.size() - 1000);
  for (const SelectionIsa isa : Isas()) {
    for (int threads : {1, 2}) {
      SelectionOptions options;
      options.isa = isa;
      options.threads = threads;
      const SelectionResult result = SelectPoints(cloud, camera, lasso, options);
      EXPECT_EQ(result.isa, isa);
      EXPECT_EQ(result.indices, expected) << SelectionIsaName(isa) << ", " << threads << " threads";
    }
  }
}

// Where float cannot place a point (1 / z overflows at a denormal depth, or the pixel is far off
// the image), the exact test decides it: a point at depth 1e-40 m on the optical axis projects to
// the principal point, inside the lasso.
TEST(SelectPointsTest, PointsFloatCannotPlaceGetTheExactTest) {
  std::mt19937 rng(19);
  const CameraModel camera = TestCamera(false);
  PointCloud cloud = RandomCloud(rng, 100000);
  const float tiny = 1e-40f;                  // denormal
  cloud.points[0] = {0.0f, 0.0f, tiny};       // (cx, cy)
  cloud.points[1] = {1e-30f, 0.0f, tiny};     // u = 5e12: far right
  cloud.points[2] = {-3e38f, 3e38f, 1e-6f};   // x / z and y / z overflow float
  cloud.points[3] = {1e-42f, -1e-42f, tiny};  // x / z = 0.01: near (cx, cy), inside
  const Lasso lasso = Lasso::FromVertices({{200, 150}, {450, 160}, {420, 350}, {190, 330}});
  const auto expected = SelectPointsPnpoly(cloud, camera, lasso, false);
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(expected[0], 0u);
  for (const SelectionIsa isa : Isas()) {
    SelectionOptions options;
    options.isa = isa;
    const SelectionResult result = SelectPoints(cloud, camera, lasso, options);
    EXPECT_EQ(result.isa, isa);
    EXPECT_EQ(result.indices, expected) << SelectionIsaName(isa);
  }
}

}  // namespace
}  // namespace keepout
