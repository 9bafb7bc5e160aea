// The passivity observer/controller on a simulated 1-DOF master pushed into the wall: the
// dVRK's default 100 Hz tool poses, 5 ms late, a light master with little physical damping.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/haptics/haptic_controller.h"
#include "keepout/haptics/test/flat_volume.h"

namespace keepout {
namespace {

using testing::FlatVolume;
const double kSurfaceZ = static_cast<double>(0.08f);

struct Trace {
  std::vector<double> t, depth, force;  // per loop tick; depth > 0 is inside the tissue
  double Window(double from, double to, bool peak_to_peak, const std::vector<double>& of) const {
    double lo = INFINITY, hi = -INFINITY, sum = 0;
    int n = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (t[i] < from || t[i] >= to) continue;
      lo = std::min(lo, of[i]);
      hi = std::max(hi, of[i]);
      sum += of[i];
      ++n;
    }
    return peak_to_peak ? hi - lo : sum / n;
  }
};

// A 0.2 kg master with 0.02 N·s/m of physical damping, at rest 5 mm in front of the wall; from
// 0.3 s the hand pushes it into the tissue with a steady 1 N. The haptic loop ticks at 1 kHz and
// holds its force over each tick; the physics integrates at 100 kHz. Tool poses are the master's
// position 5 ms late, published at 100 Hz and stamped when measured. The master's own position
// reaches the loop every tick, as the dVRK's encoders do.
Trace PushIntoTheWall(bool passivity, bool master_port = true, double start_depth = -0.005,
                      double hand_N = 1.0) {
  const PointSetVolume volume = FlatVolume();
  HapticConfig config;
  config.passivity.enabled = passivity;
  HapticController controller(config);
  const double mass = 0.2, damping = 0.02, dt = 1e-5, delay = 0.005;
  const int substeps = 100, per_pose = 1000, delay_steps = 500;
  std::vector<double> history;  // the master's depth at each physics step
  double z = kSurfaceZ + start_depth, v = 0, force = 0;
  ToolSample tool;
  Trace trace;
  for (int step = 0; step < 300'000; ++step) {  // 3 s
    const double t = step * dt;
    history.push_back(z);
    if (step % per_pose == 0 && step >= delay_steps) {  // a pose, measured 5 ms ago, arrives
      tool.stamp_s = t - delay + 1.0;  // the loop's clock starts at 1 s: a zero stamp is "none"
      tool.p_CT.z = history[step - delay_steps];
    }
    if (step % substeps == 0) {
      tool.has_master = master_port;
      tool.p_CM.z = z;
      const HapticOutput out = controller.Step(t + 1.0, tool, &volume);
      force = out.f_C.z();
      trace.t.push_back(t);
      trace.depth.push_back(z - kSurfaceZ);
      trace.force.push_back(-force);
    }
    const double hand = t >= 0.3 ? hand_N : 0.0;
    v += (hand + force - damping * v) / mass * dt;
    z += v * dt;
  }
  return trace;
}

TEST(PassivityTest, ThePlainLawOscillatesAndBreaksThroughTheWall) {
  const Trace plain = PushIntoTheWall(false);
  std::printf("plain law: %.2f mm peak to peak in 0.4-1.0 s, deepest %.1f mm\n",
              plain.Window(0.4, 1.0, true, plain.depth) * 1e3,
              *std::max_element(plain.depth.begin(), plain.depth.end()) * 1e3);
  // The oscillation grows until the tool leaves the volume through its back (10 mm deep).
  EXPECT_GT(plain.Window(0.4, 1.0, true, plain.depth), 0.005);
  EXPECT_GT(*std::max_element(plain.depth.begin(), plain.depth.end()), 0.010);
}

TEST(PassivityTest, TheControllerStopsTheOscillationAndHoldsTheHand) {
  const Trace held = PushIntoTheWall(true);
  std::printf("passivity on: last second %.4f mm peak to peak, mean depth %.3f mm, force %.4f N\n",
              held.Window(2.0, 3.0, true, held.depth) * 1e3,
              held.Window(2.0, 3.0, false, held.depth) * 1e3,
              held.Window(2.0, 3.0, false, held.force));
  // No sustained oscillation: under 0.1 mm peak to peak over the last second, and the wall
  // holds the hand's 1 N (the spring alone would sit 1 mm deep).
  EXPECT_LT(held.Window(2.0, 3.0, true, held.depth), 1e-4);
  EXPECT_NEAR(held.Window(2.0, 3.0, false, held.force), 1.0, 0.02);
  EXPECT_LT(*std::max_element(held.depth.begin(), held.depth.end()), 0.008);
  const double mean_depth = held.Window(2.0, 3.0, false, held.depth);
  EXPECT_GT(mean_depth, 0.0005);
  EXPECT_LT(mean_depth, 0.002);
}

TEST(PassivityTest, AWallThatAppearsAroundTheToolStillPushesItOut) {
  // The lasso closes with the tool 3 mm inside and the hand relaxed: the ramp charges the spring,
  // and the controller lets it give that energy back.
  const Trace trace = PushIntoTheWall(true, true, 0.003, 0.0);
  EXPECT_LT(trace.Window(1.0, 3.0, false, trace.depth), 0.0);  // out of the wall
  EXPECT_LT(trace.Window(1.0, 3.0, false, trace.force), 1e-3);
}

TEST(PassivityTest, TheDelayedToolPoseAloneCannotSeeTheActiveWall) {
  // Fed only the late tool pose, the observer sees the delayed wall as a perfect spring: this is
  // why the controller takes the master's own position when the stream has it.
  const Trace blind = PushIntoTheWall(true, false);
  EXPECT_GT(*std::max_element(blind.depth.begin(), blind.depth.end()), 0.010);
}

}  // namespace
}  // namespace keepout
