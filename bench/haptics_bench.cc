// Haptic loop benchmark: the real loop thread against a synthetic moving tool and a 640x480
// volume, optionally with other processes loading every core; then draw-to-feel, the time from
// a closed lasso to its volume being live in the running loop, against the thesis's path (PNPOLY
// over every point, then a neighbour-search volume), in the same process on the same data.
//
//   build/bin/keepout bench haptics [--seconds N] [--load P] [--pose-rate HZ] [--repeats R]
//                                   [--arms 1|2]
//   build/bin/keepout bench haptics --follow 1 [--seconds N] [--load P] [--arms 1|2]
//
// --follow: the loop holds an area that follows breathing tissue (issue 20): the live console
// (LiveConsole, follow_tissue) gets the virtual endoscope's 30 Hz frames of the nephrectomy's
// kidney breathing 5 mm (left image and exact cloud, rendered beforehand, as a camera would
// deliver them), tracks the area, moves it by the tissue's rigid motion and rebuilds it on a
// builder thread, while the loop runs at 1 kHz against it with the tool pressed 1 mm into the
// breathing tissue. It prints the loop's timing and how long each frame took to be live.
//
// --arms 2: the loop holds two master-tool pairs (both of the dVRK's arms), each with its own
// tool, watchdog, jaws and force against the shared volume in the one tick. With --follow it
// runs one pair and then two on the same frames, and prints both loops' timing and the ratio.

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "bench/machine.h"
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>

#include "keepout/console/live_console.h"
#include "keepout/console/test/console_fixtures.h"
#include "keepout/constraint/keep_out_solid.h"
#include "keepout/constraint/placed_volume.h"
#include "keepout/constraint/point_set_volume.h"
#include "keepout/constraint/union_volume.h"
#include "keepout/fixtures/synthetic_scene.h"
#include "keepout/haptics/haptic_loop.h"
#include "keepout/proximity/closest_point.h"
#include "keepout/selection/pnpoly.h"
#include "keepout/selection/select_points.h"
#include "keepout/sim/nephrectomy_scene.h"
#include "keepout/sim/tissue_motion.h"
#include "keepout/sim/virtual_endoscope.h"

namespace keepout {
namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

struct Options {
  double seconds = 10;
  int load = 0;
  double pose_rate_hz = 1000;
  int repeats = 20;
  bool follow = false;
  int arms = 1;
};

[[noreturn]] void Usage(const char* problem) {
  std::fprintf(stderr,
               "keepout bench haptics: %s\n"
               "usage: keepout bench haptics [--seconds N] [--load P] [--pose-rate HZ] "
               "[--repeats R] [--follow 1] [--arms 1|2]\n",
               problem);
  std::exit(2);
}

Options Parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i + 1 >= argc) Usage(("missing value after " + arg).c_str());
    char* end = nullptr;
    const double value = std::strtod(argv[++i], &end);
    if (*end != '\0' || !std::isfinite(value) || value <= 0) {
      Usage((arg + " needs a positive number").c_str());
    }
    if (arg == "--seconds") {
      o.seconds = value;
    } else if (arg == "--load") {
      o.load = static_cast<int>(value);
    } else if (arg == "--pose-rate") {
      o.pose_rate_hz = value;
    } else if (arg == "--repeats") {
      o.repeats = static_cast<int>(value);
    } else if (arg == "--follow") {
      o.follow = true;
    } else if (arg == "--arms") {
      if (value != 1 && value != 2) Usage("--arms is 1 or 2 (the dVRK's two master-tool pairs)");
      o.arms = static_cast<int>(value);
    } else {
      Usage(("unknown option " + arg).c_str());
    }
  }
  return o;
}

// Other processes that keep every core busy, as a surgeon's workstation running the stereo
// pipeline and the display would. They die with this process.
std::vector<pid_t> StartLoad(int processes) {
  std::vector<pid_t> children;
  for (int i = 0; i < processes; ++i) {
    const pid_t pid = fork();
    if (pid == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      volatile double x = 1;
      while (true) x = std::sqrt(x + 1.0);
    }
    if (pid > 0) children.push_back(pid);
  }
  return children;
}

void StopLoad(const std::vector<pid_t>& children) {
  for (const pid_t pid : children) kill(pid, SIGKILL);
  for (const pid_t pid : children) waitpid(pid, nullptr, 0);
}

// What the loop's sink saw (the sink runs on the loop thread: atomics only).
struct SinkCounts final : ForceSink {
  std::atomic<std::uint64_t> ticks{0}, pushing{0}, faults{0};

  void OnForce(const ForceSample& sample) noexcept override {
    ticks.fetch_add(1, std::memory_order_relaxed);
    if (sample.f_C.x != 0 || sample.f_C.y != 0 || sample.f_C.z != 0) {
      pushing.fetch_add(1, std::memory_order_relaxed);
    }
    if (sample.faulted()) faults.fetch_add(1, std::memory_order_relaxed);
  }
};

// The tool: a Lissajous sweep over the image (about 50 mm/s at 90 mm), dipping 5 mm into the
// tissue and rising 5 mm out of it once a second, along the pixel's ray.
ToolSample ToolAt(const PointCloud& cloud, double t, double stamp) {
  const double u = 320 + 200 * std::sin(2 * std::numbers::pi * 0.11 * t);
  const double v = 240 + 150 * std::sin(2 * std::numbers::pi * 0.07 * t + 0.5);
  const auto col = static_cast<std::size_t>(u), row = static_cast<std::size_t>(v);
  ToolSample tool;
  tool.stamp_s = stamp;
  for (std::size_t k = 0; k < 9; ++k) {  // the nearest pixel with depth
    const std::size_t r = std::min(cloud.height - 1, row + k / 3),
                      c = std::min(cloud.width - 1, col + k % 3);
    const Eigen::Vector3f& p = cloud.points[r * cloud.width + c];
    if (!p.allFinite()) continue;
    const Eigen::Vector3d ray = p.cast<double>();
    const Eigen::Vector3d x =
        ray + 0.005 * std::sin(2 * std::numbers::pi * 1.0 * t) * ray.normalized();
    tool.p_CT.x = x.x();
    tool.p_CT.y = x.y();
    tool.p_CT.z = x.z();
    return tool;
  }
  tool.p_CT.x = tool.p_CT.y = 0;
  tool.p_CT.z = 0.09;
  return tool;
}

void PrintStats(const LoopStats& s, const SinkCounts& counts) {
  std::printf("  ticks %llu, overruns %llu, SCHED_FIFO %s\n",
              static_cast<unsigned long long>(s.ticks), static_cast<unsigned long long>(s.overruns),
              s.realtime_priority ? "yes" : "no");
  std::printf("  period (nominal %.0f us): p50 %.1f  p99 %.1f  p99.9 %.1f  max %.1f us\n",
              s.nominal_period_us, s.period_p50_us, s.period_p99_us, s.period_p999_us,
              s.period_max_us);
  std::printf("  period error: p99.9 %.0f us, max %.1f us\n", s.period_error_p999_us,
              s.period_error_max_us);
  std::printf("  tick work: p50 %.1f  p99 %.1f  p99.9 %.1f  max %.1f us\n", s.step_p50_us,
              s.step_p99_us, s.step_p999_us, s.step_max_us);
  const double ticks = static_cast<double>(std::max<std::uint64_t>(1, counts.ticks.load()));
  std::printf("  force on %.0f %% of ticks, fault on %.2f %%\n",
              100.0 * static_cast<double>(counts.pushing.load()) / ticks,
              100.0 * static_cast<double>(counts.faults.load()) / ticks);
}

// Blocks until the loop has ticked after `after` (the volume swapped in before it is then live).
void WaitForTick(const HapticLoop& loop, double after) {
  ForceSample sample;
  while (!(loop.LatestForce(&sample) && sample.time_s > after)) std::this_thread::yield();
}

// The live console's outputs in this process: the volume to the loop, each build on a builder
// thread that takes the latest job (as the node's build slot: a slow build skips frames).
class BenchOutputs final : public ConsoleOutputs {
 public:
  explicit BenchOutputs(HapticLoop* loop) : loop_(loop) {}
  ~BenchOutputs() override { Stop(); }
  void Attach(LiveConsole* console) {
    console_ = console;
    builder_ = std::thread([this] { Builder(); });
  }
  void Stop() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      running_ = false;
    }
    wake_.notify_all();
    if (builder_.joinable()) builder_.join();
  }
  // Waits until no job is pending or running.
  void Drain() {
    std::unique_lock<std::mutex> lock(mutex_);
    idle_.wait(lock, [this] { return !job_ && !busy_; });
  }
  void SetTool(const ToolSample& /*tool*/) noexcept override {}
  void SetVolume(std::shared_ptr<const SafetyVolume> volume) override {
    loop_->SetVolume(std::move(volume));
  }
  void StateChanged(ConsoleState /*state*/, const std::string& /*reason*/,
                    const std::shared_ptr<const SafetyArea>& /*area*/) override {}
  void Build(AreaJob job) override {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (job_ && job.refresh.size() > 0 && job_->refresh.empty()) return;  // a draw waits
      job_ = std::move(job);
    }
    wake_.notify_all();
  }
  void Warn(const std::string& /*what*/) override {}

 private:
  void Builder() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (true) {
      wake_.wait(lock, [this] { return job_ || !running_; });
      if (!running_) return;
      const AreaJob job = std::move(*job_);
      job_.reset();
      busy_ = true;
      lock.unlock();
      console_->RunJob(job);
      lock.lock();
      busy_ = false;
      idle_.notify_all();
    }
  }
  HapticLoop* loop_;
  LiveConsole* console_ = nullptr;
  std::mutex mutex_;
  std::condition_variable wake_, idle_;
  std::optional<AreaJob> job_;
  bool busy_ = false, running_ = true;
  std::thread builder_;
};

int RunFollow(const Options& options) {
  const NephrectomyScene scene = MakeNephrectomyScene();
  const StereoRig rig = DefaultEndoscopeRig();
  TissueMotion motion;
  motion.breathing_amplitude_m = 0.005;  // at 0.25 Hz: one breath is 4 s
  const MovingAnatomy anatomy(motion, scene);
  constexpr int kFrames = 120;  // 4 s at 30 Hz: one breath, played round
  std::vector<EndoscopeImage> frames;
  frames.reserve(kFrames);
  std::printf(
      "bench haptics --follow: rendering one breath of the virtual endoscope (%d frames "
      "of 640x480)...\n",
      kFrames);
  for (int k = 0; k < kFrames; ++k) {
    frames.push_back(RenderEndoscopePairAt(scene, anatomy, k / 30.0, rig).first);
    if ((k + 1) % 30 == 0) std::printf("  ... %d\n", k + 1);
    std::fflush(stdout);
  }

  // One run with `arms` master-tool pairs: its loop's timing, or none if the area was not armed.
  auto run = [&](std::size_t arms) -> std::optional<LoopStats> {
    SinkCounts counts;
    HapticLoop loop(HapticConfig{}, /*request_realtime=*/true, &counts, arms);
    BenchOutputs outputs(&loop);
    LiveConsoleConfig config;
    config.follow_tissue = true;
    if (arms == 2) config.more_arms.emplace_back();
    LiveConsole console(config, &outputs);
    outputs.Attach(&console);
    console.OnCamera(rig.left);
    const int w = rig.left.width, h = rig.left.height;
    // The surgeon draws the arteries' outline (grown by 8 px) with the master on frame 0.
    const double t = HapticLoop::Now();  // the console's clock is the loop's
    console.OnImage(t, frames[0].colour, t, /*left=*/true);
    console.OnCloud(t, frames[0].cloud);
    testing::TraceOutline(console, ArteryOutline(frames[0].object, 8, 2), t, w, h);
    outputs.Drain();
    const LiveConsole::Snapshot armed = console.Read();
    if (armed.state != ConsoleState::kArmed || armed.areas.size() != 1) {
      std::fprintf(stderr, "bench haptics --follow: the area was not armed: %s\n",
                   armed.reason.c_str());
      return std::nullopt;
    }
    // The tool: pressed 1 mm into the tissue at the middle of the area's points, carried by the
    // breath (the surgeon's hand following it), so that the loop works against the moving wall.
    const auto& points = armed.areas[0].area->points_C;
    // The second pair's tool at another of the area's points, a quarter along.
    const Eigen::Vector3d on_tissue[2] = {anatomy.ToRest(points[points.size() / 2], 0),
                                          anatomy.ToRest(points[points.size() / 4], 0)};
    const Eigen::Vector3d into[2] = {0.001 * on_tissue[0].normalized(),
                                     0.001 * on_tissue[1].normalized()};
    std::printf(
        "bench haptics --follow: area armed (%zu points); %.0f s of 30 Hz frames against "
        "the 1 kHz loop with %zu master-tool pair%s, %d loading processes\n",
        points.size(), options.seconds, arms, arms == 1 ? "" : "s", options.load);

    const std::vector<pid_t> load = StartLoad(options.load);
    loop.Start();
    std::atomic<bool> stop{false};
    const double start = HapticLoop::Now();
    std::thread feeder([&] {
      auto next = Clock::now();
      while (!stop.load()) {
        const double now = HapticLoop::Now();
        for (std::size_t arm = 0; arm < arms; ++arm) {
          ToolSample tool;
          tool.stamp_s = now;
          tool.arm = static_cast<std::uint8_t>(arm);
          tool.p_CT = Eigen::Vector3d(anatomy.ToCamera(on_tissue[arm], now - start) + into[arm]);
          loop.SetTool(tool);
        }
        next += std::chrono::microseconds(1000);
        std::this_thread::sleep_until(next);
      }
    });
    // The camera: a frame every 1/30 s (the driver's thread converts and hands it on).
    auto next = Clock::now();
    int k = 0;
    for (; HapticLoop::Now() - start < options.seconds; ++k) {
      const EndoscopeImage& frame = frames[static_cast<std::size_t>(k % kFrames)];
      const double now = HapticLoop::Now();
      console.OnImage(now, frame.colour, now, true);
      console.OnCloud(now, frame.cloud);
      next += std::chrono::microseconds(33333);
      std::this_thread::sleep_until(next);
    }
    stop.store(true);
    feeder.join();
    outputs.Drain();
    loop.Stop();
    StopLoad(load);
    outputs.Stop();

    std::printf("Loop timing, following the tissue (%d frames), %zu pair%s:\n", k, arms,
                arms == 1 ? "" : "s");
    const LoopStats stats = loop.Stats();
    PrintStats(stats, counts);
    const LiveConsole::FollowLatency l = console.FollowLatencyStats();
    std::printf(
        "Frame to live volume (the last %zu): p50 %.1f  p95 %.1f  max %.1f ms\n"
        "  rigid move: %zu frames, p95 %.1f ms; rebuild: %zu frames (the builder skips while "
        "busy), p50 %.1f  p95 %.1f ms\n",
        LiveConsole::kLatencyWindow, 1e3 * l.live.p50_s, 1e3 * l.live.p95_s, 1e3 * l.live.max_s,
        l.moved.count, 1e3 * l.moved.p95_s, l.rebuilt.count, 1e3 * l.rebuilt.p50_s,
        1e3 * l.rebuilt.p95_s);
    const LiveConsole::Snapshot last = console.Read();
    std::printf("  state: %s: %s\n", ConsoleStateName(last.state), last.reason.c_str());
    return stats;
  };
  const std::optional<LoopStats> one = run(1);
  if (!one) return 1;
  if (options.arms == 1) return 0;
  const std::optional<LoopStats> two = run(2);
  if (!two) return 1;
  std::printf(
      "Two pairs against one, same frames (one loop, the shared volume):\n"
      "  tick work p50 %.1f -> %.1f us, p99.9 %.1f -> %.1f us (ratio %.2fx)\n"
      "  period p99.9 %.1f -> %.1f us, max %.1f -> %.1f us, overruns %llu -> %llu\n",
      one->step_p50_us, two->step_p50_us, one->step_p999_us, two->step_p999_us,
      two->step_p999_us / std::max(1e-9, one->step_p999_us), one->period_p999_us,
      two->period_p999_us, one->period_max_us, two->period_max_us,
      static_cast<unsigned long long>(one->overruns),
      static_cast<unsigned long long>(two->overruns));
  return 0;
}

// What pixel step 2 costs in accuracy: how far the step 1 solid's surface points (its top
// vertices, the cloud's points) are from the step 2 solid, those at least 4 px inside the lasso's
// outline (the surface flattened between samples) and the others (the outline, followed to within
// 2 px instead of 1); and at points in and round the solid (its box 5 mm wider on each side, a
// fixed seed), how much the signed distance changes and how often inside or outside does.
void PrintPixelStepCost(const CameraModel& camera, const Lasso& lasso, const TriangleMesh& full,
                        const SafetyVolume& fine, const SafetyVolume& coarse) {
  // A pixel's distance to the lasso's outline (its edges in the image plane, z = 0).
  auto outline_px = [&](const Eigen::Vector2d& px) {
    double best = INFINITY;
    const std::vector<Eigen::Vector2d>& v = lasso.vertices();
    const Eigen::Vector3d p(px.x(), px.y(), 0);
    for (std::size_t i = 0; i < v.size(); ++i) {
      const Eigen::Vector3d a(v[i].x(), v[i].y(), 0);
      const Eigen::Vector2d& next = v[(i + 1) % v.size()];
      best = std::min(best, (ClosestPointOnSegment(p, a, {next.x(), next.y(), 0}) - p).norm());
    }
    return best;
  };
  std::vector<double> inner, edge;
  for (std::size_t v = 0; v < full.vertices.size() / 2; ++v) {  // the top half: the surface
    const Eigen::Vector3d p = full.vertices[v].cast<double>();
    const double d = std::abs(coarse.Query(p).d_m);
    (outline_px(camera.Project(p)) >= 4 ? inner : edge).push_back(d);
  }
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3f& v : full.vertices) box.extend(v.cast<double>());
  const Eigen::Vector3d lo = box.min() - Eigen::Vector3d::Constant(0.005),
                        size = box.sizes() + Eigen::Vector3d::Constant(0.01);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<double> change;
  std::size_t disagree = 0;
  for (int i = 0; i < 100000; ++i) {
    const Eigen::Vector3d x =
        lo + size.cwiseProduct(Eigen::Vector3d(unit(rng), unit(rng), unit(rng)));
    const double a = fine.Query(x).d_m, b = coarse.Query(x).d_m;
    change.push_back(std::abs(a - b));
    disagree += (a < 0) != (b < 0);
  }
  auto at = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v.empty() ? NAN
                     : v[std::min(v.size() - 1,
                                  static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  };
  std::printf(
      "  what pixel step 2 costs: the step 1 surface's points from the step 2 solid, p50 / p99 / "
      "max um: %zu >= 4 px inside the outline %.2f / %.1f / %.1f, %zu nearer it %.1f / %.0f / "
      "%.0f\n",
      inner.size(), 1e6 * at(inner, 0.5), 1e6 * at(inner, 0.99), 1e6 * at(inner, 1), edge.size(),
      1e6 * at(edge, 0.5), 1e6 * at(edge, 0.99), 1e6 * at(edge, 1));
  std::printf(
      "    signed distance at %zu points in and round the solid: changes by p50 %.1f / p99 %.0f / "
      "max %.0f um; inside or outside differs at %.2f %% of them\n",
      change.size(), 1e6 * at(change, 0.5), 1e6 * at(change, 0.99), 1e6 * at(change, 1),
      100.0 * static_cast<double>(disagree) / static_cast<double>(change.size()));
}

int Run(const Options& options) {
  if (options.follow) return RunFollow(options);
  const CameraModel camera = CameraModel::Pinhole(640, 480, 560, 560, 319.5, 239.5);
  const PointCloud cloud = RenderTissueSurface(camera);
  std::vector<std::uint32_t> all;
  for (std::uint32_t i = 0; i < cloud.size(); ++i) {
    if (cloud.points[i].allFinite()) all.push_back(i);
  }
  std::printf("bench haptics: building the 640x480 volume (%zu points)...\n", all.size());
  std::shared_ptr<const SafetyVolume> full = PointSetVolume::FromOrganisedSelection(cloud, all);

  SinkCounts counts;
  HapticLoop loop(HapticConfig{}, /*request_realtime=*/true, &counts,
                  static_cast<std::size_t>(options.arms));
  loop.SetVolume(full);
  const std::vector<pid_t> load = StartLoad(options.load);
  loop.Start();
  std::atomic<bool> stop{false};
  const double start = HapticLoop::Now();
  std::thread feeder([&] {
    const auto period = std::chrono::duration<double>(1.0 / options.pose_rate_hz);
    auto next = Clock::now();
    while (!stop.load()) {
      const double now = HapticLoop::Now();
      loop.SetTool(ToolAt(cloud, now - start, now));
      if (options.arms == 2) {  // the second pair's tool: the same sweep, 3.7 s behind
        ToolSample second = ToolAt(cloud, now - start + 3.7, now);
        second.arm = 1;
        loop.SetTool(second);
      }
      next += std::chrono::duration_cast<Clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
  });

  std::printf(
      "bench haptics: %.0f s at 1 kHz, %d master-tool pair%s, tool poses at %.0f Hz, %d loading "
      "processes\n",
      options.seconds, options.arms, options.arms == 1 ? "" : "s", options.pose_rate_hz,
      options.load);
  for (double waited = 0; waited < options.seconds;) {
    const double step = std::min(5.0, options.seconds - waited);
    std::this_thread::sleep_for(std::chrono::duration<double>(step));
    waited += step;
    if (waited < options.seconds) std::printf("  ... %.0f s\n", waited);
    std::fflush(stdout);
  }
  std::printf("Loop timing, %zu-point volume:\n", all.size());
  PrintStats(loop.Stats(), counts);

  // Draw-to-feel with the loop running: a lasso over 20 % of the image, the console's path
  // (select, the keep-out solid's mesh, its MeshVolume, live at the loop's next tick); beside it
  // the open patch of the earlier releases and the thesis's path.
  const Lasso lasso = Lasso::FromVertices(HandDrawnLoop(200, {320, 240}, 150, 130, 3));
  // The console's path at pixel step 1 (every pixel) and 2 (KeepOutSolidParams::pixel_step).
  struct SolidPath {
    int pixel_step = 1;
    std::vector<double> total, select, mesh, volume, live;
    std::size_t triangles = 0;
  };
  SolidPath paths[2];
  paths[1].pixel_step = 2;
  std::vector<double> patch_total, thesis, thesis_select, thesis_volume;
  std::size_t selected = 0;
  for (int r = 0; r < options.repeats; ++r) {
    for (SolidPath& path : paths) {
      const auto t0 = Clock::now();
      const SelectionResult selection = SelectPoints(cloud, camera, lasso);
      const auto t1 = Clock::now();
      const TriangleMesh mesh =
          KeepOutSolidMesh(cloud, camera, selection.indices, {.pixel_step = path.pixel_step});
      const auto t2 = Clock::now();
      std::shared_ptr<const SafetyVolume> volume = MakeKeepOutSolid(mesh);
      const auto t3 = Clock::now();
      loop.SetVolume(volume);
      WaitForTick(loop, HapticLoop::Now());
      const auto t4 = Clock::now();
      selected = selection.indices.size();
      path.triangles = mesh.triangles.size();
      path.total.push_back(Ms(t0, t4));
      path.select.push_back(Ms(t0, t1));
      path.mesh.push_back(Ms(t1, t2));
      path.volume.push_back(Ms(t2, t3));
      path.live.push_back(Ms(t3, t4));
    }
  }
  // Each path in a block of its own, as a console builds only one kind: interleaved, one path's
  // frees leave glibc's heap in a state that taxes the next one's allocations (with the open
  // patch's builds between them, the solid's mesh stage took 17-25 ms instead of 8; interleaved
  // with the heap told never to map or trim, 7.6-7.9 ms).
  for (int r = 0; r < options.repeats; ++r) {
    const auto t0 = Clock::now();
    const SelectionResult selection = SelectPoints(cloud, camera, lasso);
    std::shared_ptr<const SafetyVolume> volume =
        PointSetVolume::FromOrganisedSelection(cloud, selection.indices);
    loop.SetVolume(volume);
    WaitForTick(loop, HapticLoop::Now());
    patch_total.push_back(Ms(t0, Clock::now()));
  }
  // The baseline is slow: fewer runs.
  const int thesis_runs = std::min(options.repeats, std::max(3, options.repeats / 4));
  for (int r = 0; r < thesis_runs; ++r) {
    const auto t0 = Clock::now();
    const std::vector<std::uint32_t> indices = SelectPointsPnpoly(cloud, camera, lasso, false);
    const auto t1 = Clock::now();
    std::shared_ptr<const SafetyVolume> volume =
        std::make_shared<const PointSetVolume>(ExtractPoints(cloud, indices).points);
    const auto t2 = Clock::now();
    loop.SetVolume(volume);
    WaitForTick(loop, HapticLoop::Now());
    const auto t3 = Clock::now();
    thesis.push_back(Ms(t0, t3));
    thesis_select.push_back(Ms(t0, t1));
    thesis_volume.push_back(Ms(t1, t2));
  }
  stop.store(true);
  feeder.join();
  loop.Stop();
  StopLoad(load);

  auto p95 = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, (v.size() * 95 + 99) / 100 - 1)];
  };
  std::printf(
      "Draw-to-feel, lasso over %.1f %% of 640x480 (%zu points), %zu runs (thesis path %zu):\n",
      100.0 * static_cast<double>(selected) / static_cast<double>(cloud.size()), selected,
      paths[0].total.size(), thesis.size());
  for (const SolidPath& path : paths) {
    std::printf(
        "  keepout, keep-out solid, pixel step %d (%zu triangles): median %.1f ms, p95 %.1f ms "
        "(select %.2f, mesh %.1f, volume %.1f, live in the loop %.2f; medians)\n",
        path.pixel_step, path.triangles, Median(path.total), p95(path.total), Median(path.select),
        Median(path.mesh), Median(path.volume), Median(path.live));
  }
  std::printf(
      "  keepout, open patch (PointSetVolume, earlier releases): median %.1f ms, p95 %.1f ms\n",
      Median(patch_total), p95(patch_total));
  std::printf(
      "  thesis path (PNPOLY + neighbour-search volume): %.1f ms (select %.1f, volume %.1f)\n",
      Median(thesis), Median(thesis_select), Median(thesis_volume));
  std::printf("  ratio, thesis path / keep-out solid: %.1fx at pixel step 1, %.1fx at 2\n",
              Median(thesis) / std::max(1e-9, Median(paths[0].total)),
              Median(thesis) / std::max(1e-9, Median(paths[1].total)));

  // The tick's cost on the keep-out solid against today's open patch, on the same lasso and the
  // same tool path (the sweep dips 5 mm in and out once a second), in simulated time, one thread.
  const SelectionResult selection = SelectPoints(cloud, camera, lasso);
  std::vector<double> build_solid;
  TriangleMesh solid_mesh;
  for (int r = 0; r < std::max(3, options.repeats / 3); ++r) {
    const auto t0 = Clock::now();
    solid_mesh = KeepOutSolidMesh(cloud, camera, selection.indices);
    build_solid.push_back(Ms(t0, Clock::now()));
  }
  const auto t0 = Clock::now();
  const std::unique_ptr<MeshVolume> solid = MakeKeepOutSolid(solid_mesh);
  const double index_ms = Ms(t0, Clock::now());
  const std::unique_ptr<PointSetVolume> patch =
      PointSetVolume::FromOrganisedSelection(cloud, selection.indices);
  // Each sweep runs three times with a fresh controller; the work of a tick is the same each time,
  // so the least of the three times of each tick is that work without the machine's own
  // interruptions (a VM's preemptions), and the single run shows what the loop really sees.
  constexpr int kPasses = 3;
  struct Times {
    std::vector<double> one, least;  // sorted, us
    double mean_us = 0;
    double pushing = 0;
  };
  auto tick_times = [&](const SafetyVolume& volume, double jaw_m) {
    const int ticks = static_cast<int>(options.seconds * 1000);
    Times times;
    times.least.assign(static_cast<std::size_t>(ticks), INFINITY);
    int pushed = 0;
    for (int pass = 0; pass < kPasses; ++pass) {
      HapticConfig config;
      config.tool.jaw_length_m = jaw_m;
      HapticController controller(config);
      std::vector<double> us(static_cast<std::size_t>(ticks));
      for (int k = 1; k <= ticks; ++k) {
        const double t = k * 1e-3;
        const ToolSample tool = ToolAt(cloud, t, t);
        const auto a = Clock::now();
        const HapticOutput out = controller.Step(t, tool, &volume);
        us[static_cast<std::size_t>(k - 1)] =
            std::chrono::duration<double, std::micro>(Clock::now() - a).count();
        if (pass == 0) pushed += out.f_C.norm() > 0;
      }
      for (std::size_t k = 0; k < us.size(); ++k) times.least[k] = std::min(times.least[k], us[k]);
      if (pass == 0) times.one = us;
    }
    for (const double u : times.least) times.mean_us += u / static_cast<double>(ticks);
    times.pushing = 100.0 * pushed / ticks;
    std::sort(times.one.begin(), times.one.end());
    std::sort(times.least.begin(), times.least.end());
    return times;
  };
  auto at = [](const std::vector<double>& v, double q) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  };
  const Times on_patch = tick_times(*patch, 0.0);
  const Times on_solid_point = tick_times(*solid, 0.0);
  const Times on_solid_jaws = tick_times(*solid, 0.010);
  const std::unique_ptr<MeshVolume> stepped_solid =
      MakeKeepOutSolid(KeepOutSolidMesh(cloud, camera, selection.indices, {.pixel_step = 2}));
  PrintPixelStepCost(camera, lasso, solid_mesh, *solid, *stepped_solid);
  const Times on_stepped_jaws = tick_times(*stepped_solid, 0.010);
  // Several areas: the same solid and a copy 10 mm beyond either side of it, as one union.
  const std::shared_ptr<const SafetyVolume> shared_solid = MakeKeepOutSolid(solid_mesh);
  const double gap = shared_solid->Bounds().sizes().x() + 0.01;
  auto beside = [&](double dx) {
    return std::make_shared<const PlacedVolume>(shared_solid,
                                                Eigen::Isometry3d(Eigen::Translation3d(dx, 0, 0)));
  };
  const UnionVolume three_areas({shared_solid, beside(-gap), beside(gap)});
  const Times on_three_jaws = tick_times(three_areas, 0.010);
  // The worst case: copies 30 mm to either side overlap the first, and the tool is in all three
  // at once (each part it is near is searched without its own hint).
  const UnionVolume overlapping({shared_solid, beside(-0.03), beside(0.03)});
  const Times on_overlap_jaws = tick_times(overlapping, 0.010);
  std::printf(
      "Keep-out solid (%zu triangles; built in %.1f ms median, index %.1f ms), one tick "
      "of the controller over %.0f s of the sweep, %d passes:\n",
      solid_mesh.triangles.size(), Median(build_solid), index_ms, options.seconds, kPasses);
  auto row = [&](const char* what, const Times& t) {
    std::printf("  %-40s one pass: p50 %6.2f  p99 %6.2f  p99.9 %6.2f  max %7.2f us\n", what,
                at(t.one, 0.5), at(t.one, 0.99), at(t.one, 0.999), t.one.back());
    std::printf(
        "  %-40s least of %d: p50 %6.2f  p99 %6.2f  p99.9 %6.2f  max %7.2f  mean %6.2f us"
        "  (force on %.0f %%)\n",
        "", kPasses, at(t.least, 0.5), at(t.least, 0.99), at(t.least, 0.999), t.least.back(),
        t.mean_us, t.pushing);
  };
  row("open patch, tip point (before)", on_patch);
  row("keep-out solid, tip point", on_solid_point);
  row("keep-out solid, 10 mm jaws (11 proxies)", on_solid_jaws);
  row("the same at pixel step 2, 10 mm jaws", on_stepped_jaws);
  std::printf("  (three areas: the solid, %.0f mm wide, and a copy 10 mm beyond either side)\n",
              1e3 * (gap - 0.01));
  row("three areas (a union), 10 mm jaws", on_three_jaws);
  row("three overlapping areas, 10 mm jaws", on_overlap_jaws);
  std::printf("  ratio p99.9 (least of %d), jaws on the solid / tip on the patch: %.2fx\n", kPasses,
              at(on_solid_jaws.least, 0.999) / std::max(1e-9, at(on_patch.least, 0.999)));
  std::printf("  ratio p99.9 (least of %d), jaws among three areas / on one: %.2fx\n", kPasses,
              at(on_three_jaws.least, 0.999) / std::max(1e-9, at(on_solid_jaws.least, 0.999)));
  std::printf("  ratio p99.9 (least of %d), jaws among three overlapping areas / on one: %.2fx\n",
              kPasses,
              at(on_overlap_jaws.least, 0.999) / std::max(1e-9, at(on_solid_jaws.least, 0.999)));
  return 0;
}

}  // namespace
}  // namespace keepout

int main(int argc, char** argv) {
  keepout::bench::PrintMachine();
  return keepout::Run(keepout::Parse(argc, argv));
}
