// Test helper for the CLI contract: renders ChArUco board views with known intrinsics into a
// folder (mono) or its left/ and right/ subfolders (stereo), for `keepout calibrate` to recover.
//   board_views DIR [--stereo]
// Camera: 640x480, fx 600, fy 604, cx 323.5, cy 236, k1 -0.12, k2 0.03; the right camera is the
// same lens 5 mm to the right (T = (-0.005, 0, 0)). Board: 9,7,0.003,0.0022,DICT_4X4_50.

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "keepout/camera/charuco.h"
#include "keepout/fixtures/synthetic_board.h"

int main(int argc, char** argv) {
  using namespace keepout;
  if (argc < 2) {
    std::fprintf(stderr, "usage: board_views DIR [--stereo]\n");
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  const bool stereo = argc > 2 && std::strcmp(argv[2], "--stereo") == 0;
  CameraModel camera = CameraModel::Pinhole(640, 480, 600, 604, 323.5, 236);
  camera.distortion_model = DistortionModel::kPlumbBob;
  camera.distortion = {-0.12, 0.03, 0, 0, 0};
  const CharucoBoardSpec board = CharucoBoardSpec::Parse("9,7,0.003,0.0022,DICT_4X4_50");
  cv::Mat print;
  cv::GaussianBlur(board.Draw(720), print, cv::Size(5, 5), 1.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> tilt(-0.44, 0.44), spin(-0.26, 0.26), shift(-0.009, 0.009),
      depth(0.055, 0.07);
  const Eigen::Vector3d centre_B(9 * 0.003 / 2, 7 * 0.003 / 2, 0);
  const Eigen::Vector3d T(-0.005, 0, 0);
  std::filesystem::create_directories(stereo ? dir / "left" : dir);
  if (stereo) std::filesystem::create_directories(dir / "right");
  for (int i = 0; i < 12; ++i) {
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(spin(rng), Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    const Eigen::Vector3d t = Eigen::Vector3d(shift(rng), shift(rng), depth(rng)) - R * centre_B;
    char name[32];
    std::snprintf(name, sizeof name, "view%02d.png", i);
    const cv::Mat left = RenderPlanarTarget(camera, print, 0.027, 0.021, R, t);
    cv::imwrite(((stereo ? dir / "left" : dir) / name).string(), left);
    if (stereo) {
      cv::imwrite((dir / "right" / name).string(),
                  RenderPlanarTarget(camera, print, 0.027, 0.021, R, t + T));
    }
  }
  return 0;
}
