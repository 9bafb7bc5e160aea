#include "keepout/render/selection_view.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "keepout/selection/select_points.h"

namespace keepout {
namespace {

// Pixels of selected points are green-tinted, others grey, and the PNG reads back unchanged.
TEST(SelectionViewTest, TintsSelectedPixelsAndWritesPng) {
  const CameraModel camera = CameraModel::Pinhole(80, 60, 70, 70, 39.5, 29.5);
  std::vector<Eigen::Vector3f> points;
  for (int v = 0; v < 60; ++v) {
    for (int u = 0; u < 80; ++u)
      points.push_back(
          (camera.Unproject({u, v})->cast<float>() * (0.08f + 0.0002f * static_cast<float>(u))));
  }
  points[5] = Eigen::Vector3f::Constant(NAN);
  const PointCloud cloud = PointCloud::Organized(80, 60, points);
  const Lasso lasso = Lasso::FromVertices({{20, 15}, {60, 15}, {60, 45}, {20, 45}});
  const SelectionResult selection = SelectPoints(cloud, camera, lasso);
  const cv::Mat image = RenderSelectionView(cloud, camera, lasso, selection.indices);
  ASSERT_EQ(image.cols, 80);
  ASSERT_EQ(image.rows, 60);
  const cv::Vec3b inside = image.at<cv::Vec3b>(30, 40), outside = image.at<cv::Vec3b>(55, 5);
  EXPECT_GT(inside[1], inside[0] + 50);                         // green dominates
  EXPECT_EQ(outside[0], outside[1]);                            // grey
  EXPECT_EQ(image.at<cv::Vec3b>(0, 5), cv::Vec3b(60, 20, 10));  // no depth: the background

  const auto path = std::filesystem::temp_directory_path() / "keepout_selection_view_test.png";
  WritePng(path, image);
  const cv::Mat back = cv::imread(path.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace keepout
