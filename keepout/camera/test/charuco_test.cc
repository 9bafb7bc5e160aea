#include "keepout/camera/charuco.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "keepout/common/error.h"
#include "keepout/fixtures/synthetic_board.h"

namespace keepout {
namespace {

// A 9 x 7 board of 3 mm squares, as an endoscope would see it 55-70 mm away.
const CharucoBoardSpec kBoard = CharucoBoardSpec::Parse("9,7,0.003,0.0022,DICT_4X4_50");

CameraModel Lens(double fx, double fy, double cx, double cy, double k1, double k2) {
  CameraModel camera = CameraModel::Pinhole(640, 480, fx, fy, cx, cy);
  camera.distortion_model = DistortionModel::kPlumbBob;
  camera.distortion = {k1, k2, 0, 0, 0};
  return camera;
}

// Board poses: tilted up to 25 degrees, 55-70 mm away, off-centre by up to 9 mm.
std::vector<Eigen::Isometry3d> Poses(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> tilt(-0.44, 0.44), spin(-0.26, 0.26), shift(-0.009, 0.009),
      depth(0.055, 0.07);
  std::vector<Eigen::Isometry3d> poses;
  const Eigen::Vector3d centre_B(9 * 0.003 / 2, 7 * 0.003 / 2, 0);
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(spin(rng), Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = R;
    pose.translation() = Eigen::Vector3d(shift(rng), shift(rng), depth(rng)) - R * centre_B;
    poses.push_back(pose);
  }
  return poses;
}

cv::Mat Print() {
  cv::Mat print = kBoard.Draw(720), blurred;
  cv::GaussianBlur(print, blurred, cv::Size(5, 5), 1.0);  // the print as a lens resolves it
  return blurred;
}

cv::Mat View(const CameraModel& camera, const cv::Mat& print, const Eigen::Isometry3d& pose_CB) {
  return RenderPlanarTarget(camera, print, 9 * 0.003, 7 * 0.003, pose_CB.linear(),
                            pose_CB.translation());
}

TEST(CharucoTest, RecoversKnownIntrinsicsWithinOnePercent) {
  const CameraModel truth = Lens(600, 604, 323.5, 236, -0.12, 0.03);
  const cv::Mat print = Print();
  std::vector<cv::Mat> images;
  std::vector<std::string> names;
  for (const Eigen::Isometry3d& pose : Poses(14, 3)) {
    images.push_back(View(truth, print, pose));
    names.push_back("view" + std::to_string(names.size()));
  }
  images.push_back(cv::Mat(480, 640, CV_8UC1, cv::Scalar(255)));  // a blank frame is skipped
  names.push_back("blank");
  const CalibrationResult result = CalibrateCharuco(images, names, kBoard);
  std::printf(
      "mono: fx %.2f (600), fy %.2f (604), cx %.2f (323.5), cy %.2f (236), k1 %.4f "
      "(-0.12), rms %.3f px, %d images\n",
      result.camera.fx, result.camera.fy, result.camera.cx, result.camera.cy,
      result.camera.distortion[0], result.rms_px, result.images_used);
  EXPECT_NEAR(result.camera.fx, 600, 6);
  EXPECT_NEAR(result.camera.fy, 604, 6.04);
  EXPECT_NEAR(result.camera.cx, 323.5, 6);
  EXPECT_NEAR(result.camera.cy, 236, 6);
  EXPECT_LT(result.rms_px, 1.0);
  EXPECT_GE(result.images_used, 12);
  ASSERT_EQ(result.skipped.size(), 1u);
  EXPECT_EQ(result.skipped[0], "blank");
}

TEST(CharucoTest, StereoRecoversTheBaseline) {
  const CameraModel left = Lens(600, 600, 320, 240, -0.1, 0.02);
  const CameraModel right = Lens(596, 597, 316, 243, -0.09, 0.015);
  const Eigen::Matrix3d R_RL =
      Eigen::AngleAxisd(0.01, Eigen::Vector3d(0.2, 1, 0).normalized()).toRotationMatrix();
  const Eigen::Vector3d T(-0.005, 0.0001, -0.0002);
  const cv::Mat print = Print();
  std::vector<cv::Mat> ls, rs;
  std::vector<std::string> names;
  for (const Eigen::Isometry3d& pose_LB : Poses(12, 5)) {
    Eigen::Isometry3d pose_RB = pose_LB;
    pose_RB.linear() = R_RL * pose_LB.linear();
    pose_RB.translation() = R_RL * pose_LB.translation() + T;
    ls.push_back(View(left, print, pose_LB));
    rs.push_back(View(right, print, pose_RB));
    names.push_back("pair" + std::to_string(names.size()));
  }
  const StereoCalibrationResult result = CalibrateCharucoStereo(ls, rs, names, kBoard);
  const double angle = Eigen::AngleAxisd(result.rig.R * R_RL.transpose()).angle();
  std::printf(
      "stereo: baseline %.4f mm (%.4f), rotation error %.3f deg, T (%.4f %.4f %.4f) mm, "
      "rms %.3f px\n",
      1e3 * result.rig.baseline_m(), 1e3 * T.norm(), angle * 180 / M_PI, 1e3 * result.rig.T.x(),
      1e3 * result.rig.T.y(), 1e3 * result.rig.T.z(), result.rms_stereo_px);
  EXPECT_NEAR(result.rig.baseline_m(), T.norm(), 0.01 * T.norm());
  EXPECT_LT(angle, 0.2 * M_PI / 180);
  EXPECT_NEAR(result.rig.left.fx, 600, 6);
  EXPECT_NEAR(result.rig.right.fx, 596, 5.96);
  EXPECT_GE(result.pairs_used, 10);
}

TEST(CharucoTest, BadBoardsAndTooFewViews) {
  EXPECT_THROW(CharucoBoardSpec::Parse("9,7,0.003,0.0022"), InputError);
  EXPECT_THROW(CharucoBoardSpec::Parse("9,x,0.003,0.0022,DICT_4X4_50"), InputError);
  EXPECT_THROW(CharucoBoardSpec::Parse("9,7,0.003,0.004,DICT_4X4_50"),
               InputError);                                                    // marker > square
  EXPECT_THROW(CharucoBoardSpec::Parse("9,7,3,2.2,DICT_4X4_50"), InputError);  // millimetres
  EXPECT_THROW(CharucoBoardSpec::Parse("9,7,0.003,0.0022,DICT_9X9_1"), InputError);
  EXPECT_THROW(CharucoBoardSpec::Parse("20,20,0.003,0.0022,DICT_4X4_50"),
               InputError);  // 200 markers
  EXPECT_EQ(CharucoBoardSpec::Parse("9,7,0.003,0.0022,4x4_50").dictionary, "DICT_4X4_50");
  const std::vector<cv::Mat> blank(5, cv::Mat(480, 640, CV_8UC1, cv::Scalar(255)));
  EXPECT_THROW(CalibrateCharuco(blank, {"a", "b", "c", "d", "e"}, kBoard), InputError);
  std::vector<cv::Mat> sizes = blank;
  sizes[2] = cv::Mat(240, 320, CV_8UC1);
  EXPECT_THROW(CalibrateCharuco(sizes, {"a", "b", "c", "d", "e"}, kBoard), InputError);
}

}  // namespace
}  // namespace keepout
