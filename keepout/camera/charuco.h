#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "keepout/camera/camera_model.h"
#include "keepout/camera/stereo_rig.h"

namespace keepout {

/// A ChArUco board (OpenCV's aruco module): a chessboard of squares_x x squares_y squares with
/// ArUco markers from `dictionary` in its white squares; lengths in metres.
struct CharucoBoardSpec {
  int squares_x = 0, squares_y = 0;
  double square_m = 0, marker_m = 0;
  std::string dictionary = "DICT_4X4_50";

  /// "SX,SY,SQUARE_M,MARKER_M,DICT", for example "7,5,0.004,0.003,DICT_4X4_50".
  /// @throws InputError naming the bad part.
  static CharucoBoardSpec Parse(const std::string& text);
  /// @throws InputError naming the bad setting.
  void Validate() const;
  /// The board as printed: `width_px` wide, squares_y/squares_x as tall, no margin.
  cv::Mat Draw(int width_px) const;
};

struct CalibrationResult {
  CameraModel camera;
  double rms_px = 0;  ///< reprojection error over the used images
  int images_used = 0;
  std::vector<std::string> skipped;  ///< images where too few corners were found
};

/// Intrinsic calibration from views of the board (plumb_bob distortion, k3 included). Images
/// where fewer than 6 ChArUco corners are found are skipped and named.
/// @throws InputError if fewer than 4 images are usable, or the images differ in size.
CalibrationResult CalibrateCharuco(const std::vector<cv::Mat>& images,
                                   const std::vector<std::string>& names,
                                   const CharucoBoardSpec& board);

struct StereoCalibrationResult {
  StereoRig rig;
  CalibrationResult left, right;
  double rms_stereo_px = 0;
  int pairs_used = 0;
};

/// Both cameras' intrinsics, then R and T (x_R = R x_L + T) from the corners both saw.
/// @throws InputError if fewer than 4 pairs see enough common corners.
StereoCalibrationResult CalibrateCharucoStereo(const std::vector<cv::Mat>& left,
                                               const std::vector<cv::Mat>& right,
                                               const std::vector<std::string>& names,
                                               const CharucoBoardSpec& board);

/// The images of a folder (png, jpg, jpeg, bmp, tif, tiff), sorted by name.
/// @throws InputError if the folder is missing or holds none, or one cannot be read.
std::vector<std::filesystem::path> ListImages(const std::filesystem::path& folder);

}  // namespace keepout
