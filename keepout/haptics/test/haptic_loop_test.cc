#include "keepout/haptics/haptic_loop.h"

#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

namespace keepout {
namespace {

using namespace std::chrono_literals;

const double kSurfaceZ = static_cast<double>(0.08f);

std::shared_ptr<const PointSetVolume> FlatVolume(float z = 0.08f) {
  std::vector<Eigen::Vector3f> points;
  for (int r = -20; r <= 20; ++r) {
    for (int c = -20; c <= 20; ++c)
      points.emplace_back(0.0005f * static_cast<float>(c), 0.0005f * static_cast<float>(r), z);
  }
  return std::make_shared<const PointSetVolume>(points);
}

// Feeds the tool at 100 Hz, `depth_m` into the tissue, until told to stop.
class ToolFeeder {
 public:
  ToolFeeder(HapticLoop* loop, double depth_m)
      : thread_([this, loop, depth_m] {
          while (!stop_.load()) {
            ToolSample tool;
            tool.stamp_s = HapticLoop::Now();
            tool.z = kSurfaceZ + depth_m;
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

// These tests check behaviour on a real thread; they assert no timing (the machine may be
// loaded, or a sanitizer build may be slow), only what the force is after generous waits.
TEST(HapticLoopTest, PushesOutOfTheVolumeAndStopsAtZero) {
  HapticLoop loop(HapticConfig{}, /*request_realtime=*/false);
  loop.SetVolume(FlatVolume());
  loop.Start();
  ToolFeeder feeder(&loop, 0.002);  // 2 mm deep: 2 N
  std::this_thread::sleep_for(600ms);
  ForceSample sample;
  ASSERT_TRUE(loop.LatestForce(&sample));
  EXPECT_FALSE(sample.fault);
  EXPECT_NEAR(sample.fz, -2.0, 0.05);
  loop.Stop();
  ASSERT_TRUE(loop.LatestForce(&sample));
  EXPECT_EQ(sample.fz, 0.0);  // the last word to the master is zero force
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
  loop.SetVolume(FlatVolume());
  loop.Start();
  ToolFeeder feeder(&loop, 0.002);
  std::this_thread::sleep_for(500ms);
  feeder.Stop();  // the pose stream dies, the tool still inside
  std::this_thread::sleep_for(300ms);
  ForceSample sample;
  ASSERT_TRUE(loop.LatestForce(&sample));
  EXPECT_TRUE(sample.fault);
  EXPECT_EQ(sample.fz, 0.0);
}

TEST(HapticLoopTest, VolumeSwapsUnderARunningLoop) {
  HapticLoop loop(HapticConfig{}, false);
  loop.Start();
  ToolFeeder feeder(&loop, 0.0);
  std::thread swapper([&] {
    for (int i = 0; i < 60; ++i) {
      loop.SetVolume(i % 7 == 3 ? nullptr
                                : FlatVolume(0.08f - 0.0001f * static_cast<float>(i % 5)));
      std::this_thread::sleep_for(2ms);
    }
    loop.SetVolume(
        FlatVolume(static_cast<float>(kSurfaceZ - 0.003)));  // the tool 3 mm deep in this one
  });
  swapper.join();
  std::this_thread::sleep_for(600ms);  // re-arm and ramp in on the last volume
  ForceSample sample;
  ASSERT_TRUE(loop.LatestForce(&sample));
  EXPECT_NEAR(sample.fz, -3.0, 0.1);
  loop.Stop();
}

}  // namespace
}  // namespace keepout
