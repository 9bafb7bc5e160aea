#include "keepout/sim/scripted_master.h"

#include <gtest/gtest.h>

#include "keepout/fixtures/synthetic_scene.h"

namespace keepout {
namespace {

// The scripted master drives the real pointer: the lasso must follow the intended outline to
// within the tremor, even though the hand was repositioned with the clutch halfway.
TEST(ScriptedMasterTest, DrawsTheOutlineThroughThePointer) {
  PointerConfig config;
  config.image_width = 640;
  config.image_height = 480;
  const std::vector<Eigen::Vector2d> outline = HandDrawnLoop(48, {320, 240}, 80, 150, 4);
  MasterScript script;
  ScriptSummary summary;
  const auto samples = TraceOutlineWithMaster(outline, config, script, &summary);
  EXPECT_EQ(summary.clutch_repositions, 1);
  EXPECT_EQ(summary.samples, samples.size());

  LassoPointer pointer(config);
  std::optional<Lasso> lasso;
  int strokes = 0;
  std::size_t clutched = 0;
  Eigen::Vector2d frozen(0, 0);
  for (const MasterSample& s : samples) {
    const Eigen::Vector2d before = pointer.pixel();
    const PointerUpdate u = pointer.Update(s);
    ASSERT_NE(u.event, PointerEvent::kSampleIgnored) << u.reason;
    if (s.clutch) {  // the pointer stays where the clutch caught it
      if (clutched++ == 0) frozen = before;
      EXPECT_EQ(u.pixel, frozen);
    }
    if (u.event == PointerEvent::kStrokeStarted) ++strokes;
    if (u.event == PointerEvent::kLassoClosed) lasso = u.lasso;
    ASSERT_NE(u.event, PointerEvent::kLassoRejected) << u.reason;
  }
  EXPECT_GT(clutched, 10u);
  EXPECT_EQ(strokes, 1);
  ASSERT_TRUE(lasso.has_value());

  // The pointer integrates hand motion, so the tremor (amplitude A) at the stroke's start is
  // baked into every later position, and the clutch bakes in another offset when it releases:
  // each axis can be off by up to 4 A times its gain.
  const double gain_x = (config.image_width - 1) / 0.32, gain_y = (config.image_height - 1) / 0.19;
  const double tremor_px = 4 * script.tremor_amplitude_m * std::hypot(gain_x, gain_y);
  for (const Eigen::Vector2d& v : lasso->vertices()) {
    double nearest = 1e9;
    for (std::size_t i = 0; i < outline.size(); ++i) {
      const Eigen::Vector2d& a = outline[i];
      const Eigen::Vector2d& b = outline[(i + 1) % outline.size()];
      const double t = std::clamp((v - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      nearest = std::min(nearest, (a + t * (b - a) - v).norm());
    }
    EXPECT_LT(nearest, tremor_px + 1e-6) << v.transpose();
  }
  EXPECT_NEAR(Lasso::FanArea(lasso->vertices()), Lasso::FanArea(outline),
              0.02 * Lasso::FanArea(outline));
}

}  // namespace
}  // namespace keepout
