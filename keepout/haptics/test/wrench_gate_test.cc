#include "keepout/haptics/wrench_gate.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/test_utilities/allocation_guard.h"
#include "keepout/haptics/haptic_controller.h"
#include "keepout/haptics/test/flat_volume.h"

namespace keepout {
namespace {

using testing::FlatVolume;

// The dVRK's MTM as sawIntuitiveResearchKit describes it: it applies the last body/servo_cf it
// received, with no timeout, and each servo_cf puts it in effort mode (cancelling a move).
struct ModelMaster {
  Eigen::Vector3d applied{0, 0, 0};
  int servo_cf = 0;
  void Receive(WrenchGate::Send send, const ForceSample& sample) {
    if (send == WrenchGate::Send::kNothing) return;
    ++servo_cf;
    applied = send == WrenchGate::Send::kForce ? sample.f_C.eigen() : Eigen::Vector3d::Zero();
  }
};

ForceSample Sample(const HapticOutput& out, double t) {
  return {t, out.f_C, out.d_m, out.scale, out.fault, out.engaged};
}

const double kSurfaceZ = static_cast<double>(0.08f);

// A whole session through the real controller at 1 kHz: 10 s idle with a good pose stream and no
// volume, the area armed far from the tissue, a push 2 mm in and out, the pose stream cut and
// back, the area cleared, 10 s idle again. At every tick the force the model master applies is
// the loop's force (the truth the gate must not distort), and it receives no message while
// nothing can be felt.
TEST(WrenchGate, TheMasterAppliesTheLoopsForceEveryTickAndHearsNothingWhileIdle) {
  HapticController controller{HapticConfig{}};
  const PointSetVolume volume = FlatVolume();
  WrenchGate gate;
  ModelMaster master;
  struct Phase {
    double until_s;
    bool volume;
    double depth_m;  // of the tip past the surface (negative: in front)
    bool poses;
  };
  const std::vector<Phase> script = {
      {10.0, false, -0.01, true},  // idle: the pointer, the camera, nothing armed
      {11.0, true, -0.01, true},   // armed, 10 mm in front
      {11.5, true, 0.002, true},   // pushed 2 mm in
      {12.0, true, -0.01, true},   // out again
      {12.2, true, -0.01, false},  // the pose stream stops: stale
      {13.0, true, 0.002, true},   // back: re-arm, the force returns through the ramp
      {23.0, false, 0.002, true},  // cleared: idle again
  };
  int idle_messages = 0, ticks_with_force = 0;
  std::size_t phase = 0;
  ToolSample tool;  // the stream's latest pose
  for (int tick = 1; tick <= 23000; ++tick) {
    const double t = tick * 1e-3;
    while (t > script[phase].until_s) ++phase;
    const Phase& p = script[phase];
    if (p.poses) {
      tool.stamp_s = t;
      tool.p_CT.z = kSurfaceZ + p.depth_m;
    }
    const HapticOutput out = controller.Step(t, tool, p.volume ? &volume : nullptr);
    const ForceSample sample = Sample(out, t);
    const int before = master.servo_cf;
    master.Receive(gate.Decide(sample), sample);
    ASSERT_TRUE(master.applied.isApprox(out.f_C.eval()) ||
                (master.applied.isZero(0) && out.f_C.isZero(0)))
        << "t = " << t << ": the master holds " << master.applied.transpose() << " N, the loop "
        << out.f_C.transpose() << " N";
    ticks_with_force += out.f_C.norm() > 0;
    if (tick <= 10000 || tick > 13000) idle_messages += master.servo_cf - before;
  }
  EXPECT_GT(ticks_with_force, 400);  // the push and the return were felt
  // 10 s idle before the area, 10 s after it is cleared: one zero wrench (the clear's), no more.
  EXPECT_EQ(idle_messages, 1);
  // Armed 11 s..12.2 s plus the stale fault's end (25 ms), then re-armed: two stretches.
  EXPECT_EQ(gate.stretches(), 2u);
  EXPECT_FALSE(gate.streaming());
}

TEST(WrenchGate, AMasterThatCannotTakeTheForceGetsOneZeroThenNothing) {
  WrenchGate gate;
  ForceSample pushing;
  pushing.f_C = Vec3(0, 0, -2);
  pushing.engaged = true;
  pushing.fault = PoseFault::kOk;
  EXPECT_EQ(gate.Decide(pushing, true), WrenchGate::Send::kForce);
  EXPECT_EQ(gate.Decide(pushing, false), WrenchGate::Send::kZero);  // e.g. teleop stopped following
  EXPECT_EQ(gate.Decide(pushing, false), WrenchGate::Send::kNothing);
  EXPECT_EQ(gate.Decide(pushing, true), WrenchGate::Send::kForce);
  // A non-zero force is sent even if the loop calls itself disengaged (it must be renewed or
  // zeroed, never left standing).
  ForceSample fading = pushing;
  fading.engaged = false;
  EXPECT_EQ(gate.Decide(fading, true), WrenchGate::Send::kForce);
  EXPECT_EQ(gate.Decide(ForceSample{}, true), WrenchGate::Send::kZero);
  EXPECT_EQ(gate.Decide(ForceSample{}, true), WrenchGate::Send::kNothing);
}

TEST(WrenchGate, DecidesWithoutAllocating) {
  WrenchGate gate;
  ForceSample s;
  int sent = 0;
  const testing::AllocationGuard guard;
  for (int i = 0; i < 1000; ++i) {
    s.engaged = (i / 100) % 2 == 0;
    sent += gate.Decide(s, i % 7 != 0) != WrenchGate::Send::kNothing;
  }
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_GT(sent, 0);
}

}  // namespace
}  // namespace keepout
