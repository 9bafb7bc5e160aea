#include "keepout/haptics/haptic_loop.h"

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/haptics/test/flat_volume.h"

namespace keepout {
namespace {

using testing::SharedFlatVolume;

using namespace std::chrono_literals;

const double kSurfaceZ = static_cast<double>(0.08f);

// Feeds the tool at 100 Hz, `depth_m` into the tissue, until told to stop.
class ToolFeeder {
 public:
  ToolFeeder(HapticLoop* loop, double depth_m, std::uint8_t arm = 0)
      : thread_([this, loop, depth_m, arm] {
          while (!stop_.load()) {
            ToolSample tool;
            tool.stamp_s = HapticLoop::Now();
            tool.p_CT.z = kSurfaceZ + depth_m;
            tool.arm = arm;
            loop->SetTool(tool);
            std::this_thread::sleep_for(10ms);
          }
        }) {}
  ~ToolFeeder() { Stop(); }
  void Stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The loop's latest output once `done` holds for it (polled), or the last one seen after
// `timeout`. On a loaded machine the 100 Hz feeder can miss the watchdog's 25 ms now and then, and
// the loop then rightly faults and ramps back in: the tests wait for the state they check rather
// than assume when it comes.
template <typename Done>
ForceSample ForceWhen(const HapticLoop& loop, Done done, std::chrono::seconds timeout = 20s,
                      std::size_t arm = 0) {
  ForceSample sample;
  for (const auto until = std::chrono::steady_clock::now() + timeout;
       std::chrono::steady_clock::now() < until;) {
    if (loop.LatestForce(&sample, arm) && done(sample)) break;
    std::this_thread::sleep_for(5ms);
  }
  return sample;
}
bool Settled(const ForceSample& s) { return !s.faulted() && s.scale >= 1.0; }

// These tests check behaviour on a real thread; they assert no timing (the machine may be
// loaded, or a sanitizer build may be slow), only what the force is once the loop has settled.
TEST(HapticLoopTest, PushesOutOfTheVolumeAndStopsAtZero) {
  HapticLoop loop(HapticConfig{}, /*request_realtime=*/false);
  loop.SetVolume(SharedFlatVolume());
  loop.Start();
  ToolFeeder feeder(&loop, 0.002);     // 2 mm deep: 2 N
  std::this_thread::sleep_for(300ms);  // past the ramp-in
  const ForceSample sample = ForceWhen(loop, Settled);
  EXPECT_FALSE(sample.faulted());
  EXPECT_NEAR(sample.f_C.z, -2.0, 0.05);
  ForceSample last;
  loop.Stop();
  ASSERT_TRUE(loop.LatestForce(&last));
  EXPECT_EQ(last.f_C.z, 0.0);  // the last word to the master is zero force
  const LoopStats stats = loop.Stats();
  EXPECT_GT(stats.ticks, 10u);
  EXPECT_LE(stats.period_p50_us, stats.period_p99_us);
  EXPECT_LE(stats.period_p99_us, stats.period_p999_us);
  EXPECT_LE(stats.period_p999_us, stats.period_max_us + 1);
  EXPECT_EQ(stats.nominal_period_us, 1000.0);
  EXPECT_LE(stats.step_p50_us, stats.step_p999_us);
  EXPECT_LE(stats.step_p999_us, stats.step_max_us + 1);
  EXPECT_GT(stats.step_max_us, 0.0);
  // The error's max covers the longest period's excess, and its p99.9 never exceeds its max.
  EXPECT_GE(stats.period_error_max_us + 1e-9, stats.period_max_us - stats.nominal_period_us);
  EXPECT_LE(stats.period_error_p999_us, stats.period_error_max_us + 1);
}

TEST(HapticLoopTest, AStaleStreamBringsTheForceToZero) {
  HapticLoop loop(HapticConfig{}, false);
  loop.SetVolume(SharedFlatVolume());
  loop.Start();
  ToolFeeder feeder(&loop, 0.002);
  std::this_thread::sleep_for(300ms);
  EXPECT_NEAR(ForceWhen(loop, Settled).f_C.z, -2.0, 0.05);
  feeder.Stop();  // the pose stream dies, the tool still inside
  // The watchdog's 25 ms are checked in simulated time (haptic_controller_test); here the real
  // loop must come to zero force and stay there.
  ForceSample sample = ForceWhen(loop, [](const ForceSample& s) { return s.faulted(); });
  EXPECT_TRUE(sample.faulted());
  EXPECT_EQ(sample.f_C.z, 0.0);
  std::this_thread::sleep_for(300ms);
  ASSERT_TRUE(loop.LatestForce(&sample));
  EXPECT_TRUE(sample.faulted());
  EXPECT_EQ(sample.f_C.z, 0.0);
}

// Two master-tool pairs in one loop against one volume (issue 20, point 4): each pair's force is
// its own tool's (eq. 3.2 on its own depth), and a pair whose pose stream dies goes to zero
// while the other keeps its force.
TEST(HapticLoopTest, TwoPairsEachHaveTheirOwnForceAndFault) {
  EXPECT_THROW(HapticLoop(HapticConfig{}, false, nullptr, 0), InputError);
  EXPECT_THROW(HapticLoop(HapticConfig{}, false, nullptr, 3), InputError);
  HapticLoop loop(HapticConfig{}, false, nullptr, 2);
  EXPECT_EQ(loop.arms(), 2u);
  loop.SetVolume(SharedFlatVolume());
  loop.Start();
  ToolFeeder first(&loop, 0.002, 0);   // 2 mm deep: 2 N
  ToolFeeder second(&loop, 0.001, 1);  // 1 mm deep: 1 N
  std::this_thread::sleep_for(300ms);
  const ForceSample a = ForceWhen(loop, Settled, 20s, 0);
  const ForceSample b = ForceWhen(loop, Settled, 20s, 1);
  EXPECT_EQ(a.arm, 0);
  EXPECT_EQ(b.arm, 1);
  EXPECT_NEAR(a.f_C.z, -2.0, 0.05);
  EXPECT_NEAR(b.f_C.z, -1.0, 0.05);
  ForceSample none;
  EXPECT_FALSE(loop.LatestForce(&none, 2));  // no third pair
  second.Stop();                             // the second tool's stream dies
  const ForceSample dead = ForceWhen(
      loop, [](const ForceSample& s) { return s.faulted(); }, 20s, 1);
  EXPECT_EQ(dead.fault, PoseFault::kStale);
  EXPECT_EQ(dead.f_C.z, 0.0);
  // The first pair's force goes on (its own watchdog may trip on a loaded machine: wait for it
  // to be settled again rather than assume it never did).
  EXPECT_NEAR(ForceWhen(loop, Settled, 20s, 0).f_C.z, -2.0, 0.05);
  first.Stop();
  loop.Stop();
  for (std::size_t arm = 0; arm < 2; ++arm) {
    ForceSample last;
    ASSERT_TRUE(loop.LatestForce(&last, arm));
    EXPECT_EQ(last.fault, PoseFault::kStopped);  // both masters' last word is zero force
    EXPECT_EQ(last.f_C.z, 0.0);
  }
}

TEST(HapticLoopTest, VolumeSwapsUnderARunningLoop) {
  HapticLoop loop(HapticConfig{}, false);
  loop.Start();
  ToolFeeder feeder(&loop, 0.0);
  std::thread swapper([&] {
    for (int i = 0; i < 60; ++i) {
      loop.SetVolume(i % 7 == 3 ? nullptr
                                : SharedFlatVolume(0.08f - 0.0001f * static_cast<float>(i % 5)));
      std::this_thread::sleep_for(2ms);
    }
    loop.SetVolume(
        SharedFlatVolume(static_cast<float>(kSurfaceZ - 0.003)));  // the tool 3 mm deep in this one
  });
  swapper.join();
  std::this_thread::sleep_for(300ms);  // the ramp-in on the last volume
  EXPECT_NEAR(ForceWhen(loop, Settled).f_C.z, -3.0, 0.1);
  loop.Stop();
}

// Each tick's time, on the loop thread; read after Stop (the join orders it).
class TickRecorder final : public ForceSink {
 public:
  void OnForce(const ForceSample& sample) noexcept override {
    if (n_ < times_.size()) times_[n_++] = sample.time_s;
  }
  std::vector<double> Intervals() const {
    std::vector<double> out;
    for (std::size_t i = 1; i < n_; ++i) out.push_back(times_[i] - times_[i - 1]);
    return out;
  }

 private:
  std::array<double, 1 << 16> times_{};
  std::size_t n_ = 0;
};

// issue 18, point 5: with tick_on_pose, an arriving pose is answered by a tick of its own instead
// of waiting for the clock. The clock here ticks at 10 Hz, so a pose answered without it shows as
// an interval shorter than the clock's 100 ms; the clock alone gives one only right after a tick
// that woke late (its sleeps are absolute), which is rare. Each pose is set once the previous
// one has been answered, so the loop never has two pending. No duration is asserted, only which
// tick answered which pose, how many came before the clock's, and the floor the loop keeps
// between any two ticks (half a period), which a flood of poses must not break.
TEST(HapticLoopTest, APoseWakesATickOfItsOwnAndTheClockKeepsItsFloor) {
  HapticConfig config;
  config.rate_hz = 10;
  config.tick_on_pose = true;
  config.watchdog.max_age_s = 5.0;  // a pose waits up to the floor (50 ms) for its tick
  TickRecorder recorder;
  HapticLoop loop(config, false, &recorder);
  loop.SetVolume(SharedFlatVolume());
  loop.Start();
  constexpr int kPoses = 30;
  int answered = 0;
  for (int k = 0; k < kPoses; ++k) {
    ToolSample tool;
    tool.stamp_s = HapticLoop::Now();
    const double depth = 0.001 + 1e-5 * k;
    tool.p_CT.z = kSurfaceZ + depth;
    loop.SetTool(tool);
    const ForceSample sample =
        ForceWhen(loop, [&](const ForceSample& s) { return s.time_s >= tool.stamp_s; });
    ASSERT_GE(sample.time_s, tool.stamp_s) << "pose " << k << " never answered";
    // The tick that answered it read this pose (the depth is its own).
    if (!sample.faulted()) {
      EXPECT_NEAR(sample.d_m, -depth, 1e-5) << "pose " << k;
      ++answered;
    }
  }
  EXPECT_GE(answered, kPoses - 3);  // the first poses re-arm the watchdog
  const LoopStats woken = loop.Stats();
  // A flood: poses as fast as a thread can set them, for a while.
  std::atomic<bool> stop{false};
  std::thread flood([&] {
    ToolSample tool;
    tool.p_CT.z = kSurfaceZ + 0.001;
    while (!stop.load()) {
      tool.stamp_s = HapticLoop::Now();
      loop.SetTool(tool);
    }
  });
  const std::uint64_t before = loop.Stats().ticks;
  while (loop.Stats().ticks < before + 10) std::this_thread::sleep_for(10ms);
  stop.store(true);
  flood.join();
  loop.Stop();

  const std::vector<double> intervals = recorder.Intervals();
  ASSERT_GT(intervals.size(), static_cast<std::size_t>(kPoses));
  const double period = 1.0 / config.rate_hz;
  std::size_t sooner = 0;
  // The last interval ends with Stop's zero-force sample, which is not a tick.
  for (std::size_t i = 0; i + 1 < intervals.size(); ++i) {
    EXPECT_GE(intervals[i], period / 2 - 1e-6) << i;  // the floor holds, the flood included
    sooner += intervals[i] < period - 1e-6;
  }
  std::printf("%zu of %zu ticks came sooner than the clock's; %llu woken by a pose\n", sooner,
              intervals.size(), static_cast<unsigned long long>(loop.Stats().pose_ticks));
  // One pose tick per pose at the least (a pose that met the clock's tick first needs none).
  EXPECT_GE(woken.pose_ticks, static_cast<std::uint64_t>(kPoses / 2));
  EXPECT_GE(sooner, static_cast<std::size_t>(kPoses / 2));
}

// Without tick_on_pose the same poses are answered by the clock's ticks alone.
TEST(HapticLoopTest, WithoutTickOnPoseOnlyTheClockTicks) {
  HapticConfig config;
  config.rate_hz = 10;
  config.watchdog.max_age_s = 5.0;
  TickRecorder recorder;
  HapticLoop loop(config, false, &recorder);
  loop.SetVolume(SharedFlatVolume());
  loop.Start();
  for (int k = 0; k < 5; ++k) {
    ToolSample tool;
    tool.stamp_s = HapticLoop::Now();
    tool.p_CT.z = kSurfaceZ + 0.001;
    loop.SetTool(tool);
    EXPECT_GE(
        ForceWhen(loop, [&](const ForceSample& s) { return s.time_s >= tool.stamp_s; }).time_s,
        tool.stamp_s);
  }
  loop.Stop();
  EXPECT_EQ(loop.Stats().pose_ticks, 0u);  // every pose waited for the clock
  EXPECT_GE(recorder.Intervals().size(), 5u);
}

}  // namespace
}  // namespace keepout
