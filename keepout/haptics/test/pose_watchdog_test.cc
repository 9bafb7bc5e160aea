#include "keepout/haptics/pose_watchdog.h"

#include <cmath>

#include <gtest/gtest.h>

#include "keepout/common/test_utilities/allocation_guard.h"

namespace keepout {
namespace {

// A 1 kHz loop reading a 100 Hz pose stream: the latest stamp at tick time t.
double Stamp100Hz(double t) { return std::floor(t * 100 + 1e-9) / 100; }

TEST(PoseWatchdogTest, HealthyStreamArmsAfterThreeFreshPoses) {
  PoseWatchdog watchdog;
  int rearms = 0;
  for (int tick = 1; tick <= 1000; ++tick) {
    const double t = tick * 1e-3;
    const auto out = watchdog.Tick(t, Stamp100Hz(t), true);
    rearms += out.rearmed;
    if (t < 0.0295) {  // poses at 0.01 and 0.02 are only two
      EXPECT_EQ(out.scale, 0.0) << t;
    }
    if (t > 0.0305) {
      EXPECT_EQ(out.scale, 1.0) << t;
      EXPECT_TRUE(watchdog.armed());
    }
  }
  EXPECT_EQ(rearms, 1);
}

TEST(PoseWatchdogTest, StaleStreamFadesToZeroWithinTenMilliseconds) {
  PoseWatchdog watchdog;
  double fault_at = -1;
  for (int tick = 1; tick <= 2000; ++tick) {
    const double t = tick * 1e-3;
    const double stamp = Stamp100Hz(std::min(t, 1.0));  // the stream stops at 1.0 s
    const auto out = watchdog.Tick(t, stamp, true);
    if (t > 0.0305 && t < 1.0245) {
      EXPECT_EQ(out.scale, 1.0) << t;
    }
    if (!watchdog.armed() && fault_at < 0 && t > 0.5) fault_at = t;  // after it had armed
    if (fault_at > 0) {
      EXPECT_LE(out.scale, std::max(0.0, 1.0 - (t - fault_at + 1e-3) / 0.010) + 1e-9) << t;
      if (t >= fault_at + 0.010 - 1e-9) {
        EXPECT_EQ(out.scale, 0.0) << t;
      }
    }
  }
  EXPECT_NEAR(fault_at, 1.026, 1.5e-3);  // first tick with age > 25 ms
  EXPECT_FALSE(watchdog.armed());
}

TEST(PoseWatchdogTest, NonFinitePoseFaultsAndThreeFreshPosesRearm) {
  PoseWatchdog watchdog;
  double t = 0;
  auto run_until = [&](double end, bool finite_at_nan_tick, double nan_at) {
    PoseWatchdog::Output out;
    bool rearmed = false;  // on any tick of this stretch
    for (; t < end - 1e-9;) {
      t += 1e-3;
      const bool finite = !(std::abs(t - nan_at) < 5e-4) || finite_at_nan_tick;
      out = watchdog.Tick(t, Stamp100Hz(t), finite);
      rearmed = rearmed || out.rearmed;
    }
    out.rearmed = rearmed;
    return out;
  };
  EXPECT_EQ(run_until(0.5, true, -1).scale, 1.0);
  run_until(0.505, false, 0.505);  // one NaN pose
  EXPECT_FALSE(watchdog.armed());
  EXPECT_EQ(run_until(0.515, true, -1).scale, 0.0);  // faded, 1 fresh pose (0.51) since
  EXPECT_FALSE(watchdog.armed());
  EXPECT_TRUE(!watchdog.armed() && run_until(0.525, true, -1).scale == 0.0);  // 2 fresh (0.52)
  const auto out = run_until(0.531, true, -1);  // 3rd fresh pose at 0.53
  EXPECT_EQ(out.scale, 1.0);
  EXPECT_TRUE(out.rearmed);
  EXPECT_TRUE(watchdog.armed());
}

TEST(PoseWatchdogTest, ZeroAndBackwardStampsFault) {
  PoseWatchdog watchdog;
  for (int tick = 1; tick <= 100; ++tick) watchdog.Tick(tick * 1e-3, Stamp100Hz(tick * 1e-3), true);
  EXPECT_TRUE(watchdog.armed());
  watchdog.Tick(0.101, 0.0, true);
  EXPECT_FALSE(watchdog.armed());

  PoseWatchdog other;
  for (int tick = 1; tick <= 100; ++tick) other.Tick(tick * 1e-3, Stamp100Hz(tick * 1e-3), true);
  other.Tick(0.101, 0.05, true);  // an older pose than the last one
  EXPECT_FALSE(other.armed());
  EXPECT_EQ(other.Tick(0.102, NAN, true).scale < 1.0, true);
}

// The verdict is one value that says which fault it is, by the rules of the class comment.
TEST(PoseWatchdogTest, TheVerdictNamesTheFault) {
  PoseWatchdog watchdog;  // max age 25 ms, 3 fresh samples to re-arm
  EXPECT_EQ(watchdog.Tick(0.001, 0.0, true).fault, PoseFault::kNoPose);
  EXPECT_EQ(watchdog.Tick(0.010, 0.010, true).fault, PoseFault::kRearming);  // 1 fresh
  EXPECT_EQ(watchdog.Tick(0.011, 0.010, true).fault, PoseFault::kRearming);  // not fresh
  EXPECT_EQ(watchdog.Tick(0.020, 0.020, true).fault, PoseFault::kRearming);  // 2
  const PoseWatchdog::Output armed = watchdog.Tick(0.030, 0.030, true);      // 3: armed
  EXPECT_EQ(armed.fault, PoseFault::kOk);
  EXPECT_TRUE(armed.rearmed);
  EXPECT_EQ(watchdog.Tick(0.031, 0.030, false).fault, PoseFault::kNonFinite);
  EXPECT_EQ(watchdog.Tick(0.032, 0.020, true).fault, PoseFault::kBadStamp);  // went backwards
  EXPECT_EQ(watchdog.Tick(0.033, NAN, true).fault, PoseFault::kBadStamp);
  EXPECT_EQ(watchdog.Tick(0.060, 0.050, true).fault, PoseFault::kRearming);  // fresh again
  EXPECT_EQ(watchdog.Tick(0.070, 0.050, true).fault, PoseFault::kRearming);  // 20 ms old
  EXPECT_EQ(watchdog.Tick(0.076, 0.050, true).fault, PoseFault::kStale);     // 26 ms old
  for (PoseFault f :
       {PoseFault::kOk, PoseFault::kNoPose, PoseFault::kNonFinite, PoseFault::kBadStamp,
        PoseFault::kStale, PoseFault::kRearming, PoseFault::kStopped, PoseFault::kCameraStale})
    EXPECT_STRNE(PoseFaultName(f), "unknown");
}

TEST(PoseWatchdogTest, TickAllocatesNothing) {
  PoseWatchdog watchdog;
  const testing::AllocationGuard guard;
  double sum = 0;
  for (int tick = 1; tick <= 10000; ++tick)
    sum += watchdog.Tick(tick * 1e-3, Stamp100Hz(tick * 1e-3), tick % 777 != 0).scale;
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_GT(sum, 0);
}

}  // namespace
}  // namespace keepout
