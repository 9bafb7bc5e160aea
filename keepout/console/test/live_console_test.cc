#include "keepout/console/live_console.h"

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "keepout/common/error.h"
#include "keepout/console/test/console_fixtures.h"

namespace keepout {
namespace {

using testing::FlatFrame;
using testing::MasterAt;

// Records what the console decided; builds run when the test says so.
struct Recorder final : ConsoleOutputs {
  std::vector<ToolSample> tools;
  std::vector<std::shared_ptr<const SafetyVolume>> volumes;
  std::vector<std::string> reasons;
  std::vector<ConsoleState> states;
  std::vector<AreaJob> jobs;
  std::vector<std::string> warnings;
  std::vector<bool> teleop;  // SetTeleop's calls
  std::vector<CameraSample> cameras;
  void SetCamera(const CameraSample& camera) noexcept override { cameras.push_back(camera); }
  void SetTeleop(bool enable) override { teleop.push_back(enable); }
  void SetTool(const ToolSample& tool) noexcept override { tools.push_back(tool); }
  void SetVolume(std::shared_ptr<const SafetyVolume> volume) override {
    volumes.push_back(std::move(volume));
  }
  void StateChanged(ConsoleState state, const std::string& reason,
                    const std::shared_ptr<const SafetyArea>& /*area*/) override {
    states.push_back(state);
    reasons.push_back(reason);
  }
  void Build(AreaJob job) override { jobs.push_back(std::move(job)); }
  void Warn(const std::string& what) override { warnings.push_back(what); }
};

// Pointer pedal at t = 1 s, gripper closed, the rectangle (u0, v0)-(u1, v1) px of a w x h image
// traced with the master a pixel per `dt`, gripper open: the lasso closes and a job goes to the
// outputs' Build. Returns the time of the last master pose.
double DrawRectangle(LiveConsole& console, double u0, double v0, double u1, double v1, int w = 64,
                     int h = 48, double dt = 0.01) {
  console.OnPedal(1.0, Pedal::kPointer, PedalEvent::kTapped);
  double t = 1.0;
  auto move = [&](double u, double v) { console.OnMasterPose(t += dt, MasterAt(u, v, w, h)); };
  move(u0, v0);
  console.OnGripper(t, 0.1);
  for (double u = u0; u <= u1; ++u) move(u, v0);
  for (double v = v0; v <= v1; ++v) move(u1, v);
  for (double u = u1; u >= u0; --u) move(u, v1);
  for (double v = v1; v >= v0; --v) move(u0, v);
  console.OnGripper(t, 0.6);
  move(u0, v0);
  return t;
}

// The square (10, 10)-(30, 25) px of the 64 x 48 FlatFrame.
void DrawSquare(LiveConsole& console) { DrawRectangle(console, 10, 10, 30, 25); }

Eigen::Matrix3d RotationZ(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

TEST(LiveConsoleTest, TheToolPoseReachesTheCameraFrameWithItsJawAxisAndTheMastersPort) {
  LiveConsoleConfig config;
  config.frames.X_CP.linear() = RotationZ(M_PI / 2);
  config.frames.X_CP.translation() = Eigen::Vector3d(0.01, -0.02, 0.1);
  config.frames.R_MC = Eigen::Vector3d(-1, -1, 1).asDiagonal();  // a dVRK console's R_MC
  config.frames.motion_scale = 0.25;
  Recorder out;
  LiveConsole console(config, &out);

  // Closed forms: p_C = R p_P + t; the jaw axis is the tip's −z turned by R; the port is
  // scale R_MCᵀ p_M.
  const Eigen::Vector3d p_P(0.03, 0.004, -0.05), p_M(0.1, -0.2, 0.3);
  const Eigen::Quaterniond q_PT(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  console.OnMasterPose(1.000, p_M);
  console.OnToolPose(1.010, p_P, &q_PT);
  ASSERT_EQ(out.tools.size(), 1u);
  const ToolSample& tool = out.tools[0];
  EXPECT_EQ(tool.stamp_s, 1.010);
  EXPECT_TRUE(tool.p_CT.eigen().isApprox(Eigen::Vector3d(0.01 - 0.004, -0.02 + 0.03, 0.05), 1e-12));
  ASSERT_TRUE(tool.has_axis);
  const Eigen::Vector3d wrist = RotationZ(M_PI / 2) * (q_PT * Eigen::Vector3d(0, 0, -1));
  EXPECT_TRUE(tool.axis_C.eigen().isApprox(wrist, 1e-12));
  ASSERT_TRUE(tool.has_master);
  EXPECT_TRUE(tool.p_CM.eigen().isApprox(0.25 * Eigen::Vector3d(-0.1, 0.2, 0.3), 1e-12));
  EXPECT_TRUE(console.ToolPosition().isApprox(tool.p_CT.eigen()));

  // A master pose older than master_max_age_s is not a port; an unset quaternion is no axis.
  const Eigen::Quaterniond unset(0, 0, 0, 0);
  console.OnToolPose(1.030, p_P, &unset);
  EXPECT_FALSE(out.tools.back().has_master);
  EXPECT_FALSE(out.tools.back().has_axis);
  // The force goes back to the master turned by R_MC.
  ForceSample sample;
  sample.f_C = Vec3(1, 2, 3);
  sample.fault = PoseFault::kOk;
  EXPECT_TRUE(console.OnForce(1.03, sample).isApprox(Eigen::Vector3d(-1, -2, 3)));
}

TEST(LiveConsoleTest, TheLoopsVerdictIsWordedOnceWhenItChanges) {
  LiveConsoleConfig config;
  config.sources.tool = "/PSM1/measured_cp";
  config.pose_max_age_s = 0.025;
  Recorder out;
  LiveConsole console(config, &out);
  const std::size_t before = out.reasons.size();
  EXPECT_EQ(DescribePoseFault(PoseFault::kStale, "/PSM1/measured_cp", 0.025),
            "/PSM1/measured_cp: stale (no pose for more than 25 ms)");
  EXPECT_EQ(DescribePoseFault(PoseFault::kOk, "x", 0.025), "");
  EXPECT_EQ(DescribePoseFault(PoseFault::kNonFinite, "x", 0.025), "x: non-finite pose");

  // Arm an area so that the fault shows in the state.
  console.OnCamera(FlatFrame(1)->camera);
  console.OnCloud(1.0, FlatFrame(1)->cloud);
  DrawSquare(console);
  ASSERT_EQ(out.jobs.size(), 1u);
  console.RunJob(out.jobs[0]);
  ASSERT_EQ(console.Read().state, ConsoleState::kArmed) << console.Read().reason;

  ForceSample sample;
  sample.fault = PoseFault::kStale;
  const std::size_t armed = out.reasons.size();
  for (int i = 0; i < 50; ++i) console.OnForce(2 + i * 1e-3, sample);  // one change, 50 ticks
  ASSERT_EQ(out.reasons.size(), armed + 1);
  EXPECT_EQ(out.states.back(), ConsoleState::kFault);
  EXPECT_NE(out.reasons.back().find("/PSM1/measured_cp: stale (no pose for more than 25 ms)"),
            std::string::npos)
      << out.reasons.back();
  sample.fault = PoseFault::kOk;
  console.OnForce(2.1, sample);
  EXPECT_EQ(out.states.back(), ConsoleState::kArmed);
  EXPECT_GT(out.reasons.size(), before);
}

// The wrench to the master: only while a force may be due and the arm can take it, each stretch
// ending with one zero; a disabled, unhomed or not-following master shows as a fault that names
// its source, and the force returns with it.
TEST(LiveConsoleTest, TheMastersReadinessGatesTheWrenchAndIsWorded) {
  LiveConsoleConfig config;
  config.sources.master_state = "/MTMR/operating_state";
  config.sources.following = "/MTMR_PSM1/following";
  config.frames.R_MC = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  Recorder out;
  LiveConsole console(config, &out);
  using Send = WrenchGate::Send;
  ForceSample idle;
  idle.fault = PoseFault::kOk;
  EXPECT_TRUE(console.MasterReady());  // unknown until the first report: ready
  EXPECT_EQ(console.CommandMaster(1.0, idle).send, Send::kNothing);  // no area: nothing due

  console.OnCamera(FlatFrame(1)->camera);
  console.OnCloud(1.0, FlatFrame(1)->cloud);
  DrawSquare(console);
  ASSERT_EQ(out.jobs.size(), 1u);
  console.RunJob(out.jobs[0]);
  ASSERT_EQ(console.Read().state, ConsoleState::kArmed);

  ForceSample pushing = idle;
  pushing.engaged = true;
  pushing.f_C = Vec3(0, 0, -2);
  const LiveConsole::MasterWrench sent = console.CommandMaster(2.0, pushing);
  EXPECT_EQ(sent.send, Send::kForce);
  EXPECT_TRUE(sent.f_M.isApprox(Eigen::Vector3d(0, 0, -2)));  // R_MC leaves z alone

  console.OnMasterState(2.1, "DISABLED", true);
  EXPECT_FALSE(console.MasterReady());
  EXPECT_EQ(out.states.back(), ConsoleState::kFault);
  EXPECT_EQ(out.reasons.back(),
            "/MTMR/operating_state: DISABLED: no force is sent until the master can take it");
  const LiveConsole::MasterWrench zero = console.CommandMaster(2.1, pushing);
  EXPECT_EQ(zero.send, Send::kZero);
  EXPECT_TRUE(zero.f_M.isZero(0));
  EXPECT_EQ(console.CommandMaster(2.2, pushing).send, Send::kNothing);

  console.OnMasterState(2.3, "ENABLED", false);  // homing
  EXPECT_EQ(out.reasons.back(),
            "/MTMR/operating_state: ENABLED, not homed: no force is sent until the master can "
            "take it");
  console.OnMasterState(2.4, "ENABLED", true);
  EXPECT_EQ(out.states.back(), ConsoleState::kArmed);
  EXPECT_EQ(console.CommandMaster(2.4, pushing).send, Send::kForce);

  console.OnTeleopFollowing(2.5, false);
  EXPECT_EQ(out.reasons.back(),
            "/MTMR_PSM1/following: not following: no force is sent until the master can take it");
  EXPECT_EQ(console.CommandMaster(2.5, pushing).send, Send::kZero);
  console.OnTeleopFollowing(2.6, true);
  // The state names the area that is armed again, not only that one is.
  EXPECT_EQ(out.reasons.back().rfind("master ready: safety area armed: ", 0), 0u)
      << out.reasons.back();
  EXPECT_NE(out.reasons.back().find(" valid points selected; keep-out solid of "),
            std::string::npos)
      << out.reasons.back();

  // A stale tool and a disabled master at once: the tool's fault is named first, and clearing it
  // leaves the master's.
  ForceSample stale;
  stale.fault = PoseFault::kStale;
  console.OnMasterState(2.7, "DISABLED", true);
  console.OnForce(2.7, stale);
  EXPECT_NE(out.reasons.back().find("stale"), std::string::npos) << out.reasons.back();
  console.OnForce(2.8, idle);
  EXPECT_NE(out.reasons.back().find("DISABLED"), std::string::npos) << out.reasons.back();
  EXPECT_EQ(out.states.back(), ConsoleState::kFault);
}

// Two master-tool pairs (issue 20, point 4): each tool reaches the loop with its own index and
// through its own PSM's frames, each force goes back through its own MTM's R_MC, each pair's
// wrench is gated on its own master, and a fault on one pair is worded with the pair's name while
// the other pair's wrench goes on.
TEST(LiveConsoleTest, TwoPairsHaveTheirOwnFramesGatesAndFaults) {
  LiveConsoleConfig config;
  config.sources.tool = "/PSM1/measured_cp";
  config.sources.master_state = "/MTMR/operating_state";
  config.first_label = "MTMR + PSM1";
  ConsoleArm& second = config.more_arms.emplace_back();
  second.label = "MTML + PSM2";
  second.tool = "/PSM2/measured_cp";
  second.master_state = "/MTML/operating_state";
  second.X_CP.linear() = RotationZ(M_PI / 2);
  second.X_CP.translation() = Eigen::Vector3d(0.01, -0.02, 0.1);
  second.R_MC = Eigen::Vector3d(-1, 1, -1).asDiagonal();
  {
    LiveConsoleConfig three = config;
    three.more_arms.push_back(second);
    Recorder out;
    EXPECT_THROW(LiveConsole(three, &out), InputError);
  }
  Recorder out;
  LiveConsole console(config, &out);
  ASSERT_EQ(console.arms(), 2u);

  const Eigen::Vector3d p_P(0.03, 0.004, -0.05);
  console.OnToolPose(1.0, p_P, nullptr, 1);
  console.OnToolPose(1.0, p_P, nullptr, 0);
  console.OnToolPose(1.0, p_P, nullptr, 2);  // no third pair: ignored
  ASSERT_EQ(out.tools.size(), 2u);
  EXPECT_EQ(out.tools[0].arm, 1);
  EXPECT_EQ(out.tools[1].arm, 0);
  // Closed forms: p_C = R p_P + t for the second PSM, identity for the first.
  EXPECT_TRUE(out.tools[0].p_CT.eigen().isApprox(Eigen::Vector3d(0.006, 0.01, 0.05), 1e-12));
  EXPECT_TRUE(out.tools[1].p_CT.eigen().isApprox(p_P, 1e-12));
  EXPECT_TRUE(console.ToolPosition(1).isApprox(Eigen::Vector3d(0.006, 0.01, 0.05), 1e-12));
  EXPECT_FALSE(console.ToolPosition(2).allFinite());

  console.OnCamera(FlatFrame(1)->camera);
  console.OnCloud(1.0, FlatFrame(1)->cloud);
  DrawSquare(console);
  ASSERT_EQ(out.jobs.size(), 1u);
  console.RunJob(out.jobs[0]);
  ASSERT_EQ(console.Read().state, ConsoleState::kArmed);

  using Send = WrenchGate::Send;
  ForceSample first, other;
  first.fault = other.fault = PoseFault::kOk;
  first.engaged = other.engaged = true;
  first.f_C = other.f_C = Vec3(1, 2, 3);
  other.arm = 1;
  const LiveConsole::MasterWrench a = console.CommandMaster(2.0, first);
  const LiveConsole::MasterWrench b = console.CommandMaster(2.0, other);
  EXPECT_EQ(a.send, Send::kForce);
  EXPECT_EQ(b.send, Send::kForce);
  EXPECT_TRUE(a.f_M.isApprox(Eigen::Vector3d(1, 2, 3)));    // the first MTM's identity R_MC
  EXPECT_TRUE(b.f_M.isApprox(Eigen::Vector3d(-1, 2, -3)));  // the second's

  // The second PSM's stream goes stale: its pair is named, its wrench ends with one zero, and
  // the first pair's goes on.
  ForceSample stale = other;
  stale.fault = PoseFault::kStale;
  stale.engaged = false;
  stale.f_C = Vec3();
  EXPECT_EQ(console.CommandMaster(2.1, stale).send, Send::kZero);
  EXPECT_EQ(out.states.back(), ConsoleState::kFault);
  EXPECT_NE(out.reasons.back().find("MTML + PSM2 has zero force: /PSM2/measured_cp: stale (no "
                                    "pose for more than 25 ms) (the other pair's force goes on)"),
            std::string::npos)
      << out.reasons.back();
  EXPECT_EQ(out.reasons.back().find("PSM1"), std::string::npos) << out.reasons.back();
  EXPECT_EQ(console.CommandMaster(2.2, stale).send, Send::kNothing);
  EXPECT_EQ(console.CommandMaster(2.2, first).send, Send::kForce);
  console.CommandMaster(2.3, other);  // fresh again
  EXPECT_EQ(out.states.back(), ConsoleState::kArmed) << out.reasons.back();

  // The first master disabled: its pair gets no wrench, the second's goes on.
  console.OnMasterState(2.4, "DISABLED", true, 0);
  EXPECT_FALSE(console.MasterReady(0));
  EXPECT_TRUE(console.MasterReady(1));
  EXPECT_FALSE(console.MasterReady(2));
  EXPECT_NE(out.reasons.back().find("MTMR + PSM1 gets no force: /MTMR/operating_state: DISABLED "
                                    "(the other pair's force goes on)"),
            std::string::npos)
      << out.reasons.back();
  EXPECT_EQ(console.CommandMaster(2.5, first).send, Send::kZero);
  EXPECT_EQ(console.CommandMaster(2.5, other).send, Send::kForce);
  // Both masters disabled: no "other pair" is left to name.
  console.OnMasterState(2.6, "DISABLED", true, 1);
  EXPECT_EQ(out.reasons.back().find("goes on"), std::string::npos) << out.reasons.back();
  EXPECT_EQ(console.CommandMaster(2.6, other).send, Send::kZero);
}

// Either master draws: a squeeze of the second master's gripper in pointer mode hands it the
// pointer where it is, the first master then moves nothing, and the second traces a lasso whose
// vertices are those the first master draws with the same hand motion (a one-pair console).
TEST(LiveConsoleTest, EitherMasterCanTakeThePointerAndDraw) {
  auto trace = [](LiveConsole& console, std::size_t arm, const Eigen::Vector3d& offset, double t) {
    console.OnGripper(t, 0.1, arm);
    for (double u = 10; u <= 30; ++u)
      console.OnMasterPose(t += 0.01, MasterAt(u, 10) + offset, arm);
    for (double v = 10; v <= 25; ++v)
      console.OnMasterPose(t += 0.01, MasterAt(30, v) + offset, arm);
    for (double u = 30; u >= 10; --u)
      console.OnMasterPose(t += 0.01, MasterAt(u, 25) + offset, arm);
    for (double v = 25; v >= 10; --v)
      console.OnMasterPose(t += 0.01, MasterAt(10, v) + offset, arm);
    console.OnGripper(t, 0.6, arm);
    console.OnMasterPose(t += 0.01, MasterAt(10, 10) + offset, arm);
  };
  // The reference: one pair, the first master.
  Recorder ref_out;
  LiveConsole reference(LiveConsoleConfig{}, &ref_out);
  reference.OnCamera(FlatFrame(1)->camera);
  reference.OnCloud(1.0, FlatFrame(1)->cloud);
  reference.OnPedal(1.0, Pedal::kPointer, PedalEvent::kTapped);
  reference.OnMasterPose(1.01, MasterAt(10, 10));
  trace(reference, 0, Eigen::Vector3d::Zero(), 1.02);
  ASSERT_EQ(ref_out.jobs.size(), 1u);

  LiveConsoleConfig config;
  config.more_arms.emplace_back();
  Recorder out;
  LiveConsole console(config, &out);
  console.OnCamera(FlatFrame(1)->camera);
  console.OnCloud(1.0, FlatFrame(1)->cloud);
  const Eigen::Vector3d offset(0.07, -0.03, 0.02);  // the second hand is elsewhere
  console.OnMasterPose(0.9, MasterAt(50, 40) + offset, 1);
  console.OnPedal(1.0, Pedal::kPointer, PedalEvent::kTapped);
  console.OnMasterPose(1.01, MasterAt(10, 10), 0);  // the first master places the pointer
  EXPECT_EQ(console.PointerArm(), 0u);
  // The second master's motion moves nothing until it takes the pointer.
  console.OnMasterPose(1.011, MasterAt(45, 40) + offset, 1);
  EXPECT_TRUE(console.Read().pointer_px.isApprox(Eigen::Vector2d(10, 10), 1e-9));
  console.OnMasterPose(1.012, MasterAt(10, 10) + offset, 1);
  console.OnGripper(1.013, 0.1, 1);  // squeezed ...
  EXPECT_EQ(console.PointerArm(), 0u);
  EXPECT_TRUE(console.Read().stroke_px.empty());  // ... draws nothing
  console.OnGripper(1.014, 0.6, 1);  // ... and released: the pointer is the second master's
  EXPECT_EQ(console.PointerArm(), 1u);
  EXPECT_EQ(console.Read().pointer_arm, 1u);
  EXPECT_TRUE(console.Read().pointer_px.isApprox(Eigen::Vector2d(10, 10), 1e-9));  // where it was
  console.OnMasterPose(1.015, MasterAt(60, 5), 0);  // the first master now moves nothing
  console.OnGripper(1.016, 0.1, 0);                 // nor draws (its squeeze is not released)
  EXPECT_TRUE(console.Read().pointer_px.isApprox(Eigen::Vector2d(10, 10), 1e-9));
  EXPECT_TRUE(console.Read().stroke_px.empty());
  EXPECT_EQ(console.PointerArm(), 1u);
  trace(console, 1, offset, 1.02);
  ASSERT_EQ(out.jobs.size(), 1u);
  // Vertex spacing is decided at 2 px, so rounding may keep a neighbouring sample: compare the
  // outlines, not the samples. Every vertex lies on the traced rectangle's outline, and both
  // lassos enclose its 20 x 15 px but for corners cut between kept samples (1 px² each at most).
  for (const Lasso& lasso : {out.jobs[0].lasso, ref_out.jobs[0].lasso}) {
    EXPECT_NEAR(std::abs(Lasso::FanArea(lasso.vertices())), 300.0, 4.0);
    for (const Eigen::Vector2d& p : lasso.vertices()) {
      const double off = std::min(
          {std::abs(p.x() - 10), std::abs(p.x() - 30), std::abs(p.y() - 10), std::abs(p.y() - 25)});
      EXPECT_LT(off, 1e-9) << p.transpose();
      EXPECT_TRUE(p.x() > 10 - 1e-9 && p.x() < 30 + 1e-9 && p.y() > 10 - 1e-9 && p.y() < 25 + 1e-9)
          << p.transpose();
    }
  }
  EXPECT_NEAR(static_cast<double>(out.jobs[0].lasso.vertices().size()),
              static_cast<double>(ref_out.jobs[0].lasso.vertices().size()), 4);
}

// Pointer mode pauses an enabled teleoperation and resumes it when the area is built (or pointer
// mode is left); a disabled or unknown teleoperation is left alone, and so is everything with
// teleop_pause off.
TEST(LiveConsoleTest, PointerModePausesAnEnabledTeleoperationAndResumesIt) {
  for (const bool pause : {true, false}) {
    LiveConsoleConfig config;
    config.teleop_pause = pause;
    Recorder out;
    LiveConsole console(config, &out);
    console.OnCamera(FlatFrame(1)->camera);
    console.OnCloud(1.0, FlatFrame(1)->cloud);
    // Unknown (no report yet): pointer mode leaves the teleoperation alone.
    console.OnPedal(0.5, Pedal::kPointer, PedalEvent::kTapped);
    console.OnPedal(0.6, Pedal::kPointer, PedalEvent::kTapped);
    EXPECT_TRUE(out.teleop.empty());
    console.OnTeleopEnabled(0.7, true);
    DrawSquare(console);  // pointer mode, the lasso closes, a build is pending
    ASSERT_EQ(out.jobs.size(), 1u);
    if (!pause) {
      EXPECT_TRUE(out.teleop.empty());
      continue;
    }
    ASSERT_EQ(out.teleop, std::vector<bool>{false});
    EXPECT_TRUE(console.TeleopPaused());
    console.OnTeleopEnabled(1.1, false);  // the dVRK's echo
    console.RunJob(out.jobs[0]);          // armed: the teleoperation resumes
    ASSERT_EQ(console.Read().state, ConsoleState::kArmed);
    EXPECT_EQ(out.teleop, (std::vector<bool>{false, true}));
    EXPECT_FALSE(console.TeleopPaused());
    // Disabled by the operator: pointer mode does not enable it on the way out.
    console.OnTeleopEnabled(2.0, false);
    console.OnPedal(2.1, Pedal::kPointer, PedalEvent::kTapped);
    console.OnPedal(2.2, Pedal::kPointer, PedalEvent::kTapped);
    EXPECT_EQ(out.teleop.size(), 2u);
  }
}

// Followed (track_camera): the ECM's tip pose becomes the camera's, X_WC = X_WE X_CP⁻¹ (the
// tool's poses are in the ECM tip's frame), and goes to the haptic loop as it arrives; the cloud
// that arrives next is tagged with it, so the area is placed by it; and the snapshot says where
// the moved camera sees the area (X_CA) for the overlays.
TEST(LiveConsoleTest, AFollowedCameraPlacesTheAreaAndTellsTheOverlayWhereItIs) {
  LiveConsoleConfig config;
  config.console.track_camera = true;
  config.console.max_camera_pose_age_s = 5;
  config.frames.X_CP.linear() = Eigen::Vector3d(-1, -1, 1).asDiagonal();  // dVRK to OpenCV axes
  config.frames.X_CP.translation() = Eigen::Vector3d(-0.0025, 0, 0);      // the left lens
  Recorder out;
  LiveConsole console(config, &out);
  const Eigen::Quaterniond q_WE(Eigen::AngleAxisd(0.2, Eigen::Vector3d(0, 1, 1).normalized()));
  const Eigen::Vector3d p_WE(0.1, 0.05, -0.2);
  console.OnCameraPose(0.9, p_WE, q_WE);
  ASSERT_EQ(out.cameras.size(), 1u);
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.linear() = q_WE.toRotationMatrix();
  X_WE.translation() = p_WE;
  const Eigen::Isometry3d X_WC = X_WE * config.frames.X_CP.inverse();
  const CameraSample& c = out.cameras[0];
  EXPECT_DOUBLE_EQ(c.stamp_s, 0.9);
  EXPECT_LT((c.p_WC.eigen() - X_WC.translation()).norm(), 1e-12);
  EXPECT_LT((Eigen::Quaterniond(c.qw, c.qx, c.qy, c.qz).toRotationMatrix() - X_WC.linear()).norm(),
            1e-12);

  console.OnCamera(FlatFrame(1)->camera);
  console.OnCloud(1.0, FlatFrame(1)->cloud);
  DrawSquare(console);
  ASSERT_EQ(out.jobs.size(), 1u);
  ASSERT_TRUE(out.jobs[0].X_WC);
  EXPECT_TRUE(out.jobs[0].X_WC->isApprox(X_WC, 1e-12));
  console.RunJob(out.jobs[0]);
  LiveConsole::Snapshot snap = console.Read();
  ASSERT_EQ(snap.state, ConsoleState::kArmed) << snap.reason;
  ASSERT_EQ(snap.areas.size(), 1u);
  EXPECT_TRUE(snap.areas[0].X_CA.isApprox(Eigen::Isometry3d::Identity(), 1e-12));  // not moved
  // The camera backs off 10 mm along its view: the area's points are 10 mm further away.
  const Eigen::Vector3d back_C(0, 0, -0.01);
  const Eigen::Vector3d p_WE2 = p_WE + X_WC.linear() * back_C;
  console.OnCameraPose(1.5, p_WE2, q_WE);
  snap = console.Read();
  EXPECT_EQ(snap.state, ConsoleState::kArmed);
  ASSERT_EQ(snap.areas.size(), 1u);
  const Eigen::Vector3d p_A = snap.areas[0].area->points_C.front();
  EXPECT_LT((snap.areas[0].X_CA * p_A - (p_A - back_C)).norm(), 1e-12);
  // The loop's verdict when the camera's stream stops names the camera, not the tool.
  ForceSample stale;
  stale.fault = PoseFault::kCameraStale;
  console.OnForce(1.6, stale);
  EXPECT_EQ(out.states.back(), ConsoleState::kFault);
  EXPECT_NE(out.reasons.back().find("camera pose: no fresh camera pose (none for more than 5000 "
                                    "ms), so the tool cannot be placed"),
            std::string::npos)
      << out.reasons.back();
}

TEST(LiveConsoleTest, ALassoAroundNothingIsARefusalNotAnException) {
  Recorder out;
  LiveConsole console(LiveConsoleConfig{}, &out);
  auto frame = FlatFrame(1);
  for (auto& p : frame->cloud.points) p.setConstant(NAN);
  console.OnCamera(frame->camera);
  console.OnCloud(1.0, frame->cloud);
  DrawSquare(console);
  ASSERT_EQ(out.jobs.size(), 1u);
  EXPECT_NO_THROW(console.RunJob(out.jobs[0]));
  EXPECT_EQ(console.Read().state, ConsoleState::kIdle);
  EXPECT_NE(console.Read().reason.find("no valid point"), std::string::npos)
      << console.Read().reason;
}

TEST(LiveConsoleTest, AStereoPairWithOneStampAndTheBaselineFromPMakesTheCloud) {
  // A rectified pair of a fronto-parallel textured plane: the right image is the left shifted by
  // d pixels, so the plane is at z = fx b / d (b from the right camera's P[3] = −fx b).
  const int w = 160, h = 120, d = 16;
  const double fx = 200, b = 0.005;
  cv::Mat texture(h, w + d, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(texture, cv::RNG::UNIFORM, 0, 255);
  const cv::Mat left = texture(cv::Rect(0, 0, w, h)).clone();
  const cv::Mat right = texture(cv::Rect(d, 0, w, h)).clone();  // x_R = x_L − d
  const CameraModel camera = CameraModel::Pinhole(w, h, fx, fx, (w - 1) / 2.0, (h - 1) / 2.0);
  CameraModel right_camera = camera;
  Eigen::Matrix<double, 3, 4> P = camera.ProjectionOrDefault();
  P(0, 3) = -fx * b;
  right_camera.projection = P;

  LiveConsoleConfig config;
  config.stereo_input = true;
  config.sources.camera = "/left/camera_info";
  config.sources.right_camera = "/right/camera_info";
  Recorder out;
  LiveConsole console(config, &out);
  console.OnImage(1.0, left, 5.0, /*left=*/true);
  console.OnImage(1.0, right, 5.0, /*left=*/false);
  EXPECT_EQ(console.Read().cloud, nullptr);  // no cameras yet: a warning names both topics
  ASSERT_FALSE(out.warnings.empty());
  EXPECT_NE(out.warnings.back().find("/left/camera_info, /right/camera_info"), std::string::npos);

  console.OnCamera(camera);
  console.OnRightCamera(right_camera);
  console.OnImage(1.1, left, 6.0, true);
  console.OnImage(1.1, right, 6.5, false);  // another stamp: not a pair
  EXPECT_EQ(console.Read().cloud, nullptr);
  console.OnImage(1.2, right, 6.0, false);
  const auto frame = console.Read().cloud;
  ASSERT_NE(frame, nullptr);
  EXPECT_TRUE(frame->cloud.empty());  // deferred: matched only when a lasso closes
  ASSERT_TRUE(frame->deferred);
  const PointCloud cloud = frame->deferred();
  std::vector<float> z;
  for (const auto& p : cloud.points)
    if (std::isfinite(p.z())) z.push_back(p.z());
  ASSERT_GT(z.size(), cloud.points.size() / 3);  // all but the left band of 64 disparities
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  EXPECT_NEAR(z[z.size() / 2], fx * b / d, 0.01 * fx * b / d);
}

// Builds on its own thread, as the node does, in the order asked; records the volumes.
struct ThreadedOutputs final : ConsoleOutputs {
  LiveConsole* console = nullptr;
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<AreaJob> queue;
  int running = 0;
  bool stop = false;
  std::vector<std::shared_ptr<const SafetyVolume>> volumes;
  std::thread builder;
  void Start() {
    builder = std::thread([this] {
      std::unique_lock<std::mutex> lock(mutex);
      while (true) {
        cv.wait(lock, [this] { return stop || !queue.empty(); });
        if (queue.empty()) return;
        const AreaJob job = queue.front();
        queue.pop_front();
        ++running;
        lock.unlock();
        console->RunJob(job);
        lock.lock();
        --running;
        cv.notify_all();
      }
    });
  }
  void Drain() {
    std::unique_lock<std::mutex> lock(mutex);
    cv.wait(lock, [this] { return queue.empty() && running == 0; });
  }
  void Stop() {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    cv.notify_all();
    builder.join();
  }
  void SetTool(const ToolSample& /*tool*/) noexcept override {}
  void SetVolume(std::shared_ptr<const SafetyVolume> volume) override {
    const std::lock_guard<std::mutex> lock(mutex);
    volumes.push_back(std::move(volume));
  }
  void StateChanged(ConsoleState /*state*/, const std::string& /*reason*/,
                    const std::shared_ptr<const SafetyArea>& /*area*/) override {}
  void Build(AreaJob job) override {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      queue.push_back(std::move(job));
    }
    cv.notify_all();
  }
  void Warn(const std::string& /*what*/) override {}
};

// Tissue following with the builds on another thread and a reader (the overlay) on a third, as
// in the node (ThreadSanitizer runs this): a textured plane slides across the image by 1.5 px
// right and 0.5 px down a frame, and after 20 frames the area is rebuilt where its texture went.
// A textured plane 0.1 m in front of a 160 x 120 camera (f = 150 px): its organised cloud, and
// its blurred-noise texture as the camera sees it shifted by (dx, dy) px.
struct TexturedPlane {
  static constexpr int w = 160, h = 120;
  static constexpr double z = 0.1, f = 150;
  cv::Mat texture;
  CameraModel camera = CameraModel::Pinhole(w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0);
  PointCloud plane;
  explicit TexturedPlane(int seed) {
    cv::Mat noise(h + 40, w + 60, CV_8UC1);
    cv::RNG rng(static_cast<std::uint64_t>(seed));
    rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
    cv::GaussianBlur(noise, texture, cv::Size(0, 0), 2.0);
    cv::normalize(texture, texture, 0, 255, cv::NORM_MINMAX);
    std::vector<Eigen::Vector3f> points;
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u)
        points.emplace_back(static_cast<float>((u - camera.cx) / f * z),
                            static_cast<float>((v - camera.cy) / f * z), static_cast<float>(z));
    plane = PointCloud::Organized(w, h, std::move(points));
  }
  cv::Mat Shifted(double dx, double dy) const {
    const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, dx - 20, 0, 1, dy - 10);
    cv::Mat out;
    cv::warpAffine(texture, out, shift, cv::Size(w, h), cv::INTER_LINEAR);
    return out;
  }
};

TEST(LiveConsoleTest, AFollowedAreaIsRebuiltWhereItsTextureWentWhileFramesKeepComing) {
  const TexturedPlane scene(3);
  const int w = TexturedPlane::w, h = TexturedPlane::h;
  const CameraModel& camera = scene.camera;
  const PointCloud& plane = scene.plane;
  // The texture shifted by (1.5 k, 0.5 k) px.
  auto image_at = [&](int k) { return scene.Shifted(1.5 * k, 0.5 * k); };

  LiveConsoleConfig config;
  config.follow_tissue = true;
  ThreadedOutputs out;
  LiveConsole console(config, &out);
  out.console = &console;
  out.Start();
  std::atomic<bool> reading{true};
  std::thread reader([&] {  // the overlay's thread
    while (reading.load()) {
      const LiveConsole::Snapshot snap = console.Read();
      for (const auto& shown : snap.areas) EXPECT_FALSE(shown.area->points_C.empty());
    }
  });
  console.OnCamera(camera);
  console.OnImage(1.0, image_at(0), 1.0, /*left=*/true);
  console.OnCloud(1.0, plane);
  const double t = DrawRectangle(console, 50, 40, 100, 80, w, h, 0.001);
  out.Drain();
  const LiveConsole::Snapshot armed = console.Read();
  ASSERT_EQ(armed.state, ConsoleState::kArmed) << armed.reason;
  ASSERT_EQ(armed.areas.size(), 1u);
  const std::vector<Eigen::Vector2d> drawn = armed.areas[0].area->lasso_px;

  for (int k = 1; k <= 20; ++k) {
    const double now = t + k / 30.0;
    console.OnImage(now, image_at(k), now, true);
    console.OnCloud(now, plane);
  }
  out.Drain();
  reading = false;
  reader.join();
  out.Stop();
  const LiveConsole::Snapshot last = console.Read();
  ASSERT_EQ(last.state, ConsoleState::kArmed) << last.reason;
  ASSERT_EQ(last.areas.size(), 1u);
  const std::vector<Eigen::Vector2d>& moved = last.areas[0].area->lasso_px;
  ASSERT_EQ(moved.size(), drawn.size());
  for (std::size_t i = 0; i < drawn.size(); ++i)
    EXPECT_LT((moved[i] - (drawn[i] + Eigen::Vector2d(30, 10))).norm(), 0.5) << i;
  // Every frame reached the loop twice: the armed volume, then for each frame the area moved by
  // the tissue's motion (at once, on the frame's thread) and its rebuild (from the builder).
  EXPECT_EQ(out.volumes.size(), 41u);
  const LiveConsole::FollowLatency latency = console.FollowLatencyStats();
  EXPECT_EQ(latency.moved.count, 20u);
  EXPECT_EQ(latency.rebuilt.count, 20u);
  EXPECT_EQ(latency.live.count, 20u);  // the move came first for each
}

// The area is found but its rebuilds fail (the depth there is gone: an all-NaN cloud): the loop
// keeps the last volume for the hold, then the area is cleared with the reason, as a lost one.
// Following the tissue and the camera at once: the camera slides 13 mm across still tissue, so
// the texture slides the other way in the images and the tracker follows it. With the rebuilds
// withheld (the rigid path alone), each frame's fit, made in that frame's camera coordinates,
// is placed in the patient frame W by the frames' camera poses: the volume stays on the still
// tissue (a point 5 mm inside the drawn edge, 2 mm deep, is inside it), and so do the area's
// points as the current camera sees them. Moved in W by the camera-frame fit itself (the
// ablation), the volume would slide 13 mm off and that point would be outside.
TEST(LiveConsoleTest, AFollowedAreaStaysOnStillTissueWhileTheFollowedCameraMoves) {
  const TexturedPlane scene(5);
  const int w = TexturedPlane::w, h = TexturedPlane::h;
  const double z = TexturedPlane::z, f = TexturedPlane::f;
  const CameraModel& camera = scene.camera;
  const PointCloud& plane = scene.plane;  // as any camera moved across it sees it
  // The camera k px to the right: the texture k px to the left.
  auto image_at = [&](int k) { return scene.Shifted(-k, 0); };

  LiveConsoleConfig config;
  config.follow_tissue = true;
  config.console.track_camera = true;
  config.console.max_camera_pose_age_s = 10;  // the drawing below sends no camera poses
  Recorder out;
  LiveConsole console(config, &out);
  const Eigen::Quaterniond still = Eigen::Quaterniond::Identity();
  console.OnCamera(camera);
  console.OnCameraPose(0.999, Eigen::Vector3d::Zero(), still);
  console.OnImage(1.0, image_at(0), 1.0, /*left=*/true);
  console.OnCloud(1.0, plane);
  const double t = DrawRectangle(console, 50, 40, 100, 80, w, h, 0.001);
  ASSERT_EQ(out.jobs.size(), 1u);
  ASSERT_TRUE(out.jobs[0].X_WC.has_value());
  console.RunJob(out.jobs[0]);
  const LiveConsole::Snapshot armed = console.Read();
  ASSERT_EQ(armed.state, ConsoleState::kArmed) << armed.reason;
  const std::vector<Eigen::Vector3d> drawn = armed.areas[0].area->points_C;  // W: camera at 0

  constexpr int kFrames = 20;
  for (int k = 1; k <= kFrames; ++k) {
    const double now = t + k / 30.0;
    console.OnCameraPose(now - 0.001, Eigen::Vector3d(k * z / f, 0, 0), still);
    console.OnImage(now, image_at(k), now, true);
    console.OnCloud(now, plane);
  }
  EXPECT_EQ(console.FollowLatencyStats().moved.count, static_cast<std::size_t>(kFrames));
  EXPECT_EQ(console.FollowLatencyStats().rebuilt.count, 0u);  // no rebuild was run
  const LiveConsole::Snapshot last = console.Read();
  ASSERT_EQ(last.state, ConsoleState::kArmed) << last.reason;
  ASSERT_EQ(last.areas.size(), 1u);
  ASSERT_TRUE(last.areas[0].area->X_WA.has_value());
  // The area as the current camera sees it, back in W: where it was drawn.
  const Eigen::Isometry3d X_WC(Eigen::Translation3d(kFrames * z / f, 0, 0));
  const auto& shown = last.areas[0];
  ASSERT_EQ(shown.area->points_C.size(), drawn.size());
  double worst = 0;
  for (std::size_t i = 0; i < drawn.size(); ++i)
    worst = std::max(worst, (X_WC * shown.X_CA * shown.area->points_C[i] - drawn[i]).norm());
  EXPECT_LT(worst, 3e-4) << "the area's points left the tissue";
  // The loop's volume (in W): a point 5 mm inside the drawn right edge, 2 mm deep.
  ASSERT_FALSE(out.volumes.empty());
  ASSERT_NE(out.volumes.back(), nullptr);
  const double right_edge = (100 - camera.cx) / f * z;
  const SurfaceQuery q =
      out.volumes.back()->Query(Eigen::Vector3d(right_edge - 0.005, 0, z + 0.002));
  EXPECT_LT(q.d_m, -0.0015) << "the point 2 mm deep is not inside the volume (d " << q.d_m << ")";
  EXPECT_GT(q.d_m, -0.0025);
  // The still tissue's ṗ_d is zero in W (the camera's 20 mm/s is not the tissue's).
  EXPECT_LT(out.volumes.back()->SurfaceVelocity(q.c_C, q.feature).norm(), 1e-3)
      << out.volumes.back()->SurfaceVelocity(q.c_C, q.feature).transpose();
}

TEST(LiveConsoleTest, AFollowedAreaThatCannotBeRebuiltIsClearedAfterTheHold) {
  auto frame = FlatFrame(1.0);
  cv::Mat noise(48, 64, CV_8UC1), grey;
  cv::RNG rng(5);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, grey, cv::Size(0, 0), 1.2);
  cv::normalize(grey, grey, 0, 255, cv::NORM_MINMAX);
  LiveConsoleConfig config;
  config.follow_tissue = true;
  config.tracker.min_inliers = 8;  // a small image: few corners
  config.tracker.window_px = 11;
  config.tracker.min_feature_distance_px = 2;
  config.follow_hold_s = 1.5;  // counted from the drawn frame (1.0 s); the frames resume at 2 s
  Recorder out;
  LiveConsole console(config, &out);
  console.OnCamera(frame->camera);
  console.OnImage(1.0, grey, 1.0, true);
  console.OnCloud(1.0, frame->cloud);
  DrawSquare(console);
  ASSERT_EQ(out.jobs.size(), 1u);
  console.RunJob(out.jobs[0]);
  ASSERT_EQ(console.Read().state, ConsoleState::kArmed) << console.Read().reason;
  const auto armed = out.volumes.back();
  PointCloud nan_cloud = frame->cloud;
  for (auto& p : nan_cloud.points) p.setConstant(NAN);
  std::size_t run = 1;
  double t = 2.0;
  for (; t < 3.0; t += 1.0 / 30) {
    console.OnImage(t, grey, t, true);
    console.OnCloud(t, nan_cloud);
    for (; run < out.jobs.size(); ++run) console.RunJob(out.jobs[run]);
    if (t < 1.0 + 1.5) {
      EXPECT_EQ(console.Read().state, ConsoleState::kArmed) << t;
      EXPECT_EQ(out.volumes.back(), armed) << t;  // the last good volume
    }
  }
  EXPECT_GT(run, 10u);  // it was found, and a rebuild asked, in every frame until cleared
  const std::string reason = console.Read().reason;
  EXPECT_EQ(console.Read().state, ConsoleState::kIdle) << reason;
  EXPECT_NE(
      reason.find("safety area 1 not rebuilt for more than 1.5 s (the cloud has no valid point"),
      std::string::npos)
      << reason;
  EXPECT_NE(reason.find("cleared, its force fades out"), std::string::npos);
}

}  // namespace
}  // namespace keepout
