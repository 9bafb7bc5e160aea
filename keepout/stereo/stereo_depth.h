#pragma once

#include <cstddef>
#include <string_view>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "keepout/camera/camera_model.h"
#include "keepout/camera/stereo_rig.h"
#include "keepout/cloud/point_cloud.h"

namespace keepout {

/// Semi-global block matching (OpenCV's StereoSGBM), with defaults for a stereo endoscope:
/// a 4-6 mm baseline and tissue 40-150 mm away.
struct SgbmParams {
  int min_disparity = 0;
  int num_disparities = 64;  ///< a positive multiple of 16
  int block_size = 5;        ///< odd, 1 to 11
  int p1 = 0, p2 = 0;        ///< smoothness penalties; 0: 8 and 32 x block_size²
  int uniqueness_percent = 5;
  int speckle_window = 100;  ///< 0: no speckle filter
  int speckle_range = 2;
  int disp12_max_diff = 1;
  int pre_filter_cap = 31;
  bool three_way = true;  ///< MODE_SGBM_3WAY: parallel over the cores, about 2x faster
  /// Match at half the resolution on each axis (the rectified pair shrunk by 2x2 averaging,
  /// half the disparities, a quarter of the speckle window), for a live view: about an eighth of
  /// the matching work. The disparity is brought back to the full grid, so the cloud stays
  /// organised at full resolution and aligned with the image: bilinear where the four nearest
  /// half-resolution disparities are valid and within one half-resolution pixel of each other,
  /// the nearest one otherwise (never a point interpolated across a depth edge), NaN where that
  /// one is invalid. What it costs in accuracy is in README (Measured: stereo).
  bool half_resolution = false;
  /// Depths outside [min, max] are not tissue in front of an endoscope: NaN.
  double min_depth_m = 0.01;
  double max_depth_m = 0.30;

  /// @throws InputError naming the parameter.
  /// @throws InputError naming the bad setting (WHERE.num_disparities, WHERE.block_size, ...).
  void Validate(std::string_view where = "stereo") const;
};

/// What one stereo pair gives.
struct StereoFrame {
  PointCloud cloud;        ///< organised, left rectified camera frame, metres; NaN: no depth
  cv::Mat disparity;       ///< CV_32F, pixels; NaN where invalid
  cv::Mat left_rectified;  ///< the rectified left image (what the cloud's pixels saw)
  std::size_t valid = 0;   ///< points with depth
};

/// The depth pipeline (thesis §3.2): rectify (OpenCV stereoRectify and initUndistortRectifyMap,
/// precomputed once per rig), match (SGBM), and turn disparities into an organised cloud in the
/// left rectified camera's frame. Invalid disparities (OpenCV's sentinel values, and any depth
/// out of range) become NaN, never far-away points. Compute() reuses its matcher's buffers, so one
/// StereoDepth serves one thread at a time.
class StereoDepth {
 public:
  /// @param rectified the images are already rectified (then the rig must have R = I and
  ///        T = (−b, 0, 0), and its left camera is the rectified one).
  /// @throws InputError for a bad rig or parameters.
  StereoDepth(const StereoRig& rig, const SgbmParams& params = {}, bool rectified = false);

  /// @throws InputError if an image is empty or not the rig's size.
  StereoFrame Compute(const cv::Mat& left, const cv::Mat& right) const;

  /// Disparity of a rectified pair alone (CV_32F, NaN invalid), for evaluation.
  cv::Mat Disparity(const cv::Mat& left_rectified, const cv::Mat& right_rectified) const;

  /// The left rectified camera: K from P1, no distortion; rectification = R1, projection = P1.
  const CameraModel& rectified_left() const { return rectified_left_; }
  /// The rotation from the left camera's frame to the left rectified frame.
  const Eigen::Matrix3d& R1() const { return r1_; }
  double baseline_m() const { return baseline_m_; }

 private:
  SgbmParams params_;
  bool rectified_;
  int width_, height_;
  cv::Mat map_l1_, map_l2_, map_r1_, map_r2_;  // fixed-point remap tables
  cv::Ptr<cv::StereoSGBM> matcher_;            // at the matching resolution (half, if asked)
  int match_min_disparity_ = 0;                // the matcher's minimum disparity, at its resolution
  CameraModel rectified_left_;
  Eigen::Matrix3d r1_ = Eigen::Matrix3d::Identity();
  double baseline_m_ = 0;
  double f_ = 0, cx_left_ = 0, cx_right_ = 0, cy_ = 0;
};

}  // namespace keepout
