// The area tracker (keepout/tracking) on the virtual endoscope's view of moving tissue, against
// the simulation's ground truth: where each drawn vertex's tissue point really is in each frame.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "keepout/sim/site_map.h"
#include "keepout/sim/tissue_motion.h"
#include "keepout/sim/virtual_endoscope.h"
#include "keepout/tracking/area_tracker.h"

namespace keepout {
namespace {

// One whole breath (4 s at 0.25 Hz); under a sanitizer, where rendering is ten times slower, the
// inhale's first 1.5 s (the tool crosses from frame 30).
constexpr double kSeconds = KEEPOUT_SANITIZER_BUILD ? 1.5 : 4.0;

cv::Mat Grey(const EndoscopeImage& image) {
  cv::Mat grey;
  cv::cvtColor(image.colour, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

struct TrackingRun {
  double p95_px = 0, worst_px = 0;
  int frames = 0, tracked = 0;
};

// The arteries' outline grown by 8 px, as a surgeon would draw it; then `seconds` of the moving
// scene at 30 Hz, optionally with a tool shaft crossing the area (frames 30 to 50), tracked.
// Each vertex's truth: the tissue point under it in the first frame, moved by the anatomy and
// projected.
TrackingRun TrackBreathing(const TissueMotion& motion, double seconds, bool tool) {
  const NephrectomyScene scene = MakeNephrectomyScene();
  const StereoRig rig = DefaultEndoscopeRig();
  const MovingAnatomy anatomy(motion, scene);
  const EndoscopeImage first = RenderEndoscopePairAt(scene, anatomy, 0, rig).first;
  const std::vector<Eigen::Vector2d> vertices = ArteryOutline(first.object, 8, 2);
  std::vector<Eigen::Vector3d> tissue;  // the tissue point under each vertex (NaN: none)
  for (const Eigen::Vector2d& p : vertices) {
    tissue.push_back(first.cloud
                         .points[static_cast<std::size_t>(p.y()) * first.cloud.width +
                                 static_cast<std::size_t>(p.x())]
                         .cast<double>());
  }
  const Lasso drawn = Lasso::FromVertices(vertices);
  AreaTracker tracker(Grey(first), drawn);
  TrackingRun run;
  std::vector<double> errors;
  const int frames = static_cast<int>(seconds * 30);
  for (int k = 1; k <= frames; ++k) {
    const double t = k / 30.0;
    cv::Mat grey = Grey(RenderEndoscopePairAt(scene, anatomy, t, rig).first);
    if (tool && k >= 30 && k < 50) {
      // A dark, striped shaft coming in from the right, across the arteries.
      const int x = 640 - 12 * (k - 30);
      cv::line(grey, cv::Point(x, 120), cv::Point(x - 300, 420), cv::Scalar(35), 28);
      cv::line(grey, cv::Point(x, 120), cv::Point(x - 300, 420), cv::Scalar(200), 4);
    }
    const TrackStatus& s = tracker.Update(grey);
    ++run.frames;
    if (!s.tracked) continue;
    ++run.tracked;
    for (std::size_t i = 0; i < tissue.size(); ++i) {
      if (!tissue[i].allFinite()) continue;
      const Eigen::Vector3d x = anatomy.ToCamera(tissue[i], t);
      const Eigen::Vector2d truth(rig.left.fx * x.x() / x.z() + rig.left.cx,
                                  rig.left.fy * x.y() / x.z() + rig.left.cy);
      errors.push_back((tracker.lasso().vertices()[i] - truth).norm());
    }
  }
  if (!errors.empty()) {
    std::sort(errors.begin(), errors.end());
    run.p95_px = errors[errors.size() * 95 / 100];
    run.worst_px = errors.back();
  }
  return run;
}

// 5 mm of breathing (a 30-pixel excursion here) through one whole breath: every frame tracked,
// and the lasso within a pixel and a half of the tissue it was drawn on (p95). (The worst vertices
// are those the inhale carries out of the image, where no feature is left to follow.)
TEST(AreaTrackingTest, TheLassoFollowsBreathingTissue) {
  TissueMotion motion;
  motion.breathing_amplitude_m = 0.005;
  const TrackingRun run = TrackBreathing(motion, kSeconds, false);
  std::printf("breathing 5 mm: %d of %d frames tracked, p95 %.2f px, worst %.2f px\n", run.tracked,
              run.frames, run.p95_px, run.worst_px);
  EXPECT_EQ(run.tracked, run.frames);
  EXPECT_LT(run.p95_px, 1.5);  // 0.17 mm on the tissue, 80 mm away
}

// Breathing and a 2 mm bulge (non-rigid: the affine model is its first order), with a tool
// shaft crossing the area for two thirds of a second.
TEST(AreaTrackingTest, TheLassoFollowsABulgeAndIgnoresTheTool) {
  TissueMotion motion;
  motion.breathing_amplitude_m = 0.005;
  motion.bulge_m = 0.002;
  const TrackingRun run = TrackBreathing(motion, kSeconds, true);
  std::printf(
      "breathing 5 mm, bulge 2 mm, a tool across: %d of %d frames tracked, p95 %.2f px, "
      "worst %.2f px\n",
      run.tracked, run.frames, run.p95_px, run.worst_px);
  EXPECT_GE(run.tracked, run.frames - 5);  // a few frames may be lost while the tool passes
  EXPECT_LT(run.p95_px, 2.5);
}

}  // namespace
}  // namespace keepout
