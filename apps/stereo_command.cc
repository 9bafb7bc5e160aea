// `keepout stereo`: a stereo pair to an organised cloud in the left rectified camera's frame;
// `keepout convert-calib`: the Hamlyn datasets' plain-text calibration to keepout's stereo YAML.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "apps/commands.h"
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/image_file.h"
#include "keepout/camera/camera_yaml.h"
#include "keepout/camera/stereo_rig.h"
#include "keepout/cloud/cloud_io.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"
#include "keepout/stereo/stereo_depth.h"

namespace keepout::apps {
namespace {

cv::Mat ReadImage(const std::string& path) { return ReadImageFile(path, cv::IMREAD_COLOR); }

std::string Extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// PNG bytes of an image, so that it is written atomically like every other output.
std::string Png(const cv::Mat& image, const std::string& what) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) throw InputError("cannot encode " + what + " as PNG");
  return std::string(bytes.begin(), bytes.end());
}

// The left rectified image beside the depth, coloured near (red) to far (blue); black: no depth.
cv::Mat Picture(const StereoFrame& frame) {
  std::vector<float> z;
  for (const auto& p : frame.cloud.points) {
    if (p.allFinite()) z.push_back(p.z());
  }
  std::sort(z.begin(), z.end());
  // A robust range: from the 5th percentile to the median plus twice its distance from it (the
  // tissue), not out to stray far matches in dark corners.
  const float near = z.empty() ? 0 : z[z.size() / 20];
  const float far = z.empty() ? 1 : std::min(z[z.size() * 19 / 20], 3 * z[z.size() / 2] - 2 * near);
  cv::Mat depth8(frame.disparity.size(), CV_8UC1, cv::Scalar(0));
  cv::Mat mask(frame.disparity.size(), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < depth8.rows; ++r) {
    for (int c = 0; c < depth8.cols; ++c) {
      const float zz = frame.cloud.points[static_cast<std::size_t>(r) * depth8.cols + c].z();
      if (!std::isfinite(zz)) continue;
      const float t = std::clamp((far - zz) / std::max(far - near, 1e-6f), 0.0f, 1.0f);
      depth8.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(std::lround(255 * t));
      mask.at<std::uint8_t>(r, c) = 255;
    }
  }
  cv::Mat coloured, black(depth8.size(), CV_8UC3, cv::Scalar(0, 0, 0)), left;
  cv::applyColorMap(depth8, coloured, cv::COLORMAP_JET);
  coloured.copyTo(black, mask);
  if (frame.left_rectified.channels() == 1) {
    cv::cvtColor(frame.left_rectified, left, cv::COLOR_GRAY2BGR);
  } else {
    left = frame.left_rectified;
  }
  cv::Mat side;
  cv::hconcat(left, black, side);
  char label[96];
  std::snprintf(label, sizeof label, "depth %.0f-%.0f mm", 1e3 * near, 1e3 * far);
  cv::putText(side, label, {left.cols + 6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return side;
}

}  // namespace

StereoRig ReadCalibOption(const std::string& calib_path, bool rectified, bool* images_rectified) {
  // One stereo YAML, or two ROS camera_info files "left.yaml,right.yaml" (a rectified pair).
  const std::size_t comma = calib_path.find(',');
  if (comma != std::string::npos) {
    *images_rectified = true;
    return ReadRosStereoPair(calib_path.substr(0, comma), calib_path.substr(comma + 1));
  }
  StereoRig rig = ReadStereoRig(calib_path);
  *images_rectified = rectified;
  if (!rectified) return rig;
  if ((rig.R - Eigen::Matrix3d::Identity()).norm() > 1e-9) {
    throw InputError(calib_path + ": --rectified needs R = identity (and T = (-baseline, 0, 0))");
  }
  return StereoRig::Rectified(rig.left, rig.baseline_m());
}

int RunStereo(const StereoOptions& options) {
  const std::string ext = Extension(options.out_path);
  if (ext != ".ply" && ext != ".pcd") {
    throw InputError("--out " + options.out_path + ": expected .ply or .pcd");
  }
  for (const std::string* path : {&options.disparity_path, &options.picture_path}) {
    if (!path->empty() && Extension(*path) != ".png") {
      throw InputError(*path + ": expected a .png file");
    }
  }
  bool rectified = false;
  const StereoRig rig = ReadCalibOption(options.calib_path, options.rectified, &rectified);
  const SgbmParams& params = options.sgbm;
  const cv::Mat left = ReadImage(options.left_path), right = ReadImage(options.right_path);
  const StereoDepth depth(rig, params, rectified);
  const auto start = std::chrono::steady_clock::now();
  const StereoFrame frame = depth.Compute(left, right);
  const double stereo_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

  // Every output is composed first, then written atomically: an error leaves none behind.
  std::string disparity_png, picture_png, camera_yaml;
  if (!options.disparity_path.empty()) {
    cv::Mat kitti(frame.disparity.size(), CV_16UC1, cv::Scalar(0));
    for (int r = 0; r < kitti.rows; ++r) {
      for (int c = 0; c < kitti.cols; ++c) {
        const float d = frame.disparity.at<float>(r, c);
        if (std::isfinite(d) && d > 0) {
          kitti.at<std::uint16_t>(r, c) =
              static_cast<std::uint16_t>(std::min(65535L, std::lround(d * 256.0)));
        }
      }
    }
    disparity_png = Png(kitti, "the disparity");
  }
  if (!options.picture_path.empty()) picture_png = Png(Picture(frame), "the picture");
  if (!options.camera_out_path.empty()) {
    camera_yaml = FormatCameraYaml(depth.rectified_left(), CameraYamlFlavour::kRos);
  }
  // All or none: a --disparity that cannot be written leaves no cloud behind either.
  std::vector<std::pair<std::filesystem::path, std::string>> files;
  files.emplace_back(options.out_path, FormatPointCloud(options.out_path, frame.cloud));
  if (!disparity_png.empty()) files.emplace_back(options.disparity_path, std::move(disparity_png));
  if (!picture_png.empty()) files.emplace_back(options.picture_path, std::move(picture_png));
  if (!camera_yaml.empty()) files.emplace_back(options.camera_out_path, std::move(camera_yaml));
  WriteFilesAtomically(files);

  if (frame.valid == 0) {
    // Not an error (the files are written), but nothing to select from: say which setting to try.
    std::fprintf(stderr,
                 "keepout stereo: warning: no pixel has a depth within [%g, %g] m (--min-depth, "
                 "--max-depth) and a match (--min-disparity %d, --num-disparities %d): check the "
                 "rig's baseline and the depth range\n",
                 params.min_depth_m, params.max_depth_m, params.min_disparity,
                 params.num_disparities);
  }
  if (options.json) {
    std::printf("{\"width\": %zu, \"height\": %zu, \"valid\": %zu, \"stereo_ms\": %.3f}\n",
                frame.cloud.width, frame.cloud.height, frame.valid, stereo_ms);
  } else {
    std::printf(
        "%zux%zu cloud, %zu points with depth (%.1f %%), baseline %.2f mm, in %.1f ms -> %s\n",
        frame.cloud.width, frame.cloud.height, frame.valid,
        100.0 * static_cast<double>(frame.valid) / static_cast<double>(frame.cloud.size()),
        1e3 * depth.baseline_m(), stereo_ms, options.out_path.c_str());
  }
  return 0;
}

int RunConvertCalib(const ConvertCalibOptions& options) {
  const StereoRig rig = ReadHamlynCalibration(options.hamlyn_dir, options.width, options.height);
  WriteStereoRig(options.out_path, rig);
  std::printf("%dx%d stereo rig, baseline %.3f mm -> %s\n", options.width, options.height,
              1e3 * rig.baseline_m(), options.out_path.c_str());
  return 0;
}

}  // namespace keepout::apps
