#include "keepout/tracking/area_tracker.h"

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "keepout/common/error.h"

namespace keepout {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Tissue-like texture: smoothed noise, 640x480.
cv::Mat Texture(unsigned seed, int width = 640, int height = 480) {
  cv::Mat noise(height, width, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.6);
  cv::Mat out;
  cv::normalize(noise, noise, 0, 1, cv::NORM_MINMAX);
  noise.convertTo(out, CV_8U, 180, 40);
  return out;
}

// A first-frame pixel x appears at M x in the frame: warpAffine without WARP_INVERSE_MAP.
cv::Mat Warp(const cv::Mat& texture, const Eigen::Matrix<double, 2, 3>& m) {
  cv::Mat cv_m(2, 3, CV_64F);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) cv_m.at<double>(r, c) = m(r, c);
  }
  cv::Mat out;
  cv::warpAffine(texture, out, cv_m, texture.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
  return out;
}

// Breathing-like motion about the image centre: up to 24 px up and down, a 3° turn, ±3 %
// scale and a little shear, over 60 frames.
Eigen::Matrix<double, 2, 3> Motion(int k) {
  const double s = std::pow(std::sin(kPi * k / 60.0), 4);
  const double angle = 3.0 * kPi / 180 * s, scale = 1 + 0.03 * std::sin(2 * kPi * k / 60.0);
  Eigen::Matrix2d a;
  a << scale * std::cos(angle), -scale * std::sin(angle) + 0.02 * s, scale * std::sin(angle),
      scale * std::cos(angle);
  const Eigen::Vector2d centre(320, 240);
  Eigen::Matrix<double, 2, 3> m;
  m.leftCols<2>() = a;
  m.col(2) = centre - a * centre + Eigen::Vector2d(6 * s, -24 * s);
  return m;
}

Lasso Area() {
  std::vector<Eigen::Vector2d> v;
  for (int i = 0; i < 24; ++i) {
    const double t = 2 * kPi * i / 24;
    v.emplace_back(300 + 90 * std::cos(t) + 10 * std::cos(3 * t), 250 + 60 * std::sin(t));
  }
  return Lasso::FromVertices(v);
}

// How far the tracked lasso is from the true one, at its worst vertex (px).
double VertexError(const AreaTracker& tracker, const Lasso& drawn,
                   const Eigen::Matrix<double, 2, 3>& truth) {
  const std::vector<Eigen::Vector2d> want = AreaTracker::Apply(truth, drawn.vertices());
  double worst = 0;
  for (std::size_t i = 0; i < want.size(); ++i) {
    worst = std::max(worst, (tracker.lasso().vertices()[i] - want[i]).norm());
  }
  return worst;
}

// A known affine motion of a textured image: the lasso follows it within a tenth of a pixel in
// every frame, fitted from the first frame (no drift after 60 frames), and the motion's matrix
// is the true one.
TEST(AreaTrackerTest, FollowsAKnownMotionWithoutDrift) {
  const cv::Mat texture = Texture(1);
  const Lasso drawn = Area();
  AreaTracker tracker(texture, drawn);
  EXPECT_TRUE(tracker.status().tracked);
  EXPECT_GE(tracker.status().features, 100);
  double worst = 0;
  for (int k = 1; k <= 60; ++k) {
    const TrackStatus& s = tracker.Update(Warp(texture, Motion(k)));
    ASSERT_TRUE(s.tracked) << k << ": " << s.reason;
    EXPECT_LT(s.residual_px, 0.2) << k;
    worst = std::max(worst, VertexError(tracker, drawn, Motion(k)));
    EXPECT_LT((s.from_first.leftCols<2>() - Motion(k).leftCols<2>()).cwiseAbs().maxCoeff(), 2e-3)
        << k;
  }
  EXPECT_LT(worst, 0.1);
  EXPECT_NEAR(VertexError(tracker, drawn, Motion(60)), 0, 0.05);  // back where it started
}

// A tool crossing the area: a bar with its own texture, moving its own way, covers a third of
// the area for 20 frames. Its features are outliers of the area's motion, and those it hides
// fail the forward-backward check; the area is still followed within half a pixel.
TEST(AreaTrackerTest, AToolCrossingTheAreaIsNotFollowed) {
  const cv::Mat texture = Texture(2), tool = Texture(3);
  const Lasso drawn = Area();
  AreaTracker tracker(texture, drawn);
  double worst = 0;
  int shrank = 0;
  for (int k = 1; k <= 40; ++k) {
    cv::Mat frame = Warp(texture, Motion(k));
    if (k >= 10 && k < 30) {
      const int x = 200 + 6 * (k - 10);  // the bar moves right while the tissue moves up
      tool(cv::Rect(0, 0, 60, 480)).copyTo(frame(cv::Rect(x, 0, 60, 480)));
    }
    const int before = tracker.status().inliers;
    const TrackStatus& s = tracker.Update(frame);
    ASSERT_TRUE(s.tracked) << k << ": " << s.reason;
    if (k >= 10 && k < 30 && s.features < before) ++shrank;
    worst = std::max(worst, VertexError(tracker, drawn, Motion(k)));
  }
  EXPECT_GT(shrank, 5);  // the bar did take features away
  EXPECT_LT(worst, 0.5);
}

// Covered completely (a uniform patch over the area, as a tool or smoke would): the frame is not
// tracked, the reason says why, and the lasso stays where it was last found; once uncovered, the
// area is found again from the last good frame, where the tissue has meanwhile moved.
TEST(AreaTrackerTest, ACoveredAreaIsLostThenFoundAgain) {
  const cv::Mat texture = Texture(4);
  const Lasso drawn = Area();
  AreaTracker tracker(texture, drawn);
  for (int k = 1; k <= 10; ++k) ASSERT_TRUE(tracker.Update(Warp(texture, Motion(k))).tracked);
  const std::vector<Eigen::Vector2d> held = tracker.lasso().vertices();
  for (int k = 11; k <= 13; ++k) {
    cv::Mat frame = Warp(texture, Motion(k));
    frame(cv::Rect(150, 120, 340, 260)).setTo(cv::Scalar(128));
    const TrackStatus& s = tracker.Update(frame);
    EXPECT_FALSE(s.tracked) << k;
    EXPECT_NE(s.reason.find("covered"), std::string::npos) << s.reason;
    EXPECT_EQ(tracker.lasso().vertices(), held);
  }
  const TrackStatus& s = tracker.Update(Warp(texture, Motion(14)));
  ASSERT_TRUE(s.tracked) << s.reason;
  EXPECT_LT(VertexError(tracker, drawn, Motion(14)), 0.15);
}

// The ablation of the model: under a motion with shear and anisotropic scale, a similarity
// (4 parameters) cannot follow the area's corners as the affine model does.
TEST(AreaTrackerTest, TheAffineModelFollowsWhatASimilarityCannot) {
  const cv::Mat texture = Texture(5);
  const Lasso drawn = Area();
  Eigen::Matrix<double, 2, 3> m;
  m << 1.06, 0.05, -15, 0.0, 0.95, 8;
  TrackerConfig similarity;
  similarity.model = TrackerConfig::Model::kSimilarity;
  similarity.ransac_threshold_px = 10;  // so that it fits at all, with its error
  AreaTracker affine_tracker(texture, drawn), similarity_tracker(texture, drawn, similarity);
  for (int k = 1; k <= 8; ++k) {
    Eigen::Matrix<double, 2, 3> step = Eigen::Matrix<double, 2, 3>::Identity();
    step += (m - step) * (k / 8.0);
    const cv::Mat frame = Warp(texture, step);
    ASSERT_TRUE(affine_tracker.Update(frame).tracked) << affine_tracker.status().reason;
    similarity_tracker.Update(frame);
  }
  EXPECT_LT(VertexError(affine_tracker, drawn, m), 0.1);
  EXPECT_GT(VertexError(similarity_tracker, drawn, m), 2.0);
}

TEST(AreaTrackerTest, BadInputIsNamed) {
  const cv::Mat texture = Texture(6);
  const auto error_of = [](auto make) {
    try {
      make();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const cv::Mat flat(480, 640, CV_8U, cv::Scalar(90));
  EXPECT_EQ(error_of([&] {
              AreaTracker(flat, Area());
            }).rfind("the area has too little texture to track: 0 corners in it, 20 needed", 0),
            0u);
  const Lasso far = Lasso::FromVertices({{700, 10}, {800, 10}, {750, 90}});
  EXPECT_EQ(error_of([&] { AreaTracker(texture, far); }),
            "the area (700..800, 10..90 px) lies outside the 640x480 image");
  EXPECT_NE(error_of([&] { AreaTracker(cv::Mat(), Area()); }).find("8-bit grey"),
            std::string::npos);
  TrackerConfig config;
  config.window_px = 20;
  EXPECT_EQ(error_of([&] { AreaTracker(texture, Area(), config); }),
            "tracker.window_px must be odd and in [3, 101], got 20");

  AreaTracker tracker(texture, Area());
  const cv::Mat small = Texture(6, 320, 240);
  EXPECT_FALSE(tracker.Update(small).tracked);
  EXPECT_EQ(tracker.status().reason, "the frame is 320x240, the area was drawn on 640x480");
  cv::Mat colour;
  cv::cvtColor(texture, colour, cv::COLOR_GRAY2BGR);
  EXPECT_FALSE(tracker.Update(colour).tracked);
  EXPECT_EQ(tracker.status().reason, "the frame is not an 8-bit grey image");
  EXPECT_TRUE(tracker.Update(texture).tracked);  // and it carries on
}

}  // namespace
}  // namespace keepout
