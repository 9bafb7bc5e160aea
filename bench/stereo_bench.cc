// Stereo benchmark: time per frame of keepout's depth pipeline (rectify, SGBM 3-way, cloud)
// against plain OpenCV SGBM (MODE_SGBM, its default mode) on the same rectified pair, at 640x480
// and 720x576 with 64 and 128 disparities. Medians of repeated frames.
//
//   build/bin/keepout bench stereo [--frames N]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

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
  std::printf("Stereo, median ms per frame over %d frames, %d threads for OpenCV\n", frames,
              cv::getNumThreads());
  std::printf("%-10s %6s %26s %22s %8s\n", "size", "disp", "keepout (rectify+3way+cloud)",
              "OpenCV SGBM (default)", "ratio");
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
      const cv::Ptr<cv::StereoSGBM> plain = cv::StereoSGBM::create(0, disparities, 5);
      cv::Mat out;
      const double baseline = TimeMs(frames, [&] { plain->compute(left, right, out); });
      std::printf("%4dx%-5d %6d %23.1f ms %19.1f ms %7.1fx\n", w, h, disparities, ours, baseline,
                  baseline / ours);
    }
  }
  return 0;
}
