#include "keepout/camera/camera_model.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "keepout/common/error.h"

namespace keepout {
namespace {

CameraModel Distorted(DistortionModel model, std::vector<double> coefficients) {
  CameraModel camera = CameraModel::Pinhole(640, 480, 520.0, 515.0, 318.2, 243.7);
  camera.distortion_model = model;
  camera.distortion = std::move(coefficients);
  camera.Validate();
  return camera;
}

// OpenCV's projectPoints is an independent implementation of the same model.
void ExpectMatchesOpenCv(const CameraModel& camera) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xy(-0.35, 0.35), z(0.04, 0.15);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 500; ++i) {
    const double depth = z(rng);
    points.emplace_back(xy(rng) * depth, xy(rng) * depth, depth);
  }
  cv::Mat k = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, camera.distortion, expected);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d pixel = camera.Project({points[i].x, points[i].y, points[i].z});
    EXPECT_NEAR(pixel.x(), expected[i].x, 1e-9);
    EXPECT_NEAR(pixel.y(), expected[i].y, 1e-9);
  }
}

TEST(CameraModelTest, PlumbBobMatchesOpenCv) {
  ExpectMatchesOpenCv(
      Distorted(DistortionModel::kPlumbBob, {-0.28, 0.09, 0.0012, -0.0007, -0.015}));
}

TEST(CameraModelTest, RationalPolynomialMatchesOpenCv) {
  ExpectMatchesOpenCv(Distorted(DistortionModel::kRationalPolynomial,
                                {-0.2, 0.05, 0.001, 0.0005, 0.01, 0.02, -0.01, 0.003}));
}

TEST(CameraModelTest, PinholeWithSkewMatchesClosedForm) {
  const CameraModel camera = CameraModel::Pinhole(800, 600, 700.0, 690.0, 401.0, 299.0, 2.5);
  const Eigen::Vector3d p_C(0.012, -0.007, 0.09);
  const Eigen::Vector3d h = camera.K() * p_C;
  const Eigen::Vector2d pixel = camera.Project(p_C);
  EXPECT_NEAR(pixel.x(), h.x() / h.z(), 1e-12);
  EXPECT_NEAR(pixel.y(), h.y() / h.z(), 1e-12);
}

TEST(CameraModelTest, UnprojectInvertsProject) {
  for (const CameraModel& camera :
       {CameraModel::Pinhole(640, 480, 520.0, 515.0, 318.2, 243.7, 1.5),
        Distorted(DistortionModel::kPlumbBob, {-0.28, 0.09, 0.0012, -0.0007, -0.015}),
        Distorted(DistortionModel::kRationalPolynomial,
                  {-0.2, 0.05, 0.001, 0.0005, 0.01, 0.02, -0.01, 0.003})}) {
    for (int v = 0; v < camera.height; v += 37) {
      for (int u = 0; u < camera.width; u += 41) {
        const auto ray = camera.Unproject({u, v});
        ASSERT_TRUE(ray.has_value()) << u << "," << v;
        EXPECT_DOUBLE_EQ(ray->z(), 1.0);
        const Eigen::Vector2d back = camera.Project(*ray * 0.08);
        EXPECT_NEAR(back.x(), u, 1e-8);
        EXPECT_NEAR(back.y(), v, 1e-8);
      }
    }
  }
}

TEST(CameraModelTest, PointsBehindTheCameraProjectToNaN) {
  const CameraModel camera = CameraModel::Pinhole(640, 480, 500, 500, 320, 240);
  EXPECT_TRUE(camera.Project({0.01, 0.0, 0.0}).hasNaN());
  EXPECT_TRUE(camera.Project({0.01, 0.0, -0.05}).hasNaN());
  EXPECT_TRUE(camera.Project({NAN, 0.0, 0.05}).hasNaN());
  EXPECT_FALSE(camera.Project({0.01, 0.0, 0.05}).hasNaN());
}

TEST(CameraModelTest, RectifiedTakesTheProjectionMatrix) {
  CameraModel camera = Distorted(DistortionModel::kPlumbBob, {-0.28, 0.09, 0.0, 0.0, 0.0});
  camera.projection << 480, 0, 300, -2.4, 0, 480, 250, 0, 0, 0, 1, 0;
  const CameraModel rectified = camera.Rectified();
  EXPECT_FALSE(rectified.HasDistortion());
  EXPECT_EQ(rectified.fx, 480);
  EXPECT_EQ(rectified.cx, 300);
  EXPECT_EQ(rectified.cy, 250);
}

TEST(CameraModelTest, ValidateNamesTheField) {
  auto expect_error = [](const CameraModel& camera, const std::string& field) {
    try {
      camera.Validate();
      ADD_FAILURE() << "expected an error naming " << field;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  CameraModel good = CameraModel::Pinhole(640, 480, 500, 500, 320, 240);
  CameraModel c = good;
  c.fx = -1;
  expect_error(c, "camera_matrix");
  c = good;
  c.width = 0;
  expect_error(c, "image_width");
  c = good;
  c.height = 2000000000;  // a stereo YAML's 2e9 sized gigabyte buffers
  expect_error(c, "larger than 32768 on a side");
  c = good;
  c.cx = 5000;
  expect_error(c, "principal point");
  c = good;
  c.distortion_model = DistortionModel::kPlumbBob;
  c.distortion = {0.1, 0.2, 0.3};
  expect_error(c, "distortion_coefficients");
  c = good;
  c.rectification(0, 0) = 2;
  expect_error(c, "rectification_matrix");
  c = good;
  c.projection.setZero();
  expect_error(c, "projection_matrix");
}

}  // namespace
}  // namespace keepout
