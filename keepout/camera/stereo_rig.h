#pragma once

#include <filesystem>
#include <string>

#include <Eigen/Core>

#include "keepout/camera/camera_model.h"

namespace keepout {

/// A calibrated stereo endoscope (keepout/stereo turns its images into a cloud): the two cameras
/// and the rigid motion from the left camera's frame to the right's, x_R = R·x_L + T (OpenCV's
/// stereoCalibrate convention; T in metres).
struct StereoRig {
  CameraModel left, right;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d T = Eigen::Vector3d::Zero();

  /// An already rectified pair: both cameras `left_rectified`, R = I, T = (−baseline, 0, 0).
  static StereoRig Rectified(const CameraModel& left_rectified, double baseline_m);

  double baseline_m() const { return T.norm(); }

  /// Both cameras valid and of one size; R a rotation; T finite, non-zero and under 1 m.
  /// @throws InputError naming the field.
  void Validate() const;
};

/// Reads an OpenCV FileStorage YAML with `image_width`, `image_height`, `K1`, `D1`, `K2`, `D2`,
/// `R` and `T` (metres). @throws InputError naming the file and the field.
StereoRig ReadStereoRig(const std::filesystem::path& path);
StereoRig ParseStereoRig(const std::string& text, const std::string& source = "stereo YAML");
std::string FormatStereoRig(const StereoRig& rig);
/// Writes atomically.
void WriteStereoRig(const std::filesystem::path& path, const StereoRig& rig);

/// A pair of ROS camera_info YAMLs of a rectified pair: the right one's projection matrix carries
/// the baseline, P_R(0, 3) = −fx·baseline. @throws InputError if they do not describe one.
StereoRig ReadRosStereoPair(const std::filesystem::path& left, const std::filesystem::path& right);

/// The plain-text calibration of the Hamlyn datasets, in a folder: calib.left.intrinsic.txt and
/// calib.right.intrinsic.txt (3x3 K), calib.left.distortion.txt and calib.right.distortion.txt
/// (k1 k2 p1 p2 k3), calib.l2r.4x4 (the left-to-right transform, millimetres). The image size is
/// not in these files and must be given. @throws InputError naming the file.
StereoRig ReadHamlynCalibration(const std::filesystem::path& folder, int width, int height);

}  // namespace keepout
