#include "keepout/stereo/stereo_depth.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "keepout/common/error.h"
#include "keepout/fixtures/synthetic_stereo.h"

namespace keepout {
namespace {

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// A 5 mm endoscope at 640x480 looking at textured tissue 65-75 mm away: a slightly rotated right
// camera, and lens distortion on both.
StereoRig SyntheticRig() {
  StereoRig rig;
  rig.left = CameraModel::Pinhole(640, 480, 560, 560, 321, 238);
  rig.left.distortion_model = DistortionModel::kPlumbBob;
  rig.left.distortion = {-0.08, 0.01, 0, 0, 0};
  rig.right = CameraModel::Pinhole(640, 480, 558, 559, 318, 242);
  rig.right.distortion_model = DistortionModel::kPlumbBob;
  rig.right.distortion = {-0.07, 0.008, 0, 0, 0};
  rig.R = Eigen::AngleAxisd(0.008, Eigen::Vector3d(0.1, 1, 0.05).normalized()).toRotationMatrix();
  rig.T = {-0.005, 0.0001, -0.0001};
  return rig;
}

// Each valid point's relative depth error, signed: rotated back into the left camera's frame and
// compared with the surface's depth along the same ray.
std::vector<double> SignedDepthErrors(const StereoFrame& frame, const StereoDepth& depth,
                                      const StereoScene& scene) {
  const Eigen::Matrix3d to_left = depth.R1().transpose();
  std::vector<double> errors;
  for (const Eigen::Vector3f& p : frame.cloud.points) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d x = to_left * p.cast<double>();
    const std::optional<Eigen::Vector3d> truth = scene.Intersect(Eigen::Vector3d::Zero(), x);
    if (!truth) {
      ADD_FAILURE() << "a point off the scene: " << x.transpose();
      continue;
    }
    errors.push_back((x.norm() - truth->norm()) / truth->norm());
  }
  return errors;
}

std::vector<double> Magnitudes(std::vector<double> v) {
  for (double& x : v) x = std::abs(x);
  return v;
}

// How many points have no depth; each of them must have a NaN disparity too.
std::size_t PointsWithoutDepth(const StereoFrame& frame) {
  std::size_t nan = 0;
  for (std::size_t i = 0; i < frame.cloud.size(); ++i) {
    if (frame.cloud.points[i].allFinite()) continue;
    ++nan;
    const int r = static_cast<int>(i / frame.cloud.width),
              c = static_cast<int>(i % frame.cloud.width);
    EXPECT_TRUE(std::isnan(frame.disparity.at<float>(r, c))) << r << "," << c;
  }
  return nan;
}

TEST(StereoDepthTest, ASyntheticPairReconstructsWithinOnePercent) {
  const StereoRig rig = SyntheticRig();
  StereoScene scene;
  scene.base_depth_m = 0.07;
  scene.wave_amplitude_m = 0.005;
  const auto [left, right] = RenderStereoPair(rig, scene);
  const StereoDepth depth(rig);
  const StereoFrame frame = depth.Compute(left, right);
  ASSERT_TRUE(frame.cloud.organized());
  EXPECT_EQ(frame.cloud.width, 640u);
  // Each point must lie on the true surface.
  const std::vector<double> signed_errors = SignedDepthErrors(frame, depth, scene);
  const std::vector<double> errors = Magnitudes(signed_errors);
  const double valid = static_cast<double>(frame.valid) / static_cast<double>(frame.cloud.size());
  std::printf(
      "synthetic pair: %.1f %% valid, depth error median %.3f %%, p95 %.3f %% (signed "
      "median %+.3f %%)\n",
      100 * valid, 100 * Percentile(errors, 0.5), 100 * Percentile(errors, 0.95),
      100 * Percentile(signed_errors, 0.5));
  EXPECT_EQ(errors.size(), frame.valid);
  EXPECT_GT(valid, 0.7);
  EXPECT_LT(Percentile(errors, 0.95), 0.01);
  EXPECT_LT(Percentile(errors, 0.5), 0.005);
}

TEST(StereoDepthTest, InvalidPixelsAreNaNNeverFarAway) {
  const StereoRig rig = SyntheticRig();
  const auto [left, right] = RenderStereoPair(rig);
  cv::Mat blank_right = right.clone();
  blank_right(cv::Rect(200, 100, 120, 120)).setTo(128);  // nothing to match there
  SgbmParams params;
  params.max_depth_m = 0.2;
  const StereoFrame frame = StereoDepth(rig, params).Compute(left, blank_right);
  std::size_t nan = 0;
  for (std::size_t i = 0; i < frame.cloud.size(); ++i) {
    const Eigen::Vector3f& p = frame.cloud.points[i];
    const float d = frame.disparity.at<float>(static_cast<int>(i / 640), static_cast<int>(i % 640));
    if (!p.allFinite()) {
      ++nan;
      EXPECT_TRUE(std::isnan(d));
      continue;
    }
    EXPECT_GT(d, 0.0f);
    EXPECT_LE(p.z(), 0.2f);
    EXPECT_GE(p.z(), 0.01f);
  }
  EXPECT_GT(nan, 120u * 120u / 2);  // the blank square (and the left border) have no depth
  EXPECT_EQ(nan + frame.valid, frame.cloud.size());
}

// The cloud is OpenCV's reprojectImageTo3D of the frame's own disparity (Q from the rectified
// camera and the baseline), pixel for pixel, at full and at half resolution; and that disparity is
// Disparity()'s (the matcher's, converted once), except where the depth is out of range (NaN).
TEST(StereoDepthTest, TheCloudIsOpenCvsReprojectionOfItsDisparity) {
  StereoRig rig;  // an already rectified pair
  rig.left = CameraModel::Pinhole(640, 480, 560, 560, 321, 238);
  rig.right = rig.left;
  rig.T = {-0.005, 0, 0};
  StereoScene scene;
  scene.base_depth_m = 0.07;
  scene.wave_amplitude_m = 0.005;
  const auto [left, right] = RenderStereoPair(rig, scene);
  for (const bool half : {false, true}) {
    SgbmParams params;
    params.half_resolution = half;
    params.max_depth_m = 0.072;  // some of the surface lies beyond: NaN there
    const StereoDepth depth(rig, params, /*rectified=*/true);
    const StereoFrame frame = depth.Compute(left, right);
    const cv::Mat matched = depth.Disparity(left, right);
    const CameraModel& k = depth.rectified_left();
    cv::Mat q = (cv::Mat_<double>(4, 4) << 1, 0, 0, -k.cx, 0, 1, 0, -k.cy, 0, 0, 0, k.fx, 0, 0,
                 1.0 / depth.baseline_m(), 0);
    cv::Mat xyz;
    cv::reprojectImageTo3D(frame.disparity, xyz, q, false, CV_32F);
    std::size_t valid = 0, beyond = 0;
    for (int r = 0; r < 480; ++r) {
      for (int c = 0; c < 640; ++c) {
        const Eigen::Vector3f& p =
            frame.cloud.points[static_cast<std::size_t>(r) * 640 + static_cast<std::size_t>(c)];
        const float d = frame.disparity.at<float>(r, c), m = matched.at<float>(r, c);
        if (std::isnan(d)) {
          ASSERT_FALSE(p.allFinite()) << r << "," << c;
          beyond += std::isfinite(m);  // matched, but out of the depth range
          continue;
        }
        ++valid;
        ASSERT_EQ(d, m) << r << "," << c;
        const cv::Vec3f o = xyz.at<cv::Vec3f>(r, c);
        ASSERT_TRUE(p.allFinite());
        EXPECT_NEAR(p.x(), o[0], 1e-6f * std::abs(o[2])) << r << "," << c;
        EXPECT_NEAR(p.y(), o[1], 1e-6f * std::abs(o[2])) << r << "," << c;
        EXPECT_NEAR(p.z(), o[2], 1e-6f * std::abs(o[2])) << r << "," << c;
        EXPECT_LE(p.z(), 0.072f);
      }
    }
    EXPECT_EQ(valid, frame.valid) << (half ? "half" : "full");
    EXPECT_GT(valid, 640u * 480u / 5) << (half ? "half" : "full");
    EXPECT_GT(beyond, 1000u) << (half ? "half" : "full");
  }
}

TEST(StereoDepthTest, BadInputIsNamed) {
  const StereoRig rig = SyntheticRig();
  const StereoDepth depth(rig);
  EXPECT_THROW(depth.Compute(cv::Mat(), cv::Mat()), InputError);
  EXPECT_THROW(depth.Compute(cv::Mat(100, 100, CV_8UC1), cv::Mat(100, 100, CV_8UC1)), InputError);
  SgbmParams bad;
  bad.num_disparities = 60;
  EXPECT_THROW(StereoDepth(rig, bad), InputError);
  bad = {};
  bad.block_size = 4;
  EXPECT_THROW(StereoDepth(rig, bad), InputError);
  EXPECT_THROW(StereoDepth(rig, {}, /*rectified=*/true), InputError);  // R != I
}

// Half-resolution matching on the synthetic pair: the cloud is still organised at full
// resolution, every valid point still lies on the true surface (within 2 % at p95), and most
// pixels still have depth.
TEST(StereoDepthTest, HalfResolutionKeepsTheFullGridAndTheSurface) {
  const StereoRig rig = SyntheticRig();
  StereoScene scene;
  scene.base_depth_m = 0.07;
  scene.wave_amplitude_m = 0.005;
  const auto [left, right] = RenderStereoPair(rig, scene);
  SgbmParams params;
  params.half_resolution = true;
  const StereoDepth depth(rig, params);
  const StereoFrame frame = depth.Compute(left, right);
  ASSERT_TRUE(frame.cloud.organized());
  EXPECT_EQ(frame.cloud.width, 640u);
  EXPECT_EQ(frame.cloud.height, 480u);
  EXPECT_EQ(frame.disparity.cols, 640);
  const std::size_t nan = PointsWithoutDepth(frame);
  const std::vector<double> errors = Magnitudes(SignedDepthErrors(frame, depth, scene));
  const double valid = static_cast<double>(frame.valid) / static_cast<double>(frame.cloud.size());
  std::printf(
      "synthetic pair, half resolution: %.1f %% valid, depth error median %.3f %%, p95 %.3f %%\n",
      100 * valid, 100 * Percentile(errors, 0.5), 100 * Percentile(errors, 0.95));
  EXPECT_EQ(nan + frame.valid, frame.cloud.size());
  EXPECT_GT(valid, 0.7);
  // Half the disparity resolution: about twice full resolution's error (0.27 % and 0.67 %).
  EXPECT_LT(Percentile(errors, 0.95), 0.02);
  EXPECT_LT(Percentile(errors, 0.5), 0.01);
}

// A random-dot stereogram: a square 40 px away in front of a background 20 px away. Half
// resolution finds both, and brings no point back in mid-air between them (a disparity
// interpolated across the edge would be one): no more such pixels than full resolution has.
TEST(StereoDepthTest, HalfResolutionInterpolatesNoPointAcrossADepthEdge) {
  const int w = 320, h = 240, near = 40, far = 20;
  cv::RNG rng(5);
  cv::Mat back(h, w + near, CV_8U), front(h, w + near, CV_8U);
  rng.fill(back, cv::RNG::UNIFORM, 0, 256);
  rng.fill(front, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(back, back, cv::Size(3, 3), 0.7);
  cv::GaussianBlur(front, front, cv::Size(3, 3), 0.7);
  const cv::Rect square(130, 70, 100, 100);
  cv::Mat left(h, w, CV_8U), right(h, w, CV_8U);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      left.at<std::uint8_t>(r, c) =
          square.contains({c, r}) ? front.at<std::uint8_t>(r, c) : back.at<std::uint8_t>(r, c);
      // The right camera sees the left pixel c at c - disparity.
      const bool in_front = square.contains({c + near, r});
      right.at<std::uint8_t>(r, c) =
          in_front ? front.at<std::uint8_t>(r, c + near) : back.at<std::uint8_t>(r, c + far);
    }
  }
  const StereoRig rig =
      StereoRig::Rectified(CameraModel::Pinhole(w, h, 300, 300, w / 2.0, h / 2.0), 0.005);
  const auto count = [&](bool half, int* mid_air, int* wrong) {
    SgbmParams params;
    params.half_resolution = half;
    params.max_depth_m = 1e3;
    params.min_depth_m = 1e-6;
    const cv::Mat d = StereoDepth(rig, params, true).Disparity(left, right);
    *mid_air = *wrong = 0;
    for (int r = 0; r < h; ++r) {
      for (int c = 64; c < w; ++c) {  // left of 64 px, no match is possible
        const float v = d.at<float>(r, c);
        if (!std::isfinite(v)) continue;
        if (v > far + 2 && v < near - 2) ++*mid_air;
        // Away from the square's edges (8 px, and the occluded band on its left):
        cv::Rect inner = square;
        inner.x += 8;
        inner.y += 8;
        inner.width -= 16;
        inner.height -= 16;
        cv::Rect outer(square.x - 8 - (near - far), square.y - 8, square.width + 16 + near - far,
                       square.height + 16);
        const float truth = inner.contains({c, r}) ? near : far;
        if ((inner.contains({c, r}) || !outer.contains({c, r})) && std::abs(v - truth) > 2)
          ++*wrong;
      }
    }
  };
  int full_mid = 0, full_wrong = 0, half_mid = 0, half_wrong = 0;
  count(false, &full_mid, &full_wrong);
  count(true, &half_mid, &half_wrong);
  std::printf(
      "depth edge: mid-air pixels full %d, half %d; wrong away from the edge full %d, half %d\n",
      full_mid, half_mid, full_wrong, half_wrong);
  EXPECT_LE(half_mid, full_mid + w / 10);
  EXPECT_LT(half_wrong, w * h / 100);
}

// Middlebury: bad-pixel rates over pixels with known ground truth, ours next to plain OpenCV SGBM
// (its default parameters, with enough disparities for the scene).
struct BadPixels {
  double over1 = 0, over2 = 0, invalid = 0;
};

BadPixels Evaluate(const cv::Mat& disparity, const cv::Mat& truth, double scale) {
  BadPixels rates;
  int known = 0;
  const int border = 18;  // the standard evaluation leaves the outer border out (tsukuba: 18)
  for (int r = border; r < truth.rows - border; ++r) {
    for (int c = border; c < truth.cols - border; ++c) {
      const int g = truth.at<std::uint8_t>(r, c);
      if (g == 0) continue;
      ++known;
      const float d = disparity.at<float>(r, c);
      const double error = std::isfinite(d) ? std::abs(d - g / scale) : INFINITY;
      rates.over1 += error > 1 ? 1 : 0;
      rates.over2 += error > 2 ? 1 : 0;
      rates.invalid += std::isfinite(d) ? 0 : 1;
    }
  }
  rates.over1 /= known;
  rates.over2 /= known;
  rates.invalid /= known;
  return rates;
}

cv::Mat PlainSgbm(const cv::Mat& left, const cv::Mat& right, int disparities) {
  cv::Mat fixed, out;
  cv::StereoSGBM::create(0, disparities)->compute(left, right, fixed);
  fixed.convertTo(out, CV_32F, 1.0 / 16);
  out.setTo(NAN, fixed < 0);
  return out;
}

TEST(StereoDepthTest, MiddleburyBadPixelRates) {
  const std::filesystem::path root =
      std::filesystem::path(KEEPOUT_SHARED_DATA_DIR) / "middlebury-classic";
  struct Case {
    const char *name, *left, *right, *truth;
    double scale;
    int disparities;
  };
  const Case cases[] = {{"tsukuba", "im3.png", "im4.png", "disp3.pgm", 16, 16},
                        {"venus", "im2.png", "im6.png", "disp2.pgm", 8, 32}};
  for (const Case& c : cases) {
    const std::filesystem::path folder = root / c.name;
    if (!std::filesystem::exists(folder / c.truth)) {
      GTEST_SKIP() << "shared data absent: " << folder;
    }
    const cv::Mat left = cv::imread((folder / c.left).string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat right = cv::imread((folder / c.right).string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat truth = cv::imread((folder / c.truth).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(left.empty() || right.empty() || truth.empty());
    const StereoRig rig = StereoRig::Rectified(
        CameraModel::Pinhole(left.cols, left.rows, 500, 500, left.cols / 2.0, left.rows / 2.0),
        0.1);
    SgbmParams params;
    params.num_disparities = c.disparities;
    const BadPixels ours =
        Evaluate(StereoDepth(rig, params, true).Disparity(left, right), truth, c.scale);
    const BadPixels plain = Evaluate(PlainSgbm(left, right, c.disparities), truth, c.scale);
    params.half_resolution = true;
    const BadPixels half =
        Evaluate(StereoDepth(rig, params, true).Disparity(left, right), truth, c.scale);
    std::printf("%s: half resolution bad>1 %.1f %%, bad>2 %.1f %% (invalid %.1f %%)\n", c.name,
                100 * half.over1, 100 * half.over2, 100 * half.invalid);
    EXPECT_LT(half.over2, 0.15) << c.name;
    std::printf(
        "%s: keepout bad>1 %.1f %%, bad>2 %.1f %% (invalid %.1f %%); plain SGBM bad>1 "
        "%.1f %%, bad>2 %.1f %% (invalid %.1f %%)\n",
        c.name, 100 * ours.over1, 100 * ours.over2, 100 * ours.invalid, 100 * plain.over1,
        100 * plain.over2, 100 * plain.invalid);
    EXPECT_LT(ours.over2, 0.15) << c.name;
    EXPECT_LE(ours.over2, plain.over2 + 0.01) << c.name;
  }
}

TEST(StereoDepthTest, HamlynHeartPhantomGivesACloudInFrontOfTheEndoscope) {
  const std::filesystem::path folder =
      std::filesystem::path(KEEPOUT_SHARED_DATA_DIR) / "hamlyn-heart-phantom";
  if (!std::filesystem::exists(folder / "f7_dynamic_deint_L_0100.png")) {
    GTEST_SKIP() << "shared data absent: " << folder;
  }
  const cv::Mat left = cv::imread((folder / "f7_dynamic_deint_L_0100.png").string());
  const cv::Mat right = cv::imread((folder / "f7_dynamic_deint_R_0100.png").string());
  const StereoRig rig = ReadHamlynCalibration(folder, left.cols, left.rows);
  const StereoFrame frame = StereoDepth(rig).Compute(left, right);
  std::vector<double> z;
  for (const Eigen::Vector3f& p : frame.cloud.points) {
    if (p.allFinite()) z.push_back(p.z());
  }
  const double valid = static_cast<double>(frame.valid) / static_cast<double>(frame.cloud.size());
  std::printf("Hamlyn phantom: %.1f %% valid, depth p5 %.1f mm, median %.1f mm, p95 %.1f mm\n",
              100 * valid, 1e3 * Percentile(z, 0.05), 1e3 * Percentile(z, 0.5),
              1e3 * Percentile(z, 0.95));
  EXPECT_GT(valid, 0.4);
  // Half resolution against full resolution on the same pair: where both have depth, how far
  // apart they are.
  SgbmParams half_params;
  half_params.half_resolution = true;
  const StereoFrame half = StereoDepth(rig, half_params).Compute(left, right);
  std::vector<double> apart;
  for (std::size_t i = 0; i < frame.cloud.size(); ++i) {
    const Eigen::Vector3f &a = frame.cloud.points[i], &b = half.cloud.points[i];
    if (a.allFinite() && b.allFinite()) apart.push_back(std::abs(b.z() - a.z()) / a.z());
  }
  const double half_valid =
      static_cast<double>(half.valid) / static_cast<double>(half.cloud.size());
  std::printf(
      "Hamlyn phantom, half resolution: %.1f %% valid; depth against full resolution, median "
      "%.2f %%, p95 %.2f %% apart\n",
      100 * half_valid, 100 * Percentile(apart, 0.5), 100 * Percentile(apart, 0.95));
  EXPECT_GT(half_valid, 0.4);
  EXPECT_LT(Percentile(apart, 0.5), 0.02);
  // The phantom sits a few centimetres in front of the endoscope.
  EXPECT_GT(Percentile(z, 0.05), 0.02);
  EXPECT_LT(Percentile(z, 0.95), 0.2);
}

}  // namespace
}  // namespace keepout
