#include "keepout/render/ar_overlay.h"

#include <cmath>

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

const CameraModel kCamera = CameraModel::Pinhole(320, 240, 300, 300, 159.5, 119.5);

// A point at pixel (u, v) and depth z.
Eigen::Vector3d At(double u, double v, double z) {
  return {(u - 159.5) / 300 * z, (v - 119.5) / 300 * z, z};
}

TEST(ArOverlayTest, ColoursTheAreaByTheToolsDistance) {
  EXPECT_EQ(ProximityColour(0), cv::Vec3b(0, 0, 255));      // red
  EXPECT_EQ(ProximityColour(0.5), cv::Vec3b(0, 255, 255));  // yellow
  EXPECT_EQ(ProximityColour(1), cv::Vec3b(0, 200, 0));      // green
  EXPECT_EQ(ProximityColour(7), ProximityColour(1));
  const cv::Mat black(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  ArOverlay overlay;
  overlay.region_C = {At(60, 150, 0.08), At(260, 150, 0.08)};
  overlay.has_tool = true;
  overlay.tool_C = At(60, 150, 0.08) + Eigen::Vector3d(0, 0, -0.0005);  // 0.5 mm from the first
  overlay.shaft_direction_C = {0, -1, 0};
  overlay.proximity_m = 0.0005;
  const cv::Mat out = RenderArOverlay(black, kCamera, overlay);
  // Far from the tool (over 10 mm): green, blended 55 % over black. Near: the tool covers it,
  // so look beside the tip at the splat's other pixel.
  const cv::Vec3b& far = out.at<cv::Vec3b>(150, 261);
  EXPECT_EQ(far[2], 0);
  EXPECT_NEAR(far[1], 0.55 * 200, 2);
  // The tool touches nothing: drawn light grey, not green.
  const cv::Vec3b& tip = out.at<cv::Vec3b>(150, 60);
  EXPECT_EQ(tip[0], tip[1]);
  // The bar: 0.5 mm of a 10 mm scale fills 95 % of it, red.
  const int bar_y = 6 + 3;
  const cv::Vec3b& near_end = out.at<cv::Vec3b>(bar_y, 6 + static_cast<int>(0.9 * 308));
  EXPECT_GT(near_end[2], 200);
  EXPECT_LT(near_end[1], 40);
  const cv::Vec3b& past_end = out.at<cv::Vec3b>(bar_y, 6 + static_cast<int>(0.98 * 308));
  EXPECT_EQ(past_end, cv::Vec3b(40, 40, 40));
  // In contact the tool turns green.
  overlay.tool_in_contact = true;
  const cv::Vec3b green_tip = RenderArOverlay(black, kCamera, overlay).at<cv::Vec3b>(150, 60);
  EXPECT_GT(green_tip[1], 200);
  EXPECT_LT(green_tip[2], 100);
}

TEST(ArOverlayTest, DrawsTheCutInBlueAndTheLassoInYellowInEitherEye) {
  const cv::Mat black(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  ArOverlay overlay;
  for (int u = 40; u <= 120; ++u) overlay.cut_C.push_back(At(u, 200, 0.08));
  overlay.outlines_C = {{At(200, 40, 0.08), At(300, 40, 0.08), At(300, 100, 0.08)}};
  const cv::Mat left = RenderArOverlay(black, kCamera, overlay);
  const cv::Vec3b& cut = left.at<cv::Vec3b>(200, 80);
  EXPECT_GT(cut[0], 200);  // blue
  EXPECT_LT(cut[2], 60);
  const cv::Vec3b& lasso = left.at<cv::Vec3b>(40, 250);
  EXPECT_GT(lasso[1], 150);  // yellow
  EXPECT_GT(lasso[2], 150);
  EXPECT_LT(lasso[0], 60);
  // No area: no bar.
  EXPECT_EQ(left.at<cv::Vec3b>(9, 160), cv::Vec3b(0, 0, 0));
  // The right eye, 5 mm to the right: everything shifts left by f b / z = 300 * 0.005 / 0.08.
  const cv::Mat right = RenderArOverlay(black, kCamera, overlay, Eigen::Matrix3d::Identity(),
                                        Eigen::Vector3d(-0.005, 0, 0));
  const int shift = static_cast<int>(std::lround(300 * 0.005 / 0.08));
  EXPECT_GT(right.at<cv::Vec3b>(200, 80 - shift)[0], 200);
  EXPECT_EQ(right.at<cv::Vec3b>(200, 121), cv::Vec3b(0, 0, 0));
  EXPECT_THROW(RenderArOverlay(cv::Mat(10, 10, CV_8UC3), kCamera, overlay), InputError);
}

// Several areas: each outline is drawn closed, on its own (nothing joins one to the next).
TEST(ArOverlayTest, DrawsEachAreasOutlineClosedAndApart) {
  const cv::Mat black(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  ArOverlay overlay;
  overlay.outlines_C = {{At(20, 40, 0.08), At(100, 40, 0.08), At(100, 100, 0.08)},
                        {At(200, 140, 0.08), At(300, 140, 0.08), At(300, 200, 0.08)}};
  const cv::Mat out = RenderArOverlay(black, kCamera, overlay);
  auto yellow = [](const cv::Vec3b& c) { return c[1] > 150 && c[2] > 150 && c[0] < 60; };
  EXPECT_TRUE(yellow(out.at<cv::Vec3b>(40, 60)));    // the first's top edge
  EXPECT_TRUE(yellow(out.at<cv::Vec3b>(70, 60)));    // its closing edge (100,100)-(20,40)
  EXPECT_TRUE(yellow(out.at<cv::Vec3b>(140, 250)));  // the second's top edge
  EXPECT_TRUE(yellow(out.at<cv::Vec3b>(170, 250)));  // its closing edge
  // Nothing from the end of the first to the start of the second: (100,100)-(200,140).
  EXPECT_EQ(out.at<cv::Vec3b>(120, 150), cv::Vec3b(0, 0, 0));
}

TEST(ArOverlayTest, AWarningIsWrittenInOrangeAlongTheBottomOnlyWhenThereIsOne) {
  const cv::Mat black(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  ArOverlay overlay;
  auto orange_pixels = [](const cv::Mat& image, int from_row, int to_row) {
    int n = 0;
    for (int v = from_row; v < to_row; ++v)
      for (int u = 0; u < image.cols; ++u) {
        const cv::Vec3b c = image.at<cv::Vec3b>(v, u);
        n += c[2] > 150 && c[1] > 60 && c[1] < c[2] - 40 && c[0] < 60;
      }
    return n;
  };
  EXPECT_EQ(orange_pixels(RenderArOverlay(black, kCamera, overlay), 0, 240), 0);
  overlay.warning = "safety area 1 lost: its last volume holds for at most 0.5 s";
  const cv::Mat out = RenderArOverlay(black, kCamera, overlay);
  EXPECT_GT(orange_pixels(out, 216, 240), 100);                   // the text, in the band
  EXPECT_EQ(orange_pixels(out, 0, 216), 0);                       // nowhere else
  EXPECT_EQ(out.at<cv::Vec3b>(217, 319), cv::Vec3b(30, 30, 30));  // the band behind it
}

TEST(ArOverlayTest, DrawsTheOpenStrokeAndThePointerWhileDrawing) {
  const cv::Mat black(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  ArOverlay overlay;
  overlay.stroke_C = {At(40, 60, 0.08), At(140, 60, 0.08), At(140, 160, 0.08)};
  overlay.has_pointer = true;
  overlay.pointer_C = At(250, 200, 0.08);
  const cv::Mat left = RenderArOverlay(black, kCamera, overlay);
  auto yellow = [](const cv::Vec3b& c) { return c[1] > 150 && c[2] > 150 && c[0] < 60; };
  EXPECT_TRUE(yellow(left.at<cv::Vec3b>(60, 90)));    // on the first segment
  EXPECT_TRUE(yellow(left.at<cv::Vec3b>(110, 140)));  // on the second
  // Open: nothing on the chord from the last vertex back to the first.
  EXPECT_EQ(left.at<cv::Vec3b>(110, 90), cv::Vec3b(0, 0, 0));
  // The pointer's cross: its arms through (250, 200), and nothing at its diagonal.
  EXPECT_TRUE(yellow(left.at<cv::Vec3b>(200, 245)));
  EXPECT_TRUE(yellow(left.at<cv::Vec3b>(195, 250)));
  EXPECT_EQ(left.at<cv::Vec3b>(193, 243), cv::Vec3b(0, 0, 0));
}

}  // namespace
}  // namespace keepout
