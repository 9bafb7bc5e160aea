#include "keepout/stereo/stereo_depth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "keepout/camera/opencv_storage.h"
#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/common/parallel.h"

namespace keepout {
namespace {

cv::Mat Gray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return gray;
}

// The matcher's fixed-point disparity (16 x pixels) in pixels; NaN below `invalid_below` (OpenCV's
// invalid value is (min_disparity - 1) x 16).
inline float FixedToDisparity(std::int16_t fixed, int invalid_below) {
  return fixed < invalid_below ? std::numeric_limits<float>::quiet_NaN()
                               : static_cast<float>(fixed) / 16.0f;
}

// The cores share an image's rows (common/parallel.h), in parts of at least 16 rows.
int RowParts(int rows) { return std::min(MachineThreads(), std::max(1, rows / 16)); }

}  // namespace

void SgbmParams::Validate(std::string_view where) const {
  const std::string at(where);
  Require(num_disparities > 0 && num_disparities % 16 == 0 && num_disparities <= 1024,
          at + ".num_disparities", "a positive multiple of 16, at most 1024", num_disparities);
  RequireWithin(at + ".min_disparity", min_disparity, -1024, 1024);
  Require(block_size >= 1 && block_size <= 11 && block_size % 2 == 1, at + ".block_size",
          "odd, from 1 to 11", block_size);
  RequireWithin(at + ".p1", p1, 0, 1 << 20);
  Require(p2 >= 0 && (p2 == 0 || p2 > p1), at + ".p2",
          "0 (OpenCV's default) or above p1 (" + ShowValue(p1) + ")", p2);
  RequireWithin(at + ".uniqueness_percent", uniqueness_percent, 0, 100);
  RequireWithin(at + ".speckle_window", speckle_window, 0, 1 << 20);
  RequireWithin(at + ".speckle_range", speckle_range, 0, 1 << 20);
  RequireAbove(at + ".min_depth_m", min_depth_m, 0);
  Require(std::isfinite(max_depth_m) && max_depth_m > min_depth_m, at + ".max_depth_m",
          "finite and above min_depth_m (" + ShowValue(min_depth_m) + ")", max_depth_m);
}

StereoDepth::StereoDepth(const StereoRig& rig, const SgbmParams& params, bool rectified)
    : params_(params), rectified_(rectified), width_(rig.left.width), height_(rig.left.height) {
  rig.Validate();
  params_.Validate();
  const int b = params_.block_size;
  int min_disparity = params_.min_disparity, num_disparities = params_.num_disparities;
  int speckle_window = params_.speckle_window, speckle_range = params_.speckle_range;
  if (params_.half_resolution) {
    // The full range [min, min + num) in half-resolution pixels, rounded outwards; areas a
    // quarter as large; disparity steps half as large.
    min_disparity = static_cast<int>(std::floor(min_disparity / 2.0));
    const int max_disparity = (params_.min_disparity + params_.num_disparities + 1) / 2;
    num_disparities = std::max(16, (max_disparity - min_disparity + 15) / 16 * 16);
    speckle_window /= 4;
    speckle_range = std::max(1, speckle_range / 2);
  }
  match_min_disparity_ = min_disparity;
  matcher_ = cv::StereoSGBM::create(
      min_disparity, num_disparities, b, params_.p1 > 0 ? params_.p1 : 8 * b * b,
      params_.p2 > 0 ? params_.p2 : 32 * b * b, params_.disp12_max_diff, params_.pre_filter_cap,
      params_.uniqueness_percent, speckle_window, speckle_range,
      params_.three_way ? cv::StereoSGBM::MODE_SGBM_3WAY : cv::StereoSGBM::MODE_SGBM);
  const cv::Size size(width_, height_);
  if (rectified) {
    if ((rig.R - Eigen::Matrix3d::Identity()).norm() > 1e-9 || std::abs(rig.T.y()) > 0 ||
        std::abs(rig.T.z()) > 0 || !(rig.T.x() < 0)) {
      throw InputError("stereo: a rectified pair needs R = I and T = (-baseline, 0, 0)");
    }
    if (rig.left.HasDistortion()) throw InputError("stereo: a rectified camera has no distortion");
    rectified_left_ = rig.left;
    f_ = rig.left.fx;
    cx_left_ = cx_right_ = rig.left.cx;
    cy_ = rig.left.cy;
    baseline_m_ = -rig.T.x();
    if (std::abs(rig.left.fx - rig.left.fy) > 1e-9 * rig.left.fx || rig.left.skew != 0) {
      throw InputError("stereo: a rectified camera needs fx = fy and no skew");
    }
    return;
  }
  cv::Mat r1, r2, p1, p2, q;
  const cv::Mat t = internal::ToCv(rig.T);
  cv::stereoRectify(internal::ToCv(rig.left.K()), internal::DistortionRow(rig.left.distortion),
                    internal::ToCv(rig.right.K()), internal::DistortionRow(rig.right.distortion),
                    size, internal::ToCv(rig.R), t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY,
                    0.0, size);
  cv::initUndistortRectifyMap(internal::ToCv(rig.left.K()),
                              internal::DistortionRow(rig.left.distortion), r1, p1, size, CV_16SC2,
                              map_l1_, map_l2_);
  cv::initUndistortRectifyMap(internal::ToCv(rig.right.K()),
                              internal::DistortionRow(rig.right.distortion), r2, p2, size, CV_16SC2,
                              map_r1_, map_r2_);
  f_ = p1.at<double>(0, 0);
  cx_left_ = p1.at<double>(0, 2);
  cx_right_ = p2.at<double>(0, 2);
  cy_ = p1.at<double>(1, 2);
  baseline_m_ = -p2.at<double>(0, 3) / p2.at<double>(0, 0);
  if (!(baseline_m_ > 0)) {
    throw InputError(
        "stereo: rectification puts the right camera on the left (T.x must be < 0 "
        "for x_R = R x_L + T)");
  }
  rectified_left_ = CameraModel::Pinhole(width_, height_, f_, p1.at<double>(1, 1), cx_left_, cy_);
  rectified_left_.name = rig.left.name.empty() ? "left_rectified" : rig.left.name;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) r1_(r, c) = r1.at<double>(r, c);
    for (int c = 0; c < 4; ++c) rectified_left_.projection(r, c) = p1.at<double>(r, c);
  }
  rectified_left_.rectification = r1_;
}

cv::Mat StereoDepth::Disparity(const cv::Mat& left_rectified,
                               const cv::Mat& right_rectified) const {
  const int invalid_below = match_min_disparity_ * 16;
  cv::Mat fixed;  // 16 x disparity; (min_disparity - 1) x 16 where invalid
  if (!params_.half_resolution) {
    matcher_->compute(Gray(left_rectified), Gray(right_rectified), fixed);
    cv::Mat disparity(fixed.size(), CV_32F);
    for (int r = 0; r < fixed.rows; ++r) {
      const auto* in = fixed.ptr<std::int16_t>(r);
      auto* out = disparity.ptr<float>(r);
      for (int c = 0; c < fixed.cols; ++c) out[c] = FixedToDisparity(in[c], invalid_below);
    }
    return disparity;
  }
  const int width = left_rectified.cols, height = left_rectified.rows;
  const cv::Size half((width + 1) / 2, (height + 1) / 2);
  cv::Mat left_half, right_half;
  cv::resize(Gray(left_rectified), left_half, half, 0, 0, cv::INTER_AREA);
  cv::resize(Gray(right_rectified), right_half, half, 0, 0, cv::INTER_AREA);
  matcher_->compute(left_half, right_half, fixed);
  // Half-resolution pixel j covers full pixels [j sx, (j + 1) sx): full pixel c's centre is at
  // u = (c + 0.5) / sx - 0.5 in half pixels, and a disparity of d half pixels is d sx full ones.
  const double sx = static_cast<double>(width) / half.width;
  const double sy = static_cast<double>(height) / half.height;
  const auto at = [&](int r, int c) {
    return FixedToDisparity(
        fixed.at<std::int16_t>(std::clamp(r, 0, half.height - 1), std::clamp(c, 0, half.width - 1)),
        invalid_below);
  };
  cv::Mat disparity(height, width, CV_32F);
  const auto upsample = [&](int row_begin, int row_end) {
    for (int r = row_begin; r < row_end; ++r) {
      const double v = (r + 0.5) / sy - 0.5;
      const int r0 = static_cast<int>(std::floor(v));
      const float fy = static_cast<float>(v - r0);
      const int nearest_r = static_cast<int>(std::lround(v));
      auto* out = disparity.ptr<float>(r);
      for (int c = 0; c < width; ++c) {
        const double u = (c + 0.5) / sx - 0.5;
        const int c0 = static_cast<int>(std::floor(u));
        const float fx = static_cast<float>(u - c0);
        const float a = at(r0, c0), b = at(r0, c0 + 1), d = at(r0 + 1, c0), e = at(r0 + 1, c0 + 1);
        float value;
        if (std::isfinite(a) && std::isfinite(b) && std::isfinite(d) && std::isfinite(e) &&
            std::max(std::max(a, b), std::max(d, e)) - std::min(std::min(a, b), std::min(d, e)) <=
                1.0f) {
          value = (a * (1 - fx) + b * fx) * (1 - fy) + (d * (1 - fx) + e * fx) * fy;
        } else {
          value = at(nearest_r, static_cast<int>(std::lround(u)));  // NaN stays NaN
        }
        out[c] = value * static_cast<float>(sx);
      }
    }
  };
  ForEachPart(RowParts(height), static_cast<std::size_t>(height),
              [&](int, std::size_t begin, std::size_t end) {
                upsample(static_cast<int>(begin), static_cast<int>(end));
              });
  return disparity;
}

StereoFrame StereoDepth::Compute(const cv::Mat& left, const cv::Mat& right) const {
  for (const auto& [image, name] : {std::pair{&left, "left"}, std::pair{&right, "right"}}) {
    if (image->empty()) throw InputError(std::string("stereo: the ") + name + " image is empty");
    if (image->depth() != CV_8U) {
      throw InputError(std::string("stereo: the ") + name + " image must have 8-bit channels");
    }
    if (image->cols != width_ || image->rows != height_) {
      throw InputError(std::string("stereo: the ") + name + " image is " +
                       std::to_string(image->cols) + "x" + std::to_string(image->rows) +
                       "; the calibration is for " + std::to_string(width_) + "x" +
                       std::to_string(height_));
    }
  }
  StereoFrame frame;
  cv::Mat right_rectified;
  if (rectified_) {
    frame.left_rectified = left;
    right_rectified = right;
  } else {
    cv::remap(left, frame.left_rectified, map_l1_, map_l2_, cv::INTER_LINEAR);
    cv::remap(right, right_rectified, map_r1_, map_r2_, cv::INTER_LINEAR);
  }
  // At full resolution the matcher's fixed-point disparities go to pixels in the cloud's own
  // pass (one pass over the image, on every core); at half resolution Disparity() brings them
  // back to the full grid first.
  cv::Mat fixed;
  if (params_.half_resolution) {
    frame.disparity = Disparity(frame.left_rectified, right_rectified);
  } else {
    matcher_->compute(Gray(frame.left_rectified), Gray(right_rectified), fixed);
    frame.disparity.create(height_, width_, CV_32F);
  }
  const int invalid_below = match_min_disparity_ * 16;
  // Z = f b / (d - (cx_l - cx_r)); with zero-disparity rectification the offset is 0. Each point
  // keeps the colour its pixel saw (RGB; grey images give grey).
  const double offset = cx_left_ - cx_right_, fb = f_ * baseline_m_, fy = rectified_left_.fy;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Eigen::Vector3f> points(static_cast<std::size_t>(width_) * height_);
  std::vector<std::array<std::uint8_t, 3>> colors(points.size());
  std::vector<std::size_t> valid_in_row(static_cast<std::size_t>(height_), 0);
  const cv::Mat& image = frame.left_rectified;
  const int channels = image.channels();
  // The ray through each column and row, (c - cx) / f and (r - cy) / fy: one division per point
  // (its depth) instead of three.
  std::vector<double> ray_x(static_cast<std::size_t>(width_));
  for (int c = 0; c < width_; ++c) ray_x[static_cast<std::size_t>(c)] = (c - cx_left_) / f_;
  const double min_depth = params_.min_depth_m, max_depth = params_.max_depth_m;
  auto convert = [&](int row_begin, int row_end) {
    for (int r = row_begin; r < row_end; ++r) {
      float* d = frame.disparity.ptr<float>(r);
      const std::int16_t* in = fixed.empty() ? nullptr : fixed.ptr<std::int16_t>(r);
      const std::uint8_t* pixel = image.ptr<std::uint8_t>(r);
      const std::size_t base = static_cast<std::size_t>(r) * static_cast<std::size_t>(width_);
      const double ray_y = (r - cy_) / fy;
      std::size_t valid = 0;
      for (int c = 0; c < width_; ++c) {
        const std::uint8_t* px = pixel + static_cast<std::ptrdiff_t>(c) * channels;
        colors[base + c] = channels >= 3 ? std::array<std::uint8_t, 3>{px[2], px[1], px[0]}
                                         : std::array<std::uint8_t, 3>{px[0], px[0], px[0]};
        Eigen::Vector3f& p = points[base + c];
        if (in != nullptr) d[c] = FixedToDisparity(in[c], invalid_below);
        const double disparity = static_cast<double>(d[c]) - offset;
        const double z = disparity > 0 ? fb / disparity : -1;
        if (!std::isfinite(d[c]) || !(z >= min_depth && z <= max_depth)) {
          p.setConstant(nan);
          d[c] = nan;
          continue;
        }
        p = Eigen::Vector3f(static_cast<float>(ray_x[static_cast<std::size_t>(c)] * z),
                            static_cast<float>(ray_y * z), static_cast<float>(z));
        ++valid;
      }
      valid_in_row[static_cast<std::size_t>(r)] = valid;
    }
  };
  // The machine's cores share the rows (common/parallel.h); each row counts its own points.
  ForEachPart(RowParts(height_), static_cast<std::size_t>(height_),
              [&](int, std::size_t begin, std::size_t end) {
                convert(static_cast<int>(begin), static_cast<int>(end));
              });
  for (const std::size_t n : valid_in_row) frame.valid += n;
  frame.cloud = PointCloud::Organized(static_cast<std::size_t>(width_),
                                      static_cast<std::size_t>(height_), std::move(points));
  frame.cloud.colors = std::move(colors);
  return frame;
}

}  // namespace keepout
