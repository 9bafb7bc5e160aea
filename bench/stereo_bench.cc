// Stereo benchmark: time per frame of keepout's depth pipeline (rectify, SGBM 3-way, cloud) on
// the same pair, at 640x480 and 720x576 with 64 and 128 disparities, against two OpenCV peers:
// - the pipeline a user would write with OpenCV alone, with keepout's settings (the same
//   rectification maps, StereoSGBM MODE_SGBM_3WAY with the same P1, P2, uniqueness, speckle,
//   disp12MaxDiff and preFilterCap, reprojectImageTo3D): the fair comparison (issue 18);
// - OpenCV SGBM with its defaults (MODE_SGBM, on the unrectified pair), for the record.
// Medians of repeated frames; OpenCV's threads are the same for all.
//
//   build/bin/keepout bench stereo [--frames N]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "bench/machine.h"
#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "keepout/fixtures/synthetic_stereo.h"
#include "keepout/stereo/stereo_depth.h"

namespace keepout {
namespace {

using Clock = std::chrono::steady_clock;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename F>
double TimeMs(int frames, F&& f) {
  std::vector<double> ms;
  f();  // warm-up
  for (int i = 0; i < frames; ++i) {
    const auto start = Clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  return Median(ms);
}

}  // namespace
}  // namespace keepout

int main(int argc, char** argv) {
  using namespace keepout;
  int frames = 15;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--frames") == 0) frames = std::max(1, std::atoi(argv[i + 1]));
  }
  bench::PrintMachine();
  std::printf("Stereo, median ms per frame over %d frames, %d threads for OpenCV\n", frames,
              cv::getNumThreads());
  std::printf("%-10s %5s %14s %26s %7s %20s %7s\n", "size", "disp", "keepout",
              "OpenCV, same settings", "ratio", "OpenCV SGBM default", "ratio");
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{720, 576}}) {
    StereoRig rig;
    rig.left = CameraModel::Pinhole(w, h, 0.875 * w, 0.875 * w, w / 2.0 - 0.5, h / 2.0 - 0.5);
    rig.left.distortion_model = DistortionModel::kPlumbBob;
    rig.left.distortion = {-0.08, 0.01, 0, 0, 0};
    rig.right = rig.left;
    rig.T = {-0.005, 0, 0};
    StereoScene scene;
    scene.base_depth_m = 0.07;
    std::fprintf(stderr, "bench stereo: rendering %dx%d...\n", w, h);
    const std::pair<cv::Mat, cv::Mat> pair = RenderStereoPair(rig, scene);
    const cv::Mat& left = pair.first;
    const cv::Mat& right = pair.second;
    for (int disparities : {64, 128}) {
      SgbmParams params;
      params.num_disparities = disparities;
      const StereoDepth depth(rig, params);
      const double ours = TimeMs(frames, [&] { depth.Compute(left, right); });
      // The same pipeline in OpenCV alone, with keepout's settings (SgbmParams' defaults): the
      // same rectification and fixed-point maps, grey images, SGBM 3-way, and the cloud.
      cv::Mat K1, K2, R, T, R1, R2, P1, P2, Q, map_l1, map_l2, map_r1, map_r2;
      cv::eigen2cv(rig.left.K(), K1);
      cv::eigen2cv(rig.right.K(), K2);
      cv::eigen2cv(rig.R, R);
      cv::eigen2cv(rig.T, T);
      const cv::Mat D1 = cv::Mat(rig.left.distortion).reshape(1, 1).clone();
      const cv::Mat D2 = cv::Mat(rig.right.distortion).reshape(1, 1).clone();
      const cv::Size size(w, h);
      cv::stereoRectify(K1, D1, K2, D2, size, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY,
                        0.0, size);
      cv::initUndistortRectifyMap(K1, D1, R1, P1, size, CV_16SC2, map_l1, map_l2);
      cv::initUndistortRectifyMap(K2, D2, R2, P2, size, CV_16SC2, map_r1, map_r2);
      const int b = params.block_size;
      const cv::Ptr<cv::StereoSGBM> same = cv::StereoSGBM::create(
          params.min_disparity, disparities, b, 8 * b * b, 32 * b * b, params.disp12_max_diff,
          params.pre_filter_cap, params.uniqueness_percent, params.speckle_window,
          params.speckle_range, cv::StereoSGBM::MODE_SGBM_3WAY);
      cv::Mat left_rect, right_rect, left_grey, right_grey, fixed, disparity, xyz;
      const double peer = TimeMs(frames, [&] {
        cv::remap(left, left_rect, map_l1, map_l2, cv::INTER_LINEAR);
        cv::remap(right, right_rect, map_r1, map_r2, cv::INTER_LINEAR);
        if (left_rect.channels() == 3) {
          cv::cvtColor(left_rect, left_grey, cv::COLOR_BGR2GRAY);
          cv::cvtColor(right_rect, right_grey, cv::COLOR_BGR2GRAY);
        } else {
          left_grey = left_rect;
          right_grey = right_rect;
        }
        same->compute(left_grey, right_grey, fixed);
        fixed.convertTo(disparity, CV_32F, 1.0 / 16);
        cv::reprojectImageTo3D(disparity, xyz, Q, true);
      });
      const cv::Ptr<cv::StereoSGBM> plain = cv::StereoSGBM::create(0, disparities, 5);
      cv::Mat out;
      const double baseline = TimeMs(frames, [&] { plain->compute(left, right, out); });
      std::printf("%4dx%-5d %5d %11.1f ms %23.1f ms %6.2fx %17.1f ms %6.2fx\n", w, h, disparities,
                  ours, peer, peer / ours, baseline, baseline / ours);
      // Half-resolution matching (SgbmParams::half_resolution), the same full-size cloud out,
      // against the same full-resolution peer.
      params.half_resolution = true;
      const StereoDepth half(rig, params);
      const double halved = TimeMs(frames, [&] { half.Compute(left, right); });
      std::printf("%4dx%-5d %5d %11.1f ms %23s %6.2fx   (keepout --half-resolution)\n", w, h,
                  disparities, halved, "", peer / halved);
    }
  }
  return 0;
}
