// The live console following breathing tissue (issue 20, point 2): an area drawn with the master
// on the virtual endoscope's view is tracked in each new frame, rebuilt from that frame's cloud
// and handed to the loop; measured against the simulation's ground truth (where the drawn tissue
// really is), with the frozen area as the ablation, and a lost area held, then faded out.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/console/live_console.h"
#include "keepout/console/test/console_fixtures.h"
#include "keepout/haptics/haptic_controller.h"
#include "keepout/sim/tissue_motion.h"
#include "keepout/sim/virtual_endoscope.h"

namespace keepout {
namespace {

// Builds inline, in the order the console asked (as the node's builder thread would, when it
// keeps up).
struct InlineOutputs final : ConsoleOutputs {
  LiveConsole* console = nullptr;
  std::vector<AreaJob> jobs;
  std::vector<std::shared_ptr<const SafetyVolume>> volumes;
  std::vector<std::string> reasons;
  void SetTool(const ToolSample& /*tool*/) noexcept override {}
  void SetVolume(std::shared_ptr<const SafetyVolume> volume) override {
    volumes.push_back(std::move(volume));
  }
  void StateChanged(ConsoleState /*state*/, const std::string& reason,
                    const std::shared_ptr<const SafetyArea>& /*area*/) override {
    reasons.push_back(reason);
  }
  void Build(AreaJob job) override { jobs.push_back(std::move(job)); }
  void Warn(const std::string& /*what*/) override {}
  void RunJobs() {
    while (!jobs.empty()) {
      const AreaJob job = jobs.front();
      jobs.erase(jobs.begin());
      console->RunJob(job);
    }
  }
  // A builder that is busy between its runs: it takes the latest refresh and drops the older
  // ones, as the node's build slot does (a slow build skips frames, never queues them).
  void RunLatest() {
    if (jobs.empty()) return;
    const AreaJob job = jobs.back();
    jobs.clear();
    console->RunJob(job);
  }
};

enum class Mode {
  kFrozen,   // not followed: the area stays where it was drawn
  kRebuild,  // followed by rebuilds only (follow_rigid off)
  kRigid,    // moved by the rigid motion each frame, and rebuilt (the default)
};

double P95(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() * 95 / 100];
}

struct FollowRun {
  double p95_m = NAN;  // the drawn tissue's distance to the live volume's surface
  int frames = 0, refreshed = 0;
  std::vector<std::string> reasons;
  std::vector<std::shared_ptr<const SafetyVolume>> volumes;
  std::vector<std::string> warnings;  // the overlay's, after each frame
  LiveConsole::FollowLatency latency;
  double velocity_error_p95 = NAN;  // the volume's ṗ_d against the tissue's velocity, m/s
  double speed_p95 = NAN;           // the tissue's speed: the error of ṗ_d = 0
  double force_error_p95 = NAN;     // the loop's force against the law on the true tissue, N
};

// Draws the arteries' outline (grown by 8 px) with the master on the frame at tissue time 0, then
// feeds `seconds` of 30 Hz frames of the breathing scene (left image and its exact cloud) from
// tissue time 0; frames from `blind_from_s` on are black (the view lost). After each frame, the
// tissue the area was drawn on (its selected points, moved to where the tissue is) is measured
// against the volume the loop holds.
// The builder runs every `build_every` frames (1: after each frame, as a builder that keeps up).
// `loop`: between the frames, the haptic loop (HapticController, 1 kHz in simulated time) holds
// the latest volume against a tool tip riding the tissue 1 mm inside it, at the area's middle; its
// force is measured against the law on the tissue where it truly is (FollowRun::force_error_p95).
FollowRun RunFollowing(Mode mode, double seconds, double blind_from_s = 1e9, int build_every = 1,
                       bool loop = false, double swap_full_jump_N = 1.0) {
  const NephrectomyScene scene = MakeNephrectomyScene();
  const StereoRig rig = DefaultEndoscopeRig();
  TissueMotion motion;
  motion.breathing_amplitude_m = 0.005;
  const MovingAnatomy anatomy(motion, scene);
  const int w = rig.left.width, h = rig.left.height;

  LiveConsoleConfig config;
  config.follow_tissue = mode != Mode::kFrozen;
  config.follow_rigid = mode == Mode::kRigid;
  InlineOutputs out;
  LiveConsole console(config, &out);
  out.console = &console;
  console.OnCamera(rig.left);

  const double t0 = 10.0;  // the console's clock when the first frame arrives
  const EndoscopeImage first = RenderEndoscopePairAt(scene, anatomy, 0, rig).first;
  console.OnImage(t0, first.colour, t0, /*left=*/true);
  console.OnCloud(t0, first.cloud);

  // Pointer mode, the gripper closed along the outline (2 px steps, 1 ms apart), opened.
  const std::vector<Eigen::Vector2d> outline = ArteryOutline(first.object, 8, 2);
  const double t = testing::TraceOutline(console, outline, t0, w, h);
  out.RunJobs();
  FollowRun run;
  const LiveConsole::Snapshot armed = console.Read();
  EXPECT_EQ(armed.state, ConsoleState::kArmed) << armed.reason;
  if (armed.areas.size() != 1) return run;
  // The tissue under the area when it was drawn, in the tissue's rest frame.
  std::vector<Eigen::Vector3d> tissue;
  for (const Eigen::Vector3d& p : armed.areas[0].area->points_C)
    tissue.push_back(anatomy.ToRest(p, 0));

  std::vector<double> errors, velocity_errors, speeds, force_errors;
  // The loop's tool: a point of the drawn tissue, 1 mm into it along the line of sight.
  const std::shared_ptr<const SafetyVolume> drawn = armed.areas[0].area->volume;
  const Eigen::Vector3d tip_rest =
      tissue[tissue.size() / 2] + 0.001 * tissue[tissue.size() / 2].normalized();
  HapticConfig haptics;
  haptics.tool.jaw_length_m = 0;
  haptics.tool.radius_m = 0;
  haptics.swap_full_jump_N = swap_full_jump_N;
  HapticController controller(haptics);
  const int frames = static_cast<int>(std::lround(seconds * 30));
  const double t_draw = t;  // the frames resume after the drawing (the tissue waited)
  for (int k = 1; k <= frames; ++k) {
    const double tau = k / 30.0;
    const double now = t_draw + tau;
    EndoscopeImage left = RenderEndoscopePairAt(scene, anatomy, tau, rig).first;
    if (tau >= blind_from_s) left.colour.setTo(cv::Scalar::all(0));
    console.OnImage(now, left.colour, now, true);
    const std::size_t jobs_before = out.jobs.size();
    console.OnCloud(now, left.cloud);
    run.refreshed += static_cast<int>(out.jobs.size() - jobs_before);
    if (build_every == 1)
      out.RunJobs();
    else if (k % build_every == 0)
      out.RunLatest();
    ++run.frames;
    run.warnings.push_back(console.Read().warning);
    for (int tick = 0; loop && tick < 33; ++tick) {
      const double tau_tick = tau + tick * 1e-3;
      ToolSample tool;
      tool.stamp_s = t_draw + tau_tick;
      tool.p_CT = Eigen::Vector3d(anatomy.ToCamera(tip_rest, tau_tick));
      const HapticOutput f = controller.Step(t_draw + tau_tick, tool, out.volumes.back().get());
      // The law on the tissue where it is: the motion is rigid, so the tip's depth in it is its
      // rest position's depth in the volume as drawn (and it moves with the tissue: no damping).
      const double depth = -drawn->Query(tip_rest).d_m;
      if (tau_tick > 0.3)  // armed and ramped in
        force_errors.push_back(std::abs(f.f_C.norm() - std::min(1000 * depth, 4.0)));
    }
    if (tau >= blind_from_s || out.volumes.empty() || !out.volumes.back()) continue;
    const SafetyVolume& volume = *out.volumes.back();
    for (std::size_t i = 0; i < tissue.size(); i += 7) {
      const Eigen::Vector3d x = anatomy.ToCamera(tissue[i], tau);
      const SurfaceQuery q = volume.Query(x);
      errors.push_back(std::abs(q.d_m));
      // ṗ_d there against the tissue's true velocity (a central difference of the ground truth).
      constexpr double kStep = 1e-4;
      const Eigen::Vector3d truth =
          (anatomy.ToCamera(tissue[i], tau + kStep) - anatomy.ToCamera(tissue[i], tau - kStep)) /
          (2 * kStep);
      velocity_errors.push_back((volume.SurfaceVelocity(q.c_C, q.feature) - truth).norm());
      speeds.push_back(truth.norm());
    }
  }
  run.p95_m = P95(errors);
  run.velocity_error_p95 = P95(velocity_errors);
  run.force_error_p95 = P95(force_errors);
  run.speed_p95 = P95(speeds);
  run.latency = console.FollowLatencyStats();
  run.reasons = out.reasons;
  run.volumes = out.volumes;
  return run;
}

constexpr double kSeconds = KEEPOUT_SANITIZER_BUILD ? 0.4 : 2.0;

// 5 mm of breathing: the followed area's volume stays on the tissue it was drawn on (p95 of the
// distance from that tissue to the volume's surface, as the loop holds it after each frame),
// where the frozen area, the ablation, is left behind by the breath.
TEST(LiveFollowTest, TheFollowedVolumeStaysOnTheBreathingTissue) {
  const FollowRun followed = RunFollowing(Mode::kRigid, kSeconds);
  const FollowRun frozen = RunFollowing(Mode::kFrozen, kSeconds);
  const LiveConsole::FollowLatency& l = followed.latency;
  std::printf(
      "5 mm breathing, %d frames: followed p95 %.2f mm (%d refreshes), frozen p95 %.2f mm; "
      "frame to live volume p50 %.1f ms, p95 %.1f ms (rigid move p95 %.1f ms, rebuild inline "
      "p95 %.1f ms)\n",
      followed.frames, followed.p95_m * 1e3, followed.refreshed, frozen.p95_m * 1e3,
      l.live.p50_s * 1e3, l.live.p95_s * 1e3, l.moved.p95_s * 1e3, l.rebuilt.p95_s * 1e3);
  EXPECT_EQ(followed.refreshed, followed.frames);  // found in every frame
  // Every frame moved the area and rebuilt it, and each hand-over was timed (how long they took
  // is a benchmark's business, not a test's).
  const auto frames = static_cast<std::size_t>(followed.frames);
  EXPECT_EQ(l.moved.count, frames);
  EXPECT_EQ(l.rebuilt.count, frames);
  EXPECT_EQ(l.live.count, frames);
  EXPECT_GT(l.live.p95_s, 0.0);
  EXPECT_LE(l.live.p50_s, l.live.p95_s);
  EXPECT_LE(l.moved.p95_s, l.live.max_s + 1e-12);  // the move came first in each frame
  EXPECT_EQ(frozen.latency.live.count, 0u);
  // Eq. 3.2's ṗ_d: the volume moves as the tissue does (from the last two rigid fits), where
  // ṗ_d = 0, the frozen volume's, is off by the tissue's whole speed.
  std::printf("surface velocity p95 error %.2f mm/s, the tissue's speed p95 %.2f mm/s\n",
              followed.velocity_error_p95 * 1e3, followed.speed_p95 * 1e3);
  // (The estimate is the motion over the last frame: half a frame old, 1.5 mm/s p95 at the
  // breath's 5 mm/s. The sanitizer builds' 0.4 s hardly reach the breath's speed.)
  if (!KEEPOUT_SANITIZER_BUILD) {
    EXPECT_LT(followed.velocity_error_p95, 0.002);
    EXPECT_LT(followed.velocity_error_p95, 0.5 * followed.speed_p95);
  }
  EXPECT_NEAR(frozen.velocity_error_p95, frozen.speed_p95, 1e-9);
  EXPECT_EQ(frozen.refreshed, 0);
  EXPECT_LT(followed.p95_m, 0.001);
  EXPECT_GT(frozen.p95_m, 2 * followed.p95_m);
}

// A builder that takes 200 ms (six frames) per rebuild, as a large area does on this machine:
// the rigid move hands each frame's motion to the loop at once, and the volume stays on the
// tissue; the ablation, rebuilds alone, lags the breath by what the builder takes.
TEST(LiveFollowTest, TheRigidMoveKeepsUpWhileTheRebuildLags) {
  const FollowRun rigid = RunFollowing(Mode::kRigid, kSeconds, 1e9, 6);
  const FollowRun rebuilt = RunFollowing(Mode::kRebuild, kSeconds, 1e9, 6);
  std::printf(
      "5 mm breathing, a rebuild every 6th frame: rigid move and rebuild p95 %.2f mm, rebuilds "
      "alone p95 %.2f mm\n",
      rigid.p95_m * 1e3, rebuilt.p95_m * 1e3);
  EXPECT_EQ(rigid.latency.moved.count, static_cast<std::size_t>(rigid.frames));
  EXPECT_EQ(rebuilt.latency.moved.count, 0u);
  EXPECT_EQ(rebuilt.latency.rebuilt.count, static_cast<std::size_t>(rebuilt.frames / 6));
  EXPECT_LT(rigid.p95_m, 0.001);
  // (The sanitizer builds' 0.4 s start at the breath's rest: there is too little motion for the
  // rebuilds to lag behind.)
  if (!KEEPOUT_SANITIZER_BUILD) {
    EXPECT_GT(rebuilt.p95_m, 2 * rigid.p95_m);
  }
}

// What the surgeon feels: a tool riding the breathing tissue 1 mm inside the followed area is
// pushed by the law's 1 N as if the tissue held still. Two ablations: the frozen area is left
// behind by the breath; and each refresh blended over the whole 0.2 s ramp (swap_full_jump_N
// = 0, as a new area is) makes the wall trail the tissue.
TEST(LiveFollowTest, AToolRidingTheTissueFeelsTheLaw) {
  const FollowRun followed = RunFollowing(Mode::kRigid, kSeconds, 1e9, 1, /*loop=*/true);
  const FollowRun trailing = RunFollowing(Mode::kRigid, kSeconds, 1e9, 1, true, /*full=*/0.0);
  const FollowRun frozen = RunFollowing(Mode::kFrozen, kSeconds, 1e9, 1, /*loop=*/true);
  std::printf(
      "a tool 1 mm into the breathing tissue: force off the law by %.3f N p95 "
      "(followed), %.3f N (each refresh over the whole ramp), %.3f N (frozen)\n",
      followed.force_error_p95, trailing.force_error_p95, frozen.force_error_p95);
  EXPECT_LT(followed.force_error_p95, 0.08);
  if (!KEEPOUT_SANITIZER_BUILD) {  // 0.4 s of a breath that starts at rest: little to trail
    EXPECT_GT(trailing.force_error_p95, 2 * followed.force_error_p95);
    EXPECT_GT(frozen.force_error_p95, 0.5);
  }
}

// The view goes black: the area is said lost and keeps its last volume for the hold (0.5 s),
// then it is cleared, the loop gets an empty volume (its force blends to zero over the fade)
// and, after the fade, none.
TEST(LiveFollowTest, ALostAreaHoldsItsVolumeThenFadesOut) {
  const double blind = 0.2;
  const FollowRun run = RunFollowing(Mode::kRigid, blind + 0.5 + 0.2 + 0.2, blind);
  auto said = [&](const std::string& words) {
    return std::any_of(run.reasons.begin(), run.reasons.end(),
                       [&](const std::string& r) { return r.find(words) != std::string::npos; });
  };
  EXPECT_TRUE(said("safety area 1 lost (")) << run.reasons.back();
  EXPECT_TRUE(said("its last volume holds for at most 0.5 s"));
  EXPECT_TRUE(said("safety area 1 lost for more than 0.5 s ("));
  EXPECT_TRUE(said("cleared, its force fades out; draw it again"));
  ASSERT_GE(run.volumes.size(), 3u);
  // The last two volumes: the empty one of the fade (no force anywhere), then none.
  EXPECT_EQ(run.volumes.back(), nullptr);
  const auto& fade = run.volumes[run.volumes.size() - 2];
  ASSERT_NE(fade, nullptr);
  EXPECT_TRUE(std::isinf(fade->Query(Eigen::Vector3d(0, 0, 0.08)).d_m));
  EXPECT_NE(dynamic_cast<const EmptyVolume*>(fade.get()), nullptr);
  // The overlay: nothing while the area is found, a warning counting the hold down while it is
  // lost, nothing once it is cleared.
  const std::size_t blind_frame = static_cast<std::size_t>(std::ceil(blind * 30)) - 1;
  ASSERT_GT(run.warnings.size(), blind_frame + 20);
  EXPECT_EQ(run.warnings[blind_frame - 1], "");
  EXPECT_EQ(run.warnings[blind_frame], "safety area 1 lost: its volume holds 0.5 s more");
  EXPECT_EQ(run.warnings[blind_frame + 9], "safety area 1 lost: its volume holds 0.2 s more");
  EXPECT_EQ(run.warnings.back(), "");
}

}  // namespace
}  // namespace keepout
