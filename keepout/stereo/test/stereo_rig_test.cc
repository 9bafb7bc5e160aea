#include "keepout/camera/stereo_rig.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

StereoRig Endoscope() {
  StereoRig rig;
  rig.left = CameraModel::Pinhole(640, 480, 560, 561, 318, 241);
  rig.left.distortion_model = DistortionModel::kPlumbBob;
  rig.left.distortion = {-0.21, 0.05, 0.001, -0.0005, 0.0};
  rig.right = CameraModel::Pinhole(640, 480, 558, 559, 322, 239);
  rig.right.distortion_model = DistortionModel::kPlumbBob;
  rig.right.distortion = {-0.2, 0.04, 0.0, 0.0, 0.0};
  rig.R = Eigen::AngleAxisd(0.01, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  rig.T = {-0.0052, 0.00003, -0.00005};
  return rig;
}

std::string Temp(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("keepout_rig_" + name)).string();
}

TEST(StereoRigTest, RoundTripsThroughOpenCvYaml) {
  const StereoRig rig = Endoscope();
  const StereoRig back = ParseStereoRig(FormatStereoRig(rig));
  EXPECT_EQ(back.left.width, 640);
  EXPECT_NEAR((back.left.K() - rig.left.K()).norm(), 0.0, 1e-9);
  EXPECT_NEAR((back.right.K() - rig.right.K()).norm(), 0.0, 1e-9);
  ASSERT_EQ(back.left.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(back.left.distortion[0], -0.21);
  EXPECT_NEAR((back.R - rig.R).norm(), 0.0, 1e-12);
  EXPECT_NEAR((back.T - rig.T).norm(), 0.0, 1e-15);
  EXPECT_NEAR(back.baseline_m(), rig.T.norm(), 1e-15);
  const std::string path = Temp("rig.yaml");
  WriteStereoRig(path, rig);
  EXPECT_NEAR((ReadStereoRig(path).T - rig.T).norm(), 0.0, 1e-15);
  std::filesystem::remove(path);
}

TEST(StereoRigTest, MalformedOrInconsistentFilesAreNamed) {
  std::string text = FormatStereoRig(Endoscope());
  auto expect_error = [](const std::string& yaml, const std::string& words) {
    try {
      ParseStereoRig(yaml, "rig.yaml");
      ADD_FAILURE() << "no error for " << words;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("rig.yaml"), std::string::npos) << e.what();
    }
  };
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return at == std::string::npos ? t : t.replace(at, from.size(), to);
  };
  expect_error(replace("K2:", "Kx:"), "K2: missing");
  expect_error(replace("image_width: 640", "image_width: wide"), "image_width");
  expect_error("not: [yaml", "");
  // T in millimetres, as the Hamlyn files give it, is caught.
  StereoRig mm = Endoscope();
  mm.T *= 1000;
  EXPECT_THROW(FormatStereoRig(mm), InputError);
  StereoRig mirrored = Endoscope();
  mirrored.R = -mirrored.R;
  EXPECT_THROW(mirrored.Validate(), InputError);
  StereoRig sizes = Endoscope();
  sizes.right.width = 720;
  EXPECT_THROW(sizes.Validate(), InputError);
  EXPECT_THROW(ReadStereoRig(Temp("absent.yaml")), InputError);
}

TEST(StereoRigTest, ReadsARectifiedRosPair) {
  const std::string left = Temp("left.yaml"), right = Temp("right.yaml");
  auto info = [](double tx) {
    char text[1024];
    std::snprintf(text, sizeof text,
                  "image_width: 640\nimage_height: 480\ncamera_name: c\n"
                  "camera_matrix: {rows: 3, cols: 3, data: [560, 0, 320, 0, 560, 240, 0, 0, 1]}\n"
                  "distortion_model: plumb_bob\n"
                  "distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}\n"
                  "rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}\n"
                  "projection_matrix: {rows: 3, cols: 4, data: [550, 0, 321, %g, 0, 550, 239, 0, "
                  "0, 0, 1, 0]}\n",
                  tx);
    return std::string(text);
  };
  std::ofstream(left) << info(0);
  std::ofstream(right) << info(-550 * 0.005);
  const StereoRig rig = ReadRosStereoPair(left, right);
  EXPECT_DOUBLE_EQ(rig.left.fx, 550);
  EXPECT_FALSE(rig.left.HasDistortion());
  EXPECT_NEAR(rig.T.x(), -0.005, 1e-15);
  std::ofstream(right) << info(0);  // no baseline
  EXPECT_THROW(ReadRosStereoPair(left, right), InputError);
  std::filesystem::remove(left);
  std::filesystem::remove(right);
}

TEST(StereoRigTest, ReadsTheHamlynCalibration) {
  const std::filesystem::path folder =
      std::filesystem::path(KEEPOUT_SHARED_DATA_DIR) / "hamlyn-heart-phantom";
  if (!std::filesystem::exists(folder / "calib.l2r.4x4")) {
    GTEST_SKIP() << "shared data absent: " << folder;
  }
  const StereoRig rig = ReadHamlynCalibration(folder, 360, 288);
  EXPECT_NEAR(rig.left.fx, 391.656525, 1e-9);
  EXPECT_NEAR(rig.right.cx, 190.896454, 1e-9);
  EXPECT_NEAR(rig.T.x(), -0.005520739, 1e-12);  // millimetres in the file, metres here
  EXPECT_NEAR(rig.baseline_m(), 0.00552, 1e-5);
  EXPECT_NEAR((rig.R.transpose() * rig.R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_THROW(ReadHamlynCalibration(folder / "absent", 360, 288), InputError);
}

}  // namespace
}  // namespace keepout
