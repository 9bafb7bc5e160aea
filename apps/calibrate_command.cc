// `keepout calibrate`: ChArUco calibration from a folder of board images, mono or stereo;
// `keepout board`: the board to print.

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/image_file.h"
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "keepout/camera/camera_yaml.h"
#include "keepout/camera/charuco.h"
#include "keepout/camera/opencv_storage.h"
#include "keepout/camera/stereo_rig.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout::apps {
namespace {

std::vector<cv::Mat> ReadImages(const std::vector<std::filesystem::path>& paths,
                                std::vector<std::string>* names) {
  std::vector<cv::Mat> images;
  for (const auto& path : paths) {
    cv::Mat image = ReadImageFile(path.string(), cv::IMREAD_GRAYSCALE);
    images.push_back(image);
    names->push_back(path.filename().string());
  }
  return images;
}

void Report(const char* which, const CalibrationResult& result) {
  std::printf("%s: %d images used, reprojection error %.3f px; fx %.2f fy %.2f cx %.2f cy %.2f\n",
              which, result.images_used, result.rms_px, result.camera.fx, result.camera.fy,
              result.camera.cx, result.camera.cy);
  for (const std::string& name : result.skipped) {
    std::fprintf(stderr, "keepout calibrate: warning: %s: too few board corners, skipped\n",
                 name.c_str());
  }
}

// The rectification a ROS stereo pair carries (R1/R2 and P1/P2 of OpenCV's stereoRectify).
void Rectify(StereoRig* rig) {
  using internal::DistortionRow;
  using internal::ToCv;
  cv::Mat r1, r2, p1, p2, q;
  const cv::Mat t = ToCv(rig->T);
  const cv::Size size(rig->left.width, rig->left.height);
  cv::stereoRectify(ToCv(rig->left.K()), DistortionRow(rig->left.distortion), ToCv(rig->right.K()),
                    DistortionRow(rig->right.distortion), size, ToCv(rig->R), t, r1, r2, p1, p2, q,
                    cv::CALIB_ZERO_DISPARITY, 0.0, size);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      rig->left.rectification(r, c) = r1.at<double>(r, c);
      rig->right.rectification(r, c) = r2.at<double>(r, c);
    }
    for (int c = 0; c < 4; ++c) {
      rig->left.projection(r, c) = p1.at<double>(r, c);
      rig->right.projection(r, c) = p2.at<double>(r, c);
    }
  }
}

}  // namespace

int RunCalibrate(const CalibrateOptions& options) {
  const CharucoBoardSpec board = CharucoBoardSpec::Parse(options.board);
  const std::filesystem::path folder(options.images_dir);
  if (!options.stereo) {
    std::vector<std::string> names;
    const std::vector<cv::Mat> images = ReadImages(ListImages(folder), &names);
    std::printf("calibrating from %zu images...\n", images.size());
    std::fflush(stdout);
    CalibrationResult result = CalibrateCharuco(images, names, board);
    result.camera.name = "camera";
    WriteCameraYaml(options.out_path, result.camera, CameraYamlFlavour::kRos);
    Report("camera", result);
    std::printf("-> %s\n", options.out_path.c_str());
    return 0;
  }
  // Stereo: DIR/left and DIR/right, paired in name order.
  std::vector<std::string> left_names, right_names;
  const std::vector<cv::Mat> left = ReadImages(ListImages(folder / "left"), &left_names);
  const std::vector<cv::Mat> right = ReadImages(ListImages(folder / "right"), &right_names);
  if (left.size() != right.size()) {
    throw InputError(folder.string() + ": " + std::to_string(left.size()) +
                     " images in left/ but " + std::to_string(right.size()) +
                     " in right/; they pair in name order");
  }
  std::printf("calibrating from %zu pairs...\n", left.size());
  std::fflush(stdout);
  StereoCalibrationResult result = CalibrateCharucoStereo(left, right, left_names, board);
  result.rig.left.name = "left";
  result.rig.right.name = "right";
  // Compose everything, then write: an error leaves no file behind.
  const std::string rig_text = FormatStereoRig(result.rig);
  StereoRig ros = result.rig;
  Rectify(&ros);
  const std::filesystem::path out(options.out_path);
  const std::filesystem::path stem = out.parent_path() / out.stem();
  const std::string left_path = stem.string() + "_left.yaml",
                    right_path = stem.string() + "_right.yaml";
  const std::string left_text = FormatCameraYaml(ros.left, CameraYamlFlavour::kRos);
  const std::string right_text = FormatCameraYaml(ros.right, CameraYamlFlavour::kRos);
  WriteFileAtomically(out, rig_text);
  WriteFileAtomically(left_path, left_text);
  WriteFileAtomically(right_path, right_text);
  Report("left", result.left);
  Report("right", result.right);
  std::printf("stereo: %d pairs, reprojection error %.3f px, baseline %.3f mm\n", result.pairs_used,
              result.rms_stereo_px, 1e3 * result.rig.baseline_m());
  std::printf("-> %s (stereo YAML), %s and %s (ROS camera_info, rectified)\n", out.c_str(),
              left_path.c_str(), right_path.c_str());
  return 0;
}

int RunBoard(const BoardOptions& options) {
  const CharucoBoardSpec board = CharucoBoardSpec::Parse(options.board);
  RequireWithin("--width-px", options.width_px, 100, 20000);
  std::vector<std::uint8_t> png;
  if (!cv::imencode(".png", board.Draw(options.width_px), png)) {
    throw InputError("cannot encode the board as PNG");
  }
  WriteFileAtomically(options.out_path, std::string(png.begin(), png.end()));
  std::printf("%dx%d board, %g mm squares: print it at %.1f mm wide -> %s\n", board.squares_x,
              board.squares_y, 1e3 * board.square_m, 1e3 * board.square_m * board.squares_x,
              options.out_path.c_str());
  return 0;
}

}  // namespace keepout::apps
