// keepout_node against a fake dVRK, through a real rosmaster on a free loopback port.

#include <signal.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include "ros/test/ros_harness.h"
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <visualization_msgs/Marker.h>

#include "keepout/sim/console_task.h"
#include "keepout/sim/nephrectomy_scene.h"
#include "keepout/sim/virtual_endoscope.h"
#include "keepout/study/trial_table.h"

namespace keepout::ros_node::testing {
namespace {

constexpr double kKp = 1000, kFMax = 4;
constexpr bool kTsanBuild = KEEPOUT_TSAN_BUILD;

FakeDvrk::Options Dvrk(double rate_hz, bool dvrk1 = false) {
  FakeDvrk::Options o;
  o.rate_hz = rate_hz;
  o.dvrk1 = dvrk1;
  return o;
}

FakeDvrk::Options Dvrk24() {
  FakeDvrk::Options o;
  o.dvrk24 = true;
  return o;
}

// The rectangle the surgeon draws (pixels of the 160 x 120 image) and a tool inside it.
constexpr double kU0 = 40, kV0 = 30, kU1 = 120, kV1 = 90;

double MaxForce(const std::vector<WrenchRecord>& w) {
  double m = 0;
  for (const auto& r : w) m = std::max(m, r.f.norm());
  return m;
}

// The strongest of `w`, with when it was sent (after `from`) and how late it arrived: what a
// failed "no force here" check needs to say.
std::string Strongest(const std::vector<WrenchRecord>& w, double from) {
  const WrenchRecord* most = nullptr;
  for (const auto& r : w)
    if (most == nullptr || r.f.norm() > most->f.norm()) most = &r;
  if (most == nullptr) return "no wrench";
  std::ostringstream s;
  s << w.size() << " wrenches; the strongest, " << most->f.transpose() << " N, was sent "
    << most->sent() - from << " s after the start and arrived " << most->t - most->sent()
    << " s later";
  return s.str();
}

// Waits (up to `timeout_s`) until the last 100 ms of wrenches hold eq. 3.2's resting value and
// returns that window. With the watchdog's real 25 ms deadline a loaded machine can deliver a
// pose late; the watchdog then rightly fades the force and re-arms it through the ramp, so a test
// of the watchdog waits for the steady state rather than assuming when it comes.
std::vector<WrenchRecord> SteadyForce(FakeDvrk* dvrk, double depth, double timeout_s = 10,
                                      int arm = 0) {
  const double expected = std::min(kKp * depth, kFMax), tolerance = 0.02 * expected + 0.02;
  std::vector<WrenchRecord> window;
  for (const double until = FakeDvrk::Now() + timeout_s; FakeDvrk::Now() < until;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    window = dvrk->Wrenches(FakeDvrk::Now() - 0.1, arm);
    std::size_t at_law = 0;
    for (const auto& r : window) at_law += std::abs(r.f.z() + expected) <= tolerance;
    if (window.size() > 50 &&
        static_cast<double>(at_law) >= 0.9 * static_cast<double>(window.size()))
      break;
  }
  return window;
}

class NodeTest : public ::testing::Test {
 protected:
  // Starts keepout_node with `yaml` as its config (empty: the built-in defaults). Under
  // ThreadSanitizer every process runs several times slower and the 1 kHz pose stream arrives in
  // bursts with gaps beyond 25 ms, which the watchdog rightly treats as stale: there the config
  // also allows poses up to 250 ms old, so that the tests still exercise every thread of the node.
  void StartNode(const std::string& yaml = "", bool watchdog_under_test = false) {
    std::vector<std::string> argv = {NodeBinary()};
    const std::string config = Config(yaml, watchdog_under_test);
    if (!config.empty()) argv.insert(argv.end(), {"--config", config});
    node_ = std::make_unique<Child>(argv, LogPath());
  }
  // Poses up to 250 ms old count as fresh, except in the test of the watchdog itself: a loaded
  // machine delivers a pose late now and then, and the watchdog then rightly drops the force and
  // ramps it back, which says nothing about the force law these tests check.
  // The fake dVRK is a registered one (PSM poses in its camera frame): unless the test says
  // otherwise, the node is told so.
  std::string Config(const std::string& yaml, bool watchdog_under_test = false) {
    const bool tolerant = kTsanBuild || !watchdog_under_test;
    // The task mode's virtual tool is in the camera frame: it takes no frames.
    const bool frames = yaml.find("frames:") != std::string::npos ||
                        yaml.find("task: nephrectomy") != std::string::npos;
    const std::string text =
        yaml + (tolerant ? "haptics: {max_pose_age_s: 0.25, max_camera_pose_age_s: 0.25}\n" : "") +
        (frames ? "" : "frames: {psm_in_camera: true}\n");
    const auto path = world_.dir() / (TestName() + ".yaml");
    std::ofstream(path) << text;
    return path.string();
  }
  static std::string ReadFile(const std::filesystem::path& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  static std::string TestName() {
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '_');
    return name;
  }
  std::string NodeLog() { return ReadFile(LogPath()); }
  // Draws the area with the tool 10 mm in front of the plane, and waits for "armed".
  void DrawAndArm(FakeDvrk* dvrk, bool wrench_to_mtm = true) {
    ASSERT_TRUE(dvrk->WaitForNode(kTsanBuild ? 60 : 20, wrench_to_mtm)) << NodeLog();
    dvrk->PlaceTool({0, 0, 0.09});
    const double drawing_from = FakeDvrk::Now();
    dvrk->DrawRectangle(kU0, kV0, kU1, kV1);
    ASSERT_TRUE(dvrk->WaitForState("armed", 5)) << dvrk->LastState() << "\n" << NodeLog();
    EXPECT_EQ(MaxForce(dvrk->Wrenches(drawing_from)), 0.0);
  }
  // Pushes the tool `depth` into the plane over 0.2 s (the hand moves the MTM), holds it still for
  // `hold_s`, and returns the wrenches of the last half of the hold.
  std::vector<WrenchRecord> PushAndHold(FakeDvrk* dvrk, double depth, double hold_s,
                                        double scale = 0.2, int arm = 0) {
    const double dz = (0.1 + depth - dvrk->Tool(arm).z()) / scale;
    dvrk->MoveMtm(dvrk->Mtm(arm) + Eigen::Vector3d(0, 0, dz), 0.2, arm);
    std::this_thread::sleep_for(std::chrono::duration<double>(hold_s / 2));
    const double from = FakeDvrk::Now();
    std::this_thread::sleep_for(std::chrono::duration<double>(hold_s / 2));
    return dvrk->Wrenches(from, arm);
  }

  // Pushes the tool `depth` into the plane (over 0.2 s) and returns SteadyForce's settled window:
  // what the surgeon feels at rest. On a loaded machine a pose now and then arrives in a burst,
  // and the velocity term and the passivity observer rightly react for a moment; the resting
  // force is the law's once the stream is steady again, so the tests wait for that state instead
  // of assuming when it comes.
  std::vector<WrenchRecord> PushAndSettle(FakeDvrk* dvrk, double depth, int arm = 0) {
    PushAndHold(dvrk, depth, 0.2, 0.2, arm);
    return SteadyForce(dvrk, depth, 10, arm);
  }

  std::filesystem::path LogPath() const { return world_.dir() / (TestName() + ".log"); }

  RosWorld& world_ = RosWorld::Get();
  std::unique_ptr<Child> node_;
};

// Thesis eq. 3.2 at rest: f = min(kp e, f_max) along the plane's normal (towards the camera,
// -z in the camera frame; R_MC = diag(-1, -1, 1) from the camera to HRSV leaves z alone).
//
// Every wrench points along the normal, pushes, and stays within the cap; at least 90 % are the
// law's value. On a loaded machine (the sanitizer builds, busy cores) poses arrive in bursts: the
// watchdog then rightly fades the force and ramps it back, and a burst reads as a moment of
// velocity whose damping (kd = 10 N·s/m) adds a few tenths of a newton to a wrench or two (seen
// under TSan: 2.27 N against 2.0). So only the cap bounds each wrench; the law is the 90 %.
void ExpectRestingForce(const std::vector<WrenchRecord>& w, double depth) {
  ASSERT_GT(w.size(), 50u);
  const double expected = std::min(kKp * depth, kFMax), tolerance = 0.02 * expected + 0.02;
  std::size_t at_law = 0;
  for (const auto& r : w) {
    EXPECT_LE(-r.f.z(), kFMax + 1e-9);
    EXPECT_GE(-r.f.z(), 0.0);
    EXPECT_NEAR(r.f.x(), 0, 0.02);
    EXPECT_NEAR(r.f.y(), 0, 0.02);
    at_law += std::abs(r.f.z() + expected) <= tolerance;
  }
  EXPECT_GE(static_cast<double>(at_law), 0.9 * static_cast<double>(w.size()))
      << at_law << " of " << w.size() << " wrenches at " << expected << " N";
}

class CrtkRates : public NodeTest, public ::testing::WithParamInterface<double> {};

TEST_P(CrtkRates, DrawTheAreaThenFeelTheForceLawAtTheLoopRate) {
  FakeDvrk dvrk(Dvrk(GetParam()));
  StartNode();
  DrawAndArm(&dvrk);
  EXPECT_NE(dvrk.LastState().find("points selected"), std::string::npos) << dvrk.LastState();

  const auto two_mm = PushAndSettle(&dvrk, 0.002);
  ExpectRestingForce(two_mm, 0.002);
  ASSERT_GT(two_mm.size(), 1u);
  // Published at the loop's rate (1 kHz), not at the pose rate: with poses at 100 Hz, well over
  // three wrenches per pose. (Not a bound on the loop's timing, which is benchmarked: a loaded
  // machine delivers 680-1000 a second here, and 1 kHz poses would not tell the two apart.)
  const double span = two_mm.back().t - two_mm.front().t;
  if (!kTsanBuild && GetParam() < 500) {
    EXPECT_GT(static_cast<double>(two_mm.size()) / span, 3 * GetParam())
        << two_mm.size() << " in " << span;
  }

  const auto deep = PushAndSettle(&dvrk, 0.006);  // 6 N by the spring: capped at 4 N
  ExpectRestingForce(deep, 0.006);

  // Pointer mode again with the tool inside: the force is off while the pointer is in use, and
  // the stream stops (the MTM holds the closing zero).
  dvrk.TapPedal("coag");
  ASSERT_TRUE(dvrk.WaitForState("drawing", 2));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(dvrk.AppliedForce().norm(), 0.0);
  EXPECT_TRUE(dvrk.Wrenches(FakeDvrk::Now() - 0.02).empty()) << "servo_cf in pointer mode";
  dvrk.TapPedal("coag");  // leave pointer mode: the previous area comes back
  ASSERT_TRUE(dvrk.WaitForState("armed", 2)) << dvrk.LastState();
  ExpectRestingForce(SteadyForce(&dvrk, 0.006), 0.006);

  // A double tap of the camera pedal clears the area: zero force.
  dvrk.TapPedal("camera");
  dvrk.TapPedal("camera");
  ASSERT_TRUE(dvrk.WaitForState("idle", 2)) << dvrk.LastState();
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_EQ(dvrk.AppliedForce().norm(), 0.0);
  EXPECT_TRUE(dvrk.Wrenches(FakeDvrk::Now() - 0.02).empty()) << "servo_cf after the clear";
}

INSTANTIATE_TEST_SUITE_P(PoseRates, CrtkRates, ::testing::Values(100.0, 1000.0),
                         [](const ::testing::TestParamInfo<double>& param) {
                           return std::to_string(static_cast<int>(param.param)) + "Hz";
                         });

TEST_F(NodeTest, StoppingThePoseStreamZeroesTheWrenchWithin50ms) {
  if (kTsanBuild) GTEST_SKIP() << "a 50 ms deadline is not measurable under ThreadSanitizer";
  FakeDvrk dvrk(Dvrk(1000));
  StartNode("", /*watchdog_under_test=*/true);
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  dvrk.StopPoses();
  const double stopped = dvrk.LastPoseSent();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto after = dvrk.Wrenches(stopped);
  ASSERT_FALSE(after.empty());
  double first_zero = INFINITY;
  for (const auto& r : after)
    if (r.f.norm() == 0) {
      first_zero = r.t;
      break;
    }
  EXPECT_LT(first_zero - stopped, 0.050) << "the force outlived the pose stream";
  // One zero ends the stream: the MTM holds it, and hears nothing more during the fault.
  for (const auto& r : after) {
    EXPECT_LE(r.t, first_zero) << "a servo_cf after the fault's zero: " << r.f.transpose();
  }
  EXPECT_EQ(dvrk.AppliedForce().norm(), 0.0);
  EXPECT_TRUE(dvrk.WaitForState("fault", 5)) << dvrk.LastState();
  EXPECT_NE(dvrk.LastState().find("/PSM1/measured_cp"), std::string::npos) << dvrk.LastState();
  // The stream comes back: the force returns through the ramp, and the state is armed again.
  dvrk.StartPoses();
  ASSERT_TRUE(dvrk.WaitForState("armed", 10)) << dvrk.LastState();
  ExpectRestingForce(SteadyForce(&dvrk, 0.002), 0.002);
}

// Both arms (issue 20, point 4), against a fake dVRK with two teleoperated pairs: each pair's
// force is eq. 3.2 on its own tool's depth, sent to its own MTM through its own teleoperation; a
// pose stream that dies zeroes its own pair only, and the state names that pair; either master
// draws (the second takes the pointer with a squeeze of its gripper).
TEST_F(NodeTest, BothArmsEachFeelTheirOwnForceAndAFaultZeroesOnlyItsPair) {
  FakeDvrk::Options options = Dvrk(1000);
  options.second_pair = true;
  FakeDvrk dvrk(options);
  StartNode("arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2}]\n");
  DrawAndArm(&dvrk);
  dvrk.PlaceTool({0.01, 0.005, 0.09}, 1);  // PSM2 over the area too, 10 mm off
  const auto first = PushAndSettle(&dvrk, 0.002, 0);
  const auto second = PushAndSettle(&dvrk, 0.001, 1);
  ExpectRestingForce(second, 0.001);                            // MTML feels 1 N for PSM2's 1 mm
  ExpectRestingForce(SteadyForce(&dvrk, 0.002, 10, 0), 0.002);  // MTMR 2 N for PSM1's 2 mm
  EXPECT_GT(first.size(), 50u);
  EXPECT_NE(NodeLog().find("and MTML + PSM2: /MTML/measured_cp"), std::string::npos) << NodeLog();

  // PSM2's bridge dies: its pair's force ends with one zero, MTMR's goes on.
  dvrk.StopPoses(1);
  ASSERT_TRUE(dvrk.WaitForStateText("MTML + PSM2 has zero force: /PSM2/measured_cp: stale", 10))
      << dvrk.LastState();
  EXPECT_EQ(dvrk.LastState().rfind("fault", 0), 0u) << dvrk.LastState();
  EXPECT_NE(dvrk.LastState().find("the other pair's force goes on"), std::string::npos)
      << dvrk.LastState();
  const double faulted = FakeDvrk::Now();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(dvrk.AppliedForce(1).norm(), 0.0);
  EXPECT_TRUE(dvrk.WrenchesSentSince(faulted + 0.05, 1, 1).empty()) << "servo_cf to MTML";
  ExpectRestingForce(SteadyForce(&dvrk, 0.002, 10, 0), 0.002);
  // It comes back: armed, and MTML's force returns through the ramp.
  dvrk.StartPoses(1);
  ASSERT_TRUE(dvrk.WaitForState("armed", 10)) << dvrk.LastState();
  ExpectRestingForce(SteadyForce(&dvrk, 0.001, 10, 1), 0.001);

  // MTML draws a second area: the state counts two.
  dvrk.PlaceTool({0, 0, 0.09}, 0);
  dvrk.PlaceTool({0.01, 0.005, 0.09}, 1);
  dvrk.DrawRectangle(kU0, kV0, kU0 + 30, kV0 + 20, 1);
  ASSERT_TRUE(dvrk.WaitForStateText("[2]", 10)) << dvrk.LastState();
  EXPECT_EQ(dvrk.LastState().rfind("armed", 0), 0u) << dvrk.LastState();
}

// Every servo_cf takes the dVRK's MTM into effort mode and cancels a running move (the
// teleoperation's alignment): an idle node must leave the arm alone, and each stretch of force
// ends with exactly one zero wrench, which the MTM then holds.
TEST_F(NodeTest, AnIdleNodeSendsNoWrenchAndEachStretchEndsWithOneZero) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode();
  ASSERT_TRUE(dvrk.WaitForNode(kTsanBuild ? 60 : 20)) << NodeLog();
  const double idle_from = FakeDvrk::Now();
  std::this_thread::sleep_for(std::chrono::seconds(3));  // poses and clouds flowing, no area
  const std::size_t idle = dvrk.Wrenches(idle_from).size();
  std::printf("idle: %zu servo_cf in %.1f s\n", idle, FakeDvrk::Now() - idle_from);
  EXPECT_EQ(idle, 0u) << "servo_cf messages while nothing is armed";

  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  dvrk.TapPedal("camera");  // a double tap clears the area
  dvrk.TapPedal("camera");
  ASSERT_TRUE(dvrk.WaitForState("idle", 2)) << dvrk.LastState();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const double quiet_from = FakeDvrk::Now();
  const auto stretch = dvrk.Wrenches(idle_from);
  ASSERT_FALSE(stretch.empty());
  EXPECT_EQ(stretch.back().f.norm(), 0.0);  // the stream's last word
  std::this_thread::sleep_for(std::chrono::seconds(2));
  EXPECT_TRUE(dvrk.Wrenches(quiet_from).empty()) << "servo_cf after the area was cleared";
  EXPECT_EQ(dvrk.AppliedForce().norm(), 0.0);
}

// The MTM's CRTK operating state gates the wrench: a disabled (or unhomed) arm gets one zero and
// then nothing, the state says why, and the force returns when the arm is ENABLED again. The node
// drives the MTM directly here (through_teleop: false), so it turns the arm's gravity
// compensation on.
TEST_F(NodeTest, ADisabledMtmGetsNoWrenchAndTheStateSaysWhy) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode("through_teleop: false\n");
  DrawAndArm(&dvrk);
  EXPECT_TRUE(dvrk.GravityCompensation());
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  const double disabled_at = FakeDvrk::Now();
  dvrk.SetMtmState("DISABLED", true);
  ASSERT_TRUE(dvrk.WaitForStateText("/MTMR/operating_state: DISABLED", 5)) << dvrk.LastState();
  EXPECT_TRUE(dvrk.LastState().rfind("fault", 0) == 0) << dvrk.LastState();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto after = dvrk.Wrenches(disabled_at);
  ASSERT_FALSE(after.empty());
  EXPECT_EQ(after.back().f.norm(), 0.0) << "the last wrench to a disabled MTM must be zero";
  const double quiet_from = FakeDvrk::Now();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_TRUE(dvrk.Wrenches(quiet_from).empty()) << "servo_cf to a disabled MTM";
  EXPECT_LE(dvrk.RefusedWrenches(), after.size());

  dvrk.SetMtmState("ENABLED", false);  // homing: enabled, not homed yet
  ASSERT_TRUE(dvrk.WaitForStateText("not homed", 5)) << dvrk.LastState();
  dvrk.SetMtmState("ENABLED", true);
  ASSERT_TRUE(dvrk.WaitForState("armed", 5)) << dvrk.LastState();
  ExpectRestingForce(SteadyForce(&dvrk, 0.002), 0.002);
  EXPECT_GT(dvrk.AppliedForce().norm(), 1.9);
}

// Through the teleoperation (the default from dVRK 2.2 on) the wrench is gated on the pair
// following: the operator stopping the teleoperation gives one zero and then nothing, worded on
// the state, and the force returns when it follows again. The teleoperation owns the MTM's
// gravity compensation, so the node leaves it alone.
TEST_F(NodeTest, ThroughTeleopTheWrenchFlowsOnlyWhileThePairFollows) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode();
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  EXPECT_FALSE(dvrk.GravityCompensation());
  const double stopped_at = FakeDvrk::Now();
  dvrk.SetTeleopEnabled(false);  // the operator lifts the head: the pair stops following
  ASSERT_TRUE(dvrk.WaitForStateText("/MTMR_PSM1/following: not following", 5)) << dvrk.LastState();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto after = dvrk.Wrenches(stopped_at);
  ASSERT_FALSE(after.empty());
  EXPECT_EQ(after.back().f.norm(), 0.0);
  const double quiet_from = FakeDvrk::Now();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_TRUE(dvrk.Wrenches(quiet_from).empty()) << "servo_cf while not following";
  dvrk.PlaceTool({0, 0, 0.102});  // still 2 mm in when it follows again
  dvrk.SetTeleopEnabled(true);
  ASSERT_TRUE(dvrk.WaitForState("armed", 5)) << dvrk.LastState();
  ExpectRestingForce(SteadyForce(&dvrk, 0.002), 0.002);
}

// Drawing must not move the instrument: in pointer mode the node pauses the dVRK's teleoperation
// (it had heard it enabled), so the PSM stays put while the MTM draws and its jaws do not close
// with the gripper; the teleoperation is enabled again once the area is armed. The ablation,
// teleop_pause: false, shows what the pause prevents: the PSM follows the drawing hand and the
// jaws close.
TEST_F(NodeTest, PointerModePausesTheTeleoperationSoDrawingMovesNoInstrument) {
  for (const bool pause : {true, false}) {
    SCOPED_TRACE(pause ? "teleop_pause: true (default)" : "teleop_pause: false");
    FakeDvrk dvrk(Dvrk(1000));
    StartNode(pause ? "" : "teleop_pause: false\n");
    ASSERT_TRUE(dvrk.WaitForNode(kTsanBuild ? 60 : 20)) << NodeLog();
    dvrk.SetTeleopEnabled(true);  // the operator starts the teleoperation
    dvrk.PlaceTool({0, 0, 0.09});
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const Eigen::Vector3d before = dvrk.Tool();
    const double from = FakeDvrk::Now();
    dvrk.DrawRectangle(kU0, kV0, kU1, kV1);
    // Armed once the area is built and the teleoperation follows again (a loaded machine has
    // been seen to take more than 5 s here once: the wait is generous, a hang still fails).
    ASSERT_TRUE(dvrk.WaitForState("armed", 20)) << dvrk.LastState() << "\n" << NodeLog();
    const double excursion = dvrk.ToolExcursion(before, from);
    std::printf("teleop_pause %s: the PSM moved up to %.1f mm while drawing, %d jaw closings\n",
                pause ? "on" : "off", 1e3 * excursion, dvrk.JawClosings());
    if (pause) {
      // The jaws: the gripper closes 0.2 s after the pedal, long after the pause. The PSM: the
      // hand starts moving as soon as the state says drawing, and the pause (another topic)
      // reaches the fake a transport's delay apart, so a few ticks of following are possible:
      // up to 2 mm, against 19 mm without the pause (not bounded under ThreadSanitizer, where
      // that delay is tens of milliseconds).
      EXPECT_EQ(dvrk.JawClosings(), 0);
      if (!kTsanBuild) {
        EXPECT_LT(excursion, 0.002);
      }
      for (int i = 0; i < 100 && dvrk.TeleopRequests().size() < 2; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      EXPECT_EQ(dvrk.TeleopRequests(), (std::vector<bool>{false, true}));
      EXPECT_TRUE(dvrk.TeleopEnabled());
      // Following again, from where the PSM stood.
      const Eigen::Vector3d armed = dvrk.Tool();
      dvrk.MoveMtm(dvrk.Mtm() + Eigen::Vector3d(0.01, 0, 0), 0.05);
      EXPECT_NEAR((dvrk.Tool() - armed).norm(), 0.002, 1e-6);
    } else {
      EXPECT_GT(excursion, 0.005);
      EXPECT_EQ(dvrk.JawClosings(), 1);
      EXPECT_TRUE(dvrk.TeleopRequests().empty());
    }
    node_.reset();
  }
}

TEST_F(NodeTest, SigtermLeavesAZeroWrenchAsTheLastMessage) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode();
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.003), 0.003);
  EXPECT_EQ(node_->Stop(SIGTERM, 10), 0) << NodeLog();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto all = dvrk.Wrenches();
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.back().f.norm(), 0.0);
  EXPECT_GT(MaxForce(all), 2.9);  // the force was there until the end
}

// SIGKILL cannot be caught: killed, keepout_node leaves the dVRK holding its last wrench. With
// keepout_guard relaying the stream (guard: true), the MTM gets a zero wrench within 20 ms of
// the last good one. The ablation, the same kill without the guard, leaves the force standing.
// The area is drawn in the camera frame of one instant: a camera that moves (the ECM, by the
// camera pedal or otherwise) would carry the area off the anatomy. keepout does not follow the
// camera yet, so the area is cleared, the force goes to zero, and the state says why.
// Without following the camera (frames.track_camera: false), the area is drawn in the camera
// frame of one instant: a camera that moves clears it, and so does the camera pedal.
TEST_F(NodeTest, MovingACameraThatIsNotFollowedClearsTheArea) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode("frames: {psm_in_camera: true, track_camera: false}\n");
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  dvrk.MoveEcm({0, 0, 0.003});  // 3 mm along the camera's axis
  ASSERT_TRUE(dvrk.WaitForState("idle", 5)) << dvrk.LastState();
  EXPECT_NE(dvrk.LastState().find("the camera moved 3.00 mm"), std::string::npos)
      << dvrk.LastState();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(dvrk.AppliedForce().norm(), 0.0);
  ASSERT_FALSE(dvrk.Wrenches().empty());
  EXPECT_EQ(dvrk.Wrenches().back().f.norm(), 0.0);
  // Drawn again where the camera now is, then the camera pedal (which moves the ECM): cleared at
  // its first press.
  dvrk.PlaceTool({0, 0, 0.09});  // 10 mm in front of the plane
  dvrk.DrawRectangle(kU0, kV0, kU1, kV1);
  ASSERT_TRUE(dvrk.WaitForState("armed", 5)) << dvrk.LastState() << "\n" << NodeLog();
  dvrk.TapPedal("camera");
  ASSERT_TRUE(dvrk.WaitForState("idle", 5)) << dvrk.LastState();
  EXPECT_NE(dvrk.LastState().find("the camera pedal moves the camera"), std::string::npos)
      << dvrk.LastState();
}

// The ECM's motion in the two tests below: 4 mm along its view and a 6 degree pan about its own
// y axis, over half a second, with the tool held 2 mm deep in the patient.
const Eigen::Vector3d kEcmShift(0, 0, 0.004);
const Eigen::AngleAxisd kEcmPan(6 * M_PI / 180, Eigen::Vector3d::UnitY());

// What the surgeon should feel once the camera has moved: eq. 3.2's 2 N along the tissue's
// normal (-z in the patient frame), seen from the moved camera (R_CW) and turned onto the master
// (R_MC = diag(-1, -1, 1)).
Eigen::Vector3d FollowedForce(const FakeDvrk& dvrk) {
  const Eigen::Matrix3d R_MC = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  return R_MC * (dvrk.Ecm().linear().transpose() * Eigen::Vector3d(0, 0, -kKp * 0.002));
}

// The wrenches of the last 100 ms once at least 90 % of them are within 0.05 N of `expected`
// (or after `timeout_s`): the settled force.
std::vector<WrenchRecord> SettledAt(FakeDvrk* dvrk, const Eigen::Vector3d& expected,
                                    double timeout_s = 10) {
  std::vector<WrenchRecord> window;
  for (const double until = FakeDvrk::Now() + timeout_s; FakeDvrk::Now() < until;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    window = dvrk->Wrenches(FakeDvrk::Now() - 0.1);
    std::size_t near = 0;
    for (const auto& r : window) near += (r.f - expected).norm() <= 0.05;
    if (window.size() > 50 && static_cast<double>(near) >= 0.9 * static_cast<double>(window.size()))
      break;
  }
  return window;
}

std::size_t NearlyAt(const std::vector<WrenchRecord>& w, const Eigen::Vector3d& expected) {
  std::size_t near = 0;
  for (const auto& r : w) near += (r.f - expected).norm() <= 0.05;
  return near;
}

// A dVRK with its SUJ (PSM poses in the moving ECM tip's frame) and the ECM's pose: the area
// follows the camera (frames.track_camera, on by default with psm_in_camera). The camera pedal
// leaves it armed, the ECM pans and moves in, and the surgeon feels the same wall on the same
// tissue: the law's force along the tissue's normal as the moved camera sees it.
TEST_F(NodeTest, AFollowedCameraKeepsTheAreaOnTheAnatomy) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode();
  DrawAndArm(&dvrk);
  EXPECT_NE(dvrk.LastState().find("follows the camera"), std::string::npos) << dvrk.LastState();
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  dvrk.TapPedal("camera");  // the surgeon takes the camera: the area stays
  dvrk.MoveEcm(kEcmShift, kEcmPan, 0.5);
  const Eigen::Vector3d expected = FollowedForce(dvrk);
  ASSERT_GT(std::abs(expected.x()), 0.2) << "the pan should turn the force sideways";
  const auto settled = SettledAt(&dvrk, expected);
  ASSERT_GT(settled.size(), 50u);
  EXPECT_GE(static_cast<double>(NearlyAt(settled, expected)),
            0.9 * static_cast<double>(settled.size()))
      << "expected " << expected.transpose() << ", last " << settled.back().f.transpose();
  // Armed (a late pose under load may show a passing fault; a cleared area would give no force).
  EXPECT_TRUE(dvrk.WaitForState("armed", 5)) << dvrk.LastState();
  // A new area drawn on the moved camera's cloud (the plane as it now sees it) is placed by
  // that camera's pose: the same wall on the same tissue.
  dvrk.DrawRectangle(kU0, kV0, kU1, kV1);
  ASSERT_TRUE(dvrk.WaitForState("armed", 5)) << dvrk.LastState() << "\n" << NodeLog();
  EXPECT_NE(dvrk.LastState().find("follows the camera"), std::string::npos) << dvrk.LastState();
  const auto again = SettledAt(&dvrk, expected);
  EXPECT_GE(static_cast<double>(NearlyAt(again, expected)),
            0.9 * static_cast<double>(again.size()));
}

// The ablation: the same motion with the area left in the camera frame (frames.track_camera:
// false, and the camera's motion allowed to leave it armed) no longer gives the tissue's force.
TEST_F(NodeTest, WithoutFollowingTheCameraTheSameMotionLosesTheWall) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode(
      "frames: {psm_in_camera: true, track_camera: false}\n"
      "pointer: {camera_pedal_clears: false, camera_motion_m: 1, camera_motion_deg: 90}\n");
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  dvrk.MoveEcm(kEcmShift, kEcmPan, 0.5);
  const Eigen::Vector3d expected = FollowedForce(dvrk);
  // Waits for the moved poses to reach the MTM's force (a loaded machine delivers them late).
  for (const double until = FakeDvrk::Now() + 10;
       FakeDvrk::Now() < until && dvrk.AppliedForce().norm() >= 0.5 * expected.norm();)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto after = dvrk.Wrenches(FakeDvrk::Now() - 0.2);
  EXPECT_EQ(NearlyAt(after, expected), 0u);
  EXPECT_LT(dvrk.AppliedForce().norm(), 0.5 * expected.norm())
      << "the tool is still 2 mm inside the tissue, but the wall moved with the camera";
}

// A first session's rehearsal: with dry_run the node computes everything and publishes the
// would-be wrench on /keepout/wrench_preview; the MTM receives no servo_cf, no gravity
// compensation, nothing.
TEST_F(NodeTest, ADryRunPreviewsTheWrenchAndSendsTheMtmNothing) {
  FakeDvrk dvrk(Dvrk(1000));
  std::mutex mutex;
  std::vector<WrenchRecord> preview;
  ros::NodeHandle nh;
  const ros::Subscriber sub = nh.subscribe<geometry_msgs::WrenchStamped>(
      "/keepout/wrench_preview", 4000, [&](const geometry_msgs::WrenchStampedConstPtr& w) {
        const std::lock_guard<std::mutex> lock(mutex);
        preview.push_back({FakeDvrk::Now(),
                           {w->wrench.force.x, w->wrench.force.y, w->wrench.force.z},
                           w->header.stamp.toSec()});
      });
  StartNode("dry_run: true\nthrough_teleop: false\n");  // direct: gravity compensation is due
  DrawAndArm(&dvrk, /*wrench_to_mtm=*/false);
  EXPECT_NE(dvrk.LastState().find("[dry run: the wrench goes to /keepout/wrench_preview"),
            std::string::npos)
      << dvrk.LastState();
  const double from = FakeDvrk::Now();
  PushAndHold(&dvrk, 0.002, 0.6);
  std::vector<WrenchRecord> seen;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    for (const auto& r : preview)
      if (r.t >= from) seen.push_back(r);
  }
  // The last half of the hold is the law's resting force.
  ASSERT_GT(seen.size(), 100u);
  const std::vector<WrenchRecord> rest(seen.end() - 100, seen.end());
  ExpectRestingForce(rest, 0.002);
  EXPECT_TRUE(dvrk.Wrenches().empty()) << dvrk.Wrenches().size() << " servo_cf reached the MTM";
  EXPECT_EQ(dvrk.AppliedForce().norm(), 0.0);
  EXPECT_FALSE(dvrk.GravityCompensation());
}

TEST_F(NodeTest, TheGuardZeroesTheMtmWhenTheNodeIsKilled) {
  // Under ThreadSanitizer the node's 1 kHz stream reaches the guard in bursts with gaps beyond
  // its 10 ms: the guard rightly zeroes and holds back, which says nothing about the kill.
  if (kTsanBuild) GTEST_SKIP() << "a 10 ms silence is not measurable under ThreadSanitizer";
  for (const bool guarded : {true, false}) {
    SCOPED_TRACE(guarded ? "with keepout_guard" : "without keepout_guard");
    FakeDvrk dvrk(Dvrk(1000));
    std::unique_ptr<Child> guard;
    if (guarded) {
      guard = std::make_unique<Child>(
          std::vector<std::string>{GuardBinary(), "--config", Config("guard: true\n")},
          world_.dir() / "guard.log");
    }
    StartNode(guarded ? "guard: true\n" : "");
    DrawAndArm(&dvrk);
    ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
    const double killed = FakeDvrk::Now();
    ASSERT_NE(node_->Stop(SIGKILL, 5), -1);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const auto all = dvrk.Wrenches(killed - 0.1);
    ASSERT_FALSE(all.empty());
    if (!guarded) {
      EXPECT_GT(dvrk.AppliedForce().norm(), 1.9) << "the force stands after a SIGKILL";
      continue;
    }
    const ZeroDelay delay = ZeroAfterLastGood(all);
    std::printf("guard: zero wrench %.1f ms after the last good one (SIGKILL; %.1f ms received)\n",
                1e3 * delay.stamped_s, 1e3 * delay.received_s);
    EXPECT_EQ(dvrk.AppliedForce().norm(), 0.0);
    ASSERT_TRUE(std::isfinite(delay.stamped_s));
    // Published within 20 ms (the stamps: the fake's own receipt may lag on a busy machine).
    EXPECT_LT(delay.stamped_s, 0.020);
    EXPECT_EQ(guard->Stop(SIGINT, 10), 0);
    node_.reset();
  }
}

TEST_F(NodeTest, Dvrk1ProfileThroughItsConfigFile) {
  FakeDvrk dvrk(Dvrk(1000, true));
  StartNode(ReadFile(ConfigDir() + "/dvrk1.yaml"));
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
}

// dVRK 2.4: the console's /console/{clutch,camera} and a raw pointer pedal (dvrk_system -K).
TEST_F(NodeTest, Dvrk24ProfileThroughItsConfigFile) {
  FakeDvrk dvrk(Dvrk24());
  StartNode(ReadFile(ConfigDir() + "/dvrk24.yaml"));
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  // A double tap of the console's camera pedal clears the area.
  dvrk.TapPedal("camera");
  dvrk.TapPedal("camera");
  EXPECT_TRUE(dvrk.WaitForState("idle", 5)) << dvrk.LastState();
}

// Pedals speak only when pressed, so their silence means nothing; a pedal topic that nobody
// publishes (dVRK 2.4 started without -K, or a misspelt name) is named on the state instead.
TEST_F(NodeTest, APedalNobodyPublishesIsNamedOnTheState) {
  FakeDvrk dvrk(Dvrk24());
  StartNode("profile: dvrk24\ntopics: {coag: /IO/IO1/coagg}\n");
  ASSERT_TRUE(
      dvrk.WaitForStateText("no publisher for 2 s: /IO/IO1/coagg (a pedal", kTsanBuild ? 60 : 15))
      << dvrk.LastState() << "\n"
      << NodeLog();
  EXPECT_EQ(dvrk.LastState().find("/console/clutch"), std::string::npos) << dvrk.LastState();
  EXPECT_NE(NodeLog().find("no publisher for 2 s: /IO/IO1/coagg"), std::string::npos);
}

TEST_F(NodeTest, StereoImagesInThroughKeepoutsStereoPipeline) {
  FakeDvrk::Options options = Dvrk(1000);
  options.stereo = true;
  FakeDvrk dvrk(options);
  StartNode("input: stereo\nstereo: {num_disparities: 64, block_size: 5}\n");
  DrawAndArm(&dvrk);
  // The matched plane stands where the rendered one is: 30 px of disparity, so a tenth of a pixel
  // is 0.33 mm of depth.
  const auto w = PushAndSettle(&dvrk, 0.0025);
  ASSERT_GT(w.size(), 50u);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& r : w) mean += r.f / static_cast<double>(w.size());
  std::printf("stereo input: mean wrench (%.3f, %.3f, %.3f) N at 2.5 mm (closed form 2.5 N)\n",
              mean.x(), mean.y(), mean.z());
  for (const auto& r : w) {
    EXPECT_NEAR(r.f.z(), -2.5, 0.5);
    EXPECT_NEAR(r.f.head<2>().norm(), 0, 0.25);
  }
}

TEST_F(NodeTest, ABadConfigIsRefusedWithTheKeyNamed) {
  StartNode("pointer:\n  double_tap_s: quick\n");
  int status = -1;
  for (int i = 0; i < 100 && status == -1; ++i) status = node_->Stop(0, 0.1);
  EXPECT_EQ(status, 2);
  EXPECT_NE(NodeLog().find("pointer.double_tap_s: expected a number, got 'quick'"),
            std::string::npos)
      << NodeLog();
}

// Identity frames on a real dVRK would put the tool in the wrong place: a config that names no
// PSM-to-camera transform stops the node, and the message says how to obtain one.
TEST_F(NodeTest, TheNodeRefusesToStartWithoutFrames) {
  StartNode("frames: {motion_scale: 0.2}\n");
  int status = -1;
  for (int i = 0; i < 100 && status == -1; ++i) status = node_->Stop(0, 0.1);
  EXPECT_EQ(status, 2);
  const std::string log = NodeLog();
  EXPECT_NE(log.find("frames: no PSM-to-camera transform"), std::string::npos) << log;
  EXPECT_NE(log.find("camera_registration.py"), std::string::npos) << log;
}

// On the real console the hand moves in HRSV (x to the operator's left) and the PSM is reported
// in the dVRK's camera frame (x and y negated): an area drawn off the image's centre must land
// there, under the tool the hand brought to it, and not at its mirror image. The fake states
// both conventions itself (MtmForPixel, HandToCamera, the published PSM pose).
TEST_F(NodeTest, AnAreaDrawnLeftOfCentreIsLeftOfCentre) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode();
  ASSERT_TRUE(dvrk.WaitForNode(kTsanBuild ? 60 : 20)) << NodeLog();
  // Pixel (30, 60) is 49.5 px left of the principal point: x = -49.5 / 150 x 0.1 m at the plane.
  const double x_left = -49.5 / FakeDvrk::kF * 0.1;
  dvrk.PlaceTool({x_left, 0, 0.09});
  dvrk.DrawRectangle(10, 30, 50, 90);  // u 10..50 of 160: the image's left quarter
  ASSERT_TRUE(dvrk.WaitForState("armed", 5)) << dvrk.LastState() << "\n" << NodeLog();
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  // Back out, then over to the mirror image (u 130): no area there, no force.
  PushAndHold(&dvrk, -0.01, 0.3);
  dvrk.PlaceTool({-x_left, 0, dvrk.Tool().z()});
  const double from = FakeDvrk::Now();
  PushAndHold(&dvrk, 0.002, 0.4);
  const auto here = dvrk.WrenchesSentSince(from);
  EXPECT_EQ(MaxForce(here), 0.0) << Strongest(here, from) << "\n" << dvrk.LastState();
}

// Several areas (issue 20, point 3): a second lasso adds an area instead of replacing the first;
// the tool is held out of each, and free between them; the state lists both; RViz gets each
// area's points and outline as markers of their own (ids 0 and 1).
TEST_F(NodeTest, TwoAreasEachHoldTheToolOutAndEachHasItsMarkers) {
  FakeDvrk dvrk(Dvrk(1000));
  std::mutex mutex;
  std::map<std::pair<std::string, int>, std::size_t> shown;  // (ns, id) -> points, while added
  ros::NodeHandle nh;
  const ros::Subscriber markers = nh.subscribe<visualization_msgs::Marker>(
      "/keepout/volume", 100, [&](const visualization_msgs::Marker::ConstPtr& m) {
        const std::lock_guard<std::mutex> lock(mutex);
        if (m->action == visualization_msgs::Marker::ADD)
          shown[{m->ns, m->id}] = m->points.size();
        else
          shown.erase({m->ns, m->id});
      });
  StartNode();
  ASSERT_TRUE(dvrk.WaitForNode(kTsanBuild ? 60 : 20)) << NodeLog();
  const double x_left = -49.5 / FakeDvrk::kF * 0.1;  // pixel 30 of 160, at the plane
  dvrk.PlaceTool({x_left, 0, 0.09});
  dvrk.DrawRectangle(10, 30, 50, 90);  // the image's left quarter
  ASSERT_TRUE(dvrk.WaitForState("armed", 5)) << dvrk.LastState() << "\n" << NodeLog();
  dvrk.DrawRectangle(110, 30, 150, 90);  // and its right quarter
  ASSERT_TRUE(dvrk.WaitForStateText("safety area 2 armed: 2 safety areas: [1] ", 5))
      << dvrk.LastState() << "\n"
      << NodeLog();
  EXPECT_NE(dvrk.LastState().find(" [2] "), std::string::npos) << dvrk.LastState();
  // The left area holds the tool out, as it did alone.
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  // Over to the right quarter (pixel 130): the second area holds it out too.
  PushAndHold(&dvrk, -0.01, 0.3);
  dvrk.PlaceTool({-x_left, 0, dvrk.Tool().z()});
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  // Between them (pixel 80): nothing to keep out.
  PushAndHold(&dvrk, -0.01, 0.3);
  dvrk.PlaceTool({0, 0, dvrk.Tool().z()});
  const double from = FakeDvrk::Now();
  PushAndHold(&dvrk, 0.002, 0.4);
  const auto here = dvrk.WrenchesSentSince(from);
  EXPECT_EQ(MaxForce(here), 0.0) << Strongest(here, from) << "\n" << dvrk.LastState();
  // Each area's two markers (at marker_rate_hz: wait for a round).
  bool all = false;
  for (const double until = FakeDvrk::Now() + 5; !all && FakeDvrk::Now() < until;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const std::lock_guard<std::mutex> lock(mutex);
    all = shown.size() == 4;
    for (const auto& [key, points] : shown) all &= key.second <= 1 && points >= 4;
  }
  const std::lock_guard<std::mutex> lock(mutex);
  EXPECT_TRUE(all) << shown.size() << " markers";
  EXPECT_TRUE(shown.count({"keepout_safety_area", 1}) &&
              shown.count({"keepout_safety_area_outline", 1}));
}

// The ablation of the test above: with one area at a time (pointer.max_areas: 1, the console
// before several areas) the second lasso replaces the first, and the left quarter no longer
// holds the tool out: the union is what protects both.
TEST_F(NodeTest, WithOneAreaAtATimeTheSecondLassoReplacesTheFirst) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode("pointer: {max_areas: 1}\n");
  ASSERT_TRUE(dvrk.WaitForNode(kTsanBuild ? 60 : 20)) << NodeLog();
  const double x_left = -49.5 / FakeDvrk::kF * 0.1;
  dvrk.PlaceTool({x_left, 0, 0.09});
  dvrk.DrawRectangle(10, 30, 50, 90);
  ASSERT_TRUE(dvrk.WaitForState("armed", 5)) << dvrk.LastState() << "\n" << NodeLog();
  dvrk.DrawRectangle(110, 30, 150, 90);
  // (DrawRectangle saw "drawing" before it traced: the next "armed" is the second area's.)
  ASSERT_TRUE(dvrk.WaitForState("armed", 5)) << dvrk.LastState() << "\n" << NodeLog();
  EXPECT_EQ(dvrk.LastState().find("2 safety areas"), std::string::npos) << dvrk.LastState();
  const double from = FakeDvrk::Now();
  PushAndHold(&dvrk, 0.002, 0.4);
  const auto here = dvrk.WrenchesSentSince(from);
  EXPECT_EQ(MaxForce(here), 0.0) << Strongest(here, from) << "\n" << dvrk.LastState();
}

// Following the tissue (issue 20, point 2) end to end: the node gets the cloud and its left
// image; the area drawn on the plane's texture follows the tissue as it slides 10 mm along the
// plane (15 px in the image) and holds the tool out where the tissue went: 3 mm past the drawn
// area's right edge, still 7 mm inside the moved one. The ablation, the same slide with the
// area frozen (follow_tissue off), leaves that tool free.
class FollowTest : public NodeTest {
 protected:
  // Draws the usual rectangle, slides the tissue 10 mm to the image's right, and brings the tool
  // over pixel (kU1 + 4.5, 60), 10 mm in front of the plane.
  // With `camera_move`, the ECM first moves across the plane (8 mm right, 2 mm down) over 0.5 s:
  // an area placed by the camera frame instead of the patient one would then be 8 mm off, and
  // the tool 1 mm beyond its edge.
  void DrawSlideAndPlace(FakeDvrk* dvrk, bool camera_move = false) {
    DrawAndArm(dvrk);
    ASSERT_EQ(dvrk->LastState().rfind("armed", 0), 0u) << dvrk->LastState() << "\n" << NodeLog();
    if (camera_move)
      dvrk->MoveEcm({0.008, 0.002, 0}, Eigen::AngleAxisd(0, Eigen::Vector3d::UnitZ()), 0.5);
    dvrk->SlideTissue({0.01, 0}, 1.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // five frames more
    const double x = (kU1 + 4.5 - (FakeDvrk::kWidth - 1) / 2.0) / FakeDvrk::kF * 0.1;
    dvrk->PlaceTool({x, 0, 0.09});
  }
  static FakeDvrk::Options WithLeftImage() {
    FakeDvrk::Options o = Dvrk(1000);
    o.left_image = true;
    return o;
  }
};

TEST_F(FollowTest, TheAreaGoesWhereTheTissueSlidesAndHoldsTheToolOutThere) {
  FakeDvrk dvrk(WithLeftImage());
  StartNode(
      "tracker: {follow_tissue: true}\ntopics: {left_image: /stereo/left/image_rect}\n"
      "frames: {psm_in_camera: true, track_camera: false}\n");
  DrawSlideAndPlace(&dvrk);
  EXPECT_EQ(dvrk.LastState().find(" lost"), std::string::npos) << dvrk.LastState();
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  node_->Stop(SIGINT, 10);
  const std::string log = NodeLog();
  EXPECT_NE(log.find("keepout: following the tissue: "), std::string::npos) << log;
  EXPECT_NE(log.find("frame to live volume p50"), std::string::npos) << log;
}

TEST_F(FollowTest, AFrozenAreaStaysWhereItWasDrawnAndTheToolThereIsFree) {
  FakeDvrk dvrk(WithLeftImage());
  StartNode(
      "topics: {left_image: /stereo/left/image_rect}\n"
      "frames: {psm_in_camera: true, track_camera: false}\n");
  DrawSlideAndPlace(&dvrk);
  const double from = FakeDvrk::Now();
  PushAndHold(&dvrk, 0.002, 0.4);
  const auto here = dvrk.WrenchesSentSince(from);
  EXPECT_GT(here.size(), 50u);  // the wrench stream runs (the area is armed), with no force
  EXPECT_EQ(MaxForce(here), 0.0) << Strongest(here, from) << "\n" << dvrk.LastState();
}

// Following the tissue and the camera at once (an SUJ: the PSM in the ECM tip's frame): the ECM
// moves across the plane, then the tissue slides 10 mm. The area, tracked in the moved camera's
// images and placed in the patient frame by each frame's camera pose, goes with the tissue and
// holds the tool out 7 mm inside its moved edge; frozen in the patient frame (the ablation), it
// leaves that tool free.
TEST_F(FollowTest, WithTheCameraFollowedTooTheAreaGoesWithTheTissue) {
  FakeDvrk dvrk(WithLeftImage());
  StartNode(
      "tracker: {follow_tissue: true}\ntopics: {left_image: /stereo/left/image_rect}\n"
      "frames: {psm_in_camera: true}\n");
  DrawSlideAndPlace(&dvrk, /*camera_move=*/true);
  EXPECT_EQ(dvrk.LastState().find(" lost"), std::string::npos) << dvrk.LastState();
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  node_->Stop(SIGINT, 10);
  const std::string log = NodeLog();
  EXPECT_NE(log.find("the area follows the camera"), std::string::npos) << log;
  EXPECT_NE(log.find("keepout: following the tissue: "), std::string::npos) << log;
}

TEST_F(FollowTest, WithTheCameraFollowedAFrozenAreaLeavesTheToolFree) {
  FakeDvrk dvrk(WithLeftImage());
  StartNode("topics: {left_image: /stereo/left/image_rect}\nframes: {psm_in_camera: true}\n");
  DrawSlideAndPlace(&dvrk, /*camera_move=*/true);
  ASSERT_EQ(dvrk.LastState().rfind("armed", 0), 0u) << dvrk.LastState();  // the camera moved
  const double from = FakeDvrk::Now();
  PushAndHold(&dvrk, 0.002, 0.4);
  const auto here = dvrk.WrenchesSentSince(from);
  EXPECT_GT(here.size(), 50u);
  EXPECT_EQ(MaxForce(here), 0.0) << Strongest(here, from) << "\n" << dvrk.LastState();
}

// The commonest set-up mistakes are silent in ROS: a message type that does not match the
// publisher's (roscpp never connects) and a misspelt topic. Each input that says nothing for 2 s
// is named on /keepout/state and in the log; the log gives the node's advertised URI.
TEST_F(NodeTest, SilentInputsAreNamedOnTheState) {
  FakeDvrk dvrk(Dvrk(1000));  // publishes PoseStamped
  StartNode("pose_type: TransformStamped\ntopics: {gripper: /MTMR/gripper/measured_jss}\n");
  ASSERT_TRUE(
      dvrk.WaitForStateText("silent for 2 s: /MTMR/measured_cp, /PSM1/measured_cp, "
                            "/MTMR/gripper/measured_jss, /ECM/measured_cp (check",
                            kTsanBuild ? 60 : 15))
      << dvrk.LastState() << "\n"
      << NodeLog();
  // The cloud does talk (its type matches): it is not in the silent list. (It may be named
  // elsewhere on the state: a cloud that arrives before the first camera_info is dropped and
  // counted.)
  const std::string state = dvrk.LastState();
  const std::size_t silent = state.find("[silent for 2 s:");
  ASSERT_NE(silent, std::string::npos) << state;
  EXPECT_EQ(state.substr(silent, state.find(']', silent) - silent).find("/stereo/points2"),
            std::string::npos)
      << state;
  // The node logs the line after it publishes the state: under a sanitizer, or on a loaded
  // machine, it can reach the log file after the state reached us.
  std::string log = NodeLog();
  for (const double until = FakeDvrk::Now() + (kTsanBuild ? 60 : 15);
       log.find("silent for 2 s: /MTMR/measured_cp") == std::string::npos &&
       FakeDvrk::Now() < until;
       log = NodeLog())
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_NE(log.find("keepout: advertised as http://"), std::string::npos) << log;
  EXPECT_NE(log.find("silent for 2 s: /MTMR/measured_cp"), std::string::npos) << log;
}

// A broken cloud stream (data shorter than its header says) is dropped, message by message, and
// counted on /keepout/state with the reason; the node stays up, and when the stream heals the
// area can be drawn and felt as usual.
TEST_F(NodeTest, BadCloudsAreDroppedAndCountedOnTheState) {
  FakeDvrk dvrk(Dvrk(1000));
  dvrk.SendBadClouds(true);
  StartNode();
  ASSERT_TRUE(dvrk.WaitForStateText("bytes of data", 20)) << dvrk.LastState() << "\n" << NodeLog();
  const std::string state = dvrk.LastState();
  EXPECT_NE(state.find("[dropped "), std::string::npos) << state;
  EXPECT_NE(state.find("/stereo/points2: PointCloud2:"), std::string::npos) << state;
  EXPECT_TRUE(node_->Running()) << NodeLog();
  dvrk.SendBadClouds(false);
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
}

// A bag recorded from a live session (rosbag record beside the node) replays, and reaches the
// same capped peak.
TEST_F(NodeTest, ABagRecordedFromALiveSessionReplaysToTheSamePeak) {
  if (kTsanBuild) GTEST_SKIP() << "millisecond timing is not measurable under ThreadSanitizer";
  FakeDvrk dvrk(Dvrk(1000));
  StartNode();
  const auto bag = world_.dir() / "session.bag";
  Child recorder(
      {"/usr/bin/python3", "/usr/bin/rosbag", "record", "--tcpnodelay", "-O", bag.string(),
       "/MTMR/measured_cp", "/MTMR/gripper/measured_js", "/footpedals/clutch", "/footpedals/coag",
       "/footpedals/camera", "/PSM1/measured_cp", "/stereo/points2", "/stereo/left/camera_info",
       "/MTMR_PSM1/following/mtm/body/servo_cf", "/ECM/measured_cp"},
      world_.dir() / "rosbag.log");
  ASSERT_TRUE(dvrk.WaitForSubscribers(2, 20)) << "rosbag record did not subscribe";
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  DrawAndArm(&dvrk);
  PushAndHold(&dvrk, 0.002, 0.4);
  PushAndHold(&dvrk, 0.005, 0.4);
  PushAndHold(&dvrk, -0.003, 0.3);  // out again, slowly: the force falls back to zero
  // `rosbag record` is a Python wrapper around the C++ recorder, and the bag is complete only
  // when that child has closed it (renamed from .bag.active). The SIGINT goes to the whole
  // process group, as a Ctrl-C would, and the test waits for the closed bag itself rather than
  // for the wrapper's exit (under AddressSanitizer the child can outlive it).
  const pid_t group = recorder.pid();
  kill(-group, SIGINT);
  EXPECT_EQ(recorder.Stop(SIGINT, 15), 0);
  for (int i = 0; i < 300 && !std::filesystem::exists(bag); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(std::filesystem::exists(bag)) << "no closed bag after 30 s";

  const auto csv = world_.dir() / "replay.csv";
  Child replay({KeepoutBinary(), "replay", "--bag", bag.string(), "--config", Config(""), "--out",
                csv.string()},
               world_.dir() / "replay.log");
  int status = -1;
  for (int i = 0; i < 600 && status == -1; ++i) status = replay.Stop(0, 0.1);
  ASSERT_EQ(status, 0);
  const std::vector<ReplayRow> rows = ReadReplayCsv(csv);
  ASSERT_GT(rows.size(), 1000u);

  rosbag::Bag recorded(bag.string());
  rosbag::View wrenches(recorded, rosbag::TopicQuery("/MTMR_PSM1/following/mtm/body/servo_cf"));
  std::vector<double> errors;
  double live_peak = 0, replay_peak = 0;
  std::size_t j = 0;
  for (const rosbag::MessageInstance& m : wrenches) {
    const auto w = m.instantiate<geometry_msgs::WrenchStamped>();
    const double t = m.getTime().toSec();
    if (t < rows.front().t || t > rows.back().t) continue;
    // The bag's times are rosbag's receipt times, which differ from the node's by the transport
    // (about a millisecond each way): compare with the replayed ticks within 2 ms.
    while (j < rows.size() && rows[j].t < t - 0.002) ++j;
    const Eigen::Vector3d live(w->wrench.force.x, w->wrench.force.y, w->wrench.force.z);
    double error = INFINITY;
    for (std::size_t k = j; k < rows.size() && rows[k].t <= t + 0.002; ++k) {
      error = std::min(error, (live - rows[k].f).norm());
      replay_peak = std::max(replay_peak, rows[k].f.norm());
    }
    errors.push_back(error);
    if (std::getenv("KEEPOUT_DEBUG_REPLAY") && error > 0.02)
      std::printf("t %.4f live %.4f %.4f %.4f err %.4f\n", t, live.x(), live.y(), live.z(), error);
    live_peak = std::max(live_peak, live.norm());
  }
  // The node streams only while the area is armed (about 1.5 s of this session).
  ASSERT_GT(errors.size(), 500u);
  std::sort(errors.begin(), errors.end());
  const double p99 = errors[errors.size() * 99 / 100];
  std::printf(
      "replay against live: %zu wrenches, median error %.4f N, p99 %.4f N, max %.4f N; "
      "peak %.3f N live, %.3f N replayed\n",
      errors.size(), errors[errors.size() / 2], p99, errors.back(), live_peak, replay_peak);
  EXPECT_GT(live_peak, 3.9);  // the 5 mm push reached the 4 N cap
  EXPECT_NEAR(replay_peak, live_peak, 0.02 * live_peak);
  // The errors are printed, not asserted: the replay sees each pose at the recorder's receipt
  // time, the node at its own, and how far those drift apart is the machine's load, not the
  // logic (the median was below 1 mN on a quiet machine; p99 0.024 N failed a 0.02 N bound on a
  // busy one). The logic's exact check is keepout_replay_test: a bag written with known stamps,
  // replayed tick for tick against the console and the controller run directly on its samples.
  // Here the point is that a bag the live node's session produced replays at all, with its area.
}

TEST_F(NodeTest, RoslaunchStartsTheNodeWithTheConfigOnTheParameterServer) {
  FakeDvrk dvrk(Dvrk(1000, true));
  const char* old_path = std::getenv("ROS_PACKAGE_PATH");
  const std::string path = RosPackageDir() + (old_path ? std::string(":") + old_path : "");
  setenv("ROS_PACKAGE_PATH", path.c_str(), 1);
  node_ = std::make_unique<Child>(
      std::vector<std::string>{"/usr/bin/python3", "/usr/bin/roslaunch", "keepout",
                               "keepout.launch",
                               "config:=" + Config(ReadFile(ConfigDir() + "/dvrk1.yaml"))},
      LogPath());
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  // roslaunch passes SIGINT on to the node: a zero wrench is the last word.
  EXPECT_EQ(node_->Stop(SIGINT, 20), 0) << NodeLog();
  ros::param::del("/keepout");  // the next test's node must not find this launch's settings
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_FALSE(dvrk.Wrenches().empty());
  EXPECT_EQ(dvrk.Wrenches().back().f.norm(), 0.0);
}

// The bring-up for a real console: bringup.launch runs the node from its config file and the
// guard beside it, with the endoscope's topics in a dvrk_video rig's namespace (the fake
// publishes its cloud under /jhu_daVinci, which the node's default /stereo/points2 reaches only
// through the launch's remap). The force reaches the MTM through the guard.
TEST_F(NodeTest, TheBringUpLaunchRunsTheNodeAndTheGuard) {
  FakeDvrk::Options options = Dvrk(1000);
  options.camera = "/jhu_daVinci";
  FakeDvrk dvrk(options);
  const char* old_path = std::getenv("ROS_PACKAGE_PATH");
  const std::string path = RosPackageDir() + (old_path ? std::string(":") + old_path : "");
  setenv("ROS_PACKAGE_PATH", path.c_str(), 1);
  node_ = std::make_unique<Child>(
      std::vector<std::string>{"/usr/bin/python3", "/usr/bin/roslaunch", "keepout",
                               "bringup.launch", "config:=" + Config("guard: true\n"),
                               "guard:=true", "camera:=/jhu_daVinci"},
      LogPath());
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndSettle(&dvrk, 0.002), 0.002);
  const std::string log = NodeLog();
  EXPECT_NE(log.find("keepout_guard"), std::string::npos) << log;
  EXPECT_NE(log.find("/keepout/guard/MTMR/servo_cf"), std::string::npos) << log;
  EXPECT_EQ(node_->Stop(SIGINT, 20), 0) << NodeLog();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_FALSE(dvrk.Wrenches().empty());
  EXPECT_EQ(dvrk.Wrenches().back().f.norm(), 0.0);
}

// ---- The task mode (issue 19): the virtual partial nephrectomy at the console, as the thesis
// ran its study (§4.1, its Fig. 4.4). The node builds the built-in scene; the test builds the
// same one (it is deterministic) to script the hand and to know the answers.

const NephrectomyTask& TaskScene() {
  static const NephrectomyTask task(MakeNephrectomyScene());
  return task;
}

// The node's virtual tool, as it reports it on /keepout/task/tool (camera frame), each pose
// stamped with the master pose it follows.
class VirtualTool {
 public:
  VirtualTool()
      : sub_(nh_.subscribe<geometry_msgs::PoseStamped>(
            "/keepout/task/tool", 100, [this](const geometry_msgs::PoseStampedConstPtr& m) {
              const std::lock_guard<std::mutex> lock(mutex_);
              stamp_ = m->header.stamp.toSec();
              tool_ = {m->pose.position.x, m->pose.position.y, m->pose.position.z};
            })) {}
  // The tool once the node has followed a master pose sent at or after wall time `since`.
  std::optional<Eigen::Vector3d> After(double since, double timeout_s = 20) {
    for (const double until = FakeDvrk::Now() + timeout_s; FakeDvrk::Now() < until;) {
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        if (stamp_ >= since) return tool_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return std::nullopt;
  }

 private:
  ros::NodeHandle nh_;
  std::mutex mutex_;
  double stamp_ = -1;
  Eigen::Vector3d tool_{0, 0, 0};
  ros::Subscriber sub_;
};

// One eye's overlay as the console's video feed gets it.
class Eye {
 public:
  explicit Eye(const std::string& topic)
      : sub_(nh_.subscribe<sensor_msgs::Image>(topic, 2,
                                               [this](const sensor_msgs::ImageConstPtr& m) {
                                                 const std::lock_guard<std::mutex> lock(mutex_);
                                                 last_ = m;
                                                 ++count_;
                                               })) {}
  int count() {
    const std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }
  // The first image rendered at or after wall time `since` (its stamp: the node stamps a frame
  // before it reads the console's state for it), nullptr on timeout. A loaded machine delivers
  // frames late: one that arrives after a moment can show the state before it.
  sensor_msgs::ImageConstPtr RenderedAfter(double since, double timeout_s = 30) {
    for (const double until = FakeDvrk::Now() + timeout_s; FakeDvrk::Now() < until;) {
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        if (last_ && last_->header.stamp.toSec() >= since) return last_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return nullptr;
  }

 private:
  ros::NodeHandle nh_;
  std::mutex mutex_;
  sensor_msgs::ImageConstPtr last_;
  int count_ = 0;
  ros::Subscriber sub_;
};

// The overlay's tint of the safety area: green far from the tool (ProximityColour).
bool Green(const sensor_msgs::Image& image, int u, int v) {
  if (u < 0 || v < 0 || u >= static_cast<int>(image.width) || v >= static_cast<int>(image.height))
    return false;
  const std::uint8_t* p =
      &image.data[static_cast<std::size_t>(v) * image.step + 3 * static_cast<std::size_t>(u)];
  return p[1] > p[2] + 30 && p[1] > p[0] + 30;
}

// Of the left eye's green pixels (where the scene has a surface), the share the right eye shows
// green at the same row, `shift` times the disparity f b / z to the left (z the scene's depth
// there): with shift 1, each point of the area where the right eye sees it.
double GreenInBothEyes(const sensor_msgs::Image& left, const sensor_msgs::Image& right,
                       double shift, int* left_green = nullptr) {
  const StereoRig& rig = TaskScene().rig();
  const PointCloud& cloud = TaskScene().left().cloud;
  int n = 0, both = 0;
  for (int v = 0; v < static_cast<int>(left.height); ++v)
    for (int u = 0; u < static_cast<int>(left.width); ++u) {
      const float z =
          cloud.points[static_cast<std::size_t>(v) * cloud.width + static_cast<std::size_t>(u)].z();
      if (!Green(left, u, v) || !std::isfinite(z)) continue;
      ++n;
      const double disparity = rig.left.fx * rig.baseline_m() / z;
      both += Green(right, static_cast<int>(std::lround(u - shift * disparity)), v);
    }
  if (left_green) *left_green = n;
  return n > 0 ? static_cast<double>(both) / n : 0;
}

class TaskTest : public NodeTest {
 protected:
  static constexpr double kScale = 0.2;  // frames.motion_scale's default
  // The node's teleoperation: the camera's motion is diag(-1, -1, 1) of the hand's (HRSV).
  static Eigen::Vector3d CameraToHand(const Eigen::Vector3d& v_C) {
    return {-v_C.x(), -v_C.y(), v_C.z()};
  }
  // Starts the node in its task mode with the trial's settings, and waits for it.
  void StartTask(FakeDvrk* dvrk, const std::string& trial) {
    csv_ = world_.dir() / (TestName() + ".csv");
    std::filesystem::remove(csv_);
    StartNode("task: nephrectomy\ntrial: {record: " + csv_.string() + ", " + trial + "}\n");
    ASSERT_TRUE(dvrk->WaitForTaskNode(kTsanBuild ? 60 : 20)) << NodeLog();
  }
  // Moves the virtual tool through `targets` by the teleoperation inverted: from the master now
  // and the tool once it has followed it, each target's master position is
  // M0 + R_MC (target - T0) / scale; `segment_s` a segment.
  void Trace(FakeDvrk* dvrk, VirtualTool* tool, const std::vector<Eigen::Vector3d>& targets,
             double segment_s) {
    const Eigen::Vector3d M0 = dvrk->Mtm();
    const std::optional<Eigen::Vector3d> T0 = tool->After(FakeDvrk::Now());
    ASSERT_TRUE(T0) << "no /keepout/task/tool\n" << NodeLog();
    for (const Eigen::Vector3d& target : targets)
      dvrk->MoveMtm(M0 + CameraToHand(target - *T0) / kScale, segment_s);
  }
  // The careful cut: over its first point 2 mm up, down with the gripper closed, round the
  // tumour one point a degree (370 of them: the cut closes), the gripper opened.
  void CutTheTumourOut(FakeDvrk* dvrk, VirtualTool* tool) {
    if (HasFatalFailure()) return;
    const double start = 3.14159265358979323846 / 2;
    const Eigen::Vector3d first = TumourCutPoint(TaskScene(), start);
    Trace(dvrk, tool, {first - 0.002 * first.normalized()}, 0.5);
    dvrk->SetGripper(0.1);
    std::vector<Eigen::Vector3d> cut;
    for (int deg = 0; deg <= 370; ++deg)
      cut.push_back(TumourCutPoint(TaskScene(), start + deg * 3.14159265358979323846 / 180));
    Trace(dvrk, tool, cut, 0.01);
    dvrk->SetGripper(0.6);
  }
  // The trials CSV once it has `rows` rows (empty on timeout).
  std::vector<TrialRow> WaitForRows(std::size_t rows, double timeout_s = 20) {
    for (const double until = FakeDvrk::Now() + timeout_s; FakeDvrk::Now() < until;) {
      if (std::filesystem::exists(csv_)) {
        std::vector<TrialRow> read = ReadTrialsCsv(csv_);
        if (read.size() >= rows) return read;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return {};
  }
  // Cuts the tumour out and returns the trial's row, checked: who and what, and a clean cut.
  std::optional<TrialRow> CutAndReadRow(FakeDvrk* dvrk, VirtualTool* tool, Modality modality,
                                        const std::string& participant, int repetition) {
    CutTheTumourOut(dvrk, tool);
    const std::vector<TrialRow> rows = WaitForRows(1);
    EXPECT_EQ(rows.size(), 1u) << NodeLog();
    if (rows.size() != 1) return std::nullopt;
    EXPECT_EQ(rows[0].modality, modality);
    EXPECT_EQ(rows[0].participant, participant);
    EXPECT_EQ(rows[0].repetition, repetition);
    ExpectCleanCut(rows[0]);
    return rows[0];
  }
  static void ExpectCleanCut(const TrialRow& row) {
    EXPECT_TRUE(row.completed);
    EXPECT_EQ(row.collisions, 0);
    EXPECT_EQ(row.collision_time_s, 0);
    EXPECT_EQ(row.source, "person");
    // The teleoperation is exact, so the cut is the aimed path: its closed form (½ Σ r² Δθ).
    const double expected = TumourCutHealthyRemovedPct(TaskScene());
    EXPECT_NEAR(row.healthy_removed_pct, expected, 0.05 * expected);
    EXPECT_GT(row.task_time_s, 0);
    EXPECT_LT(row.task_time_s, 120);
  }
  std::filesystem::path csv_;
};

// Unconstrained: no area, no pointer mode, no force; the master cuts the tumour out and the
// trial's row is appended with the study's metrics. The node drives the MTM directly (gravity
// compensation on) and never touches the dVRK's own teleoperation.
TEST_F(TaskTest, UnconstrainedTheMasterCutsTheTumourOutAndTheRowIsAppended) {
  FakeDvrk dvrk(Dvrk(1000));
  VirtualTool tool;
  StartTask(&dvrk, "participant: P3, modality: unconstrained, repetition: 2");
  if (HasFatalFailure()) return;
  // The pointer pedal does nothing in an unconstrained trial.
  dvrk.TapPedal("coag");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(dvrk.LastState().rfind("drawing", 0), std::string::npos) << dvrk.LastState();
  const double from = FakeDvrk::Now();
  ASSERT_TRUE(CutAndReadRow(&dvrk, &tool, Modality::kUnconstrained, "P3", 2));
  EXPECT_EQ(MaxForce(dvrk.Wrenches(from)), 0.0) << Strongest(dvrk.Wrenches(from), from);
  EXPECT_TRUE(dvrk.GravityCompensation());
  EXPECT_TRUE(dvrk.TeleopRequests().empty());
  const std::string log = NodeLog();
  EXPECT_NE(log.find("TASK MODE"), std::string::npos) << log;
  EXPECT_NE(log.find("trial done (unconstrained, participant P3, repetition 2)"), std::string::npos)
      << log;
}

// Constrained: the master draws the safety area round the arteries in pointer mode (the tool
// holds meanwhile), the clock starts when it is armed, the cut writes the row; both eyes show the
// area, the right one shifted by the stereo disparity; pressed into the artery the tool meets
// the constraint's force on the MTM.
TEST_F(TaskTest, ConstrainedTheMasterDrawsTheAreaCutsAndFeelsTheArtery) {
  FakeDvrk dvrk(Dvrk(1000));
  VirtualTool tool;
  Eye left("/keepout/overlay/left/image_raw"), right("/keepout/overlay/right/image_raw");
  StartTask(&dvrk, "participant: P7, modality: constrained");
  if (HasFatalFailure()) return;
  const std::optional<Eigen::Vector3d> start = tool.After(FakeDvrk::Now());
  ASSERT_TRUE(start) << NodeLog();
  const cv::Mat& object = TaskScene().left().object;
  dvrk.DrawOutline(ArteryOutline(object, 4.0, 1.0), object.cols, object.rows);
  ASSERT_TRUE(dvrk.WaitForState("armed", kTsanBuild ? 30 : 10)) << dvrk.LastState() << NodeLog();
  // The tool held while the master drew.
  const std::optional<Eigen::Vector3d> held = tool.After(FakeDvrk::Now());
  ASSERT_TRUE(held);
  EXPECT_LT((*held - *start).norm(), 1e-9);

  // Both eyes: 640 x 480, the area in green; the right eye sees each of its points shifted
  // left by the disparity f b / z (f = 700 px, b = 5 mm, z about 85 mm: about 41 px). Unshifted,
  // the two eyes' areas overlap much less (the arteries are about 28 px wide).
  const double armed = FakeDvrk::Now();
  const sensor_msgs::ImageConstPtr l = left.RenderedAfter(armed), r = right.RenderedAfter(armed);
  ASSERT_TRUE(l && r);
  EXPECT_EQ(l->width, 640u);
  EXPECT_EQ(l->height, 480u);
  EXPECT_EQ(r->width, 640u);
  EXPECT_EQ(r->height, 480u);
  int left_green = 0;
  const double shifted = GreenInBothEyes(*l, *r, 1.0, &left_green);
  const double unshifted = GreenInBothEyes(*l, *r, 0.0);
  EXPECT_GT(left_green, 5000);
  EXPECT_GE(shifted, 0.95);
  EXPECT_LT(unshifted, shifted - 0.1);
  std::printf(
      "the area in the eyes: %d green pixels on the left, %.1f %% of them green on the "
      "right at the disparity, %.1f %% without it\n",
      left_green, 100 * shifted, 100 * unshifted);

  const int images_before = left.count() + right.count();
  const double cut_from = FakeDvrk::Now();
  const std::optional<TrialRow> row = CutAndReadRow(&dvrk, &tool, Modality::kConstrained, "P7", 1);
  ASSERT_TRUE(row);
  // Measured, not asserted (a loaded machine is slower): the eyes' frame rate during the cut.
  std::printf("overlays during the cut: %.1f frames/s per eye\n",
              0.5 * (left.count() + right.count() - images_before) / (FakeDvrk::Now() - cut_from));
  std::printf(
      "constrained trial: %d collisions, %.2f %% healthy tissue removed (closed form "
      "%.2f %%), task time %.2f s\n",
      row->collisions, row->healthy_removed_pct, TumourCutHealthyRemovedPct(TaskScene()),
      row->task_time_s);

  // The trial is over; the tool pressed 1 mm into the artery nearest the tumour meets the force
  // on the MTM (eq. 3.2, within the cap), pushing it back out of the artery.
  const Eigen::Vector3d artery = ArteryPointNearTumour(TaskScene(), 0.001);
  Trace(&dvrk, &tool, {artery - 0.004 * artery.normalized(), artery}, 0.3);
  // Once the node has followed the master there (a loaded machine lags), for 300 ms.
  const std::optional<Eigen::Vector3d> there = tool.After(FakeDvrk::Now());
  ASSERT_TRUE(there) << NodeLog();
  EXPECT_LT((*there - artery).norm(), 1e-6);
  const double pressed = FakeDvrk::Now();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::vector<WrenchRecord> felt = dvrk.WrenchesSentSince(pressed);
  ASSERT_FALSE(felt.empty()) << NodeLog();
  EXPECT_GT(MaxForce(felt), 0.5) << Strongest(felt, pressed);
  EXPECT_LE(MaxForce(felt), kFMax + 1e-9);
  // Out of the artery: a step along the strongest force (in the camera frame) moves the jaws
  // away from its wall, by the scene's own geometry.
  const WrenchRecord strongest =
      *std::max_element(felt.begin(), felt.end(), [](const auto& a, const auto& b) {
        return a.f.norm() < b.f.norm();
      });
  const Eigen::Vector3d f_C = CameraToHand(strongest.f);  // diag(-1, -1, 1) is its own inverse
  ASSERT_GT(f_C.norm(), 0) << Strongest(felt, pressed);
  const TrialConfig trial;
  EXPECT_GT(TaskScene().ArteryClearance(artery + 2e-4 * f_C.normalized(), trial),
            TaskScene().ArteryClearance(artery, trial))
      << "the force " << f_C.transpose() << " N pushes the tool further in";
  std::printf("pressed 1 mm into the artery: %.2f N on the MTM\n", strongest.f.norm());
  EXPECT_TRUE(dvrk.TeleopRequests().empty());
}

// A lab runs one trial per launch: task.launch takes the trial's settings as arguments onto
// the parameter server, and the row says them.
TEST_F(TaskTest, TheTaskLaunchRunsATrialWithItsArguments) {
  FakeDvrk dvrk(Dvrk(1000));
  VirtualTool tool;
  csv_ = world_.dir() / (TestName() + ".csv");
  std::filesystem::remove(csv_);
  const char* old_path = std::getenv("ROS_PACKAGE_PATH");
  const std::string path = RosPackageDir() + (old_path ? std::string(":") + old_path : "");
  setenv("ROS_PACKAGE_PATH", path.c_str(), 1);
  node_ = std::make_unique<Child>(
      std::vector<std::string>{"/usr/bin/python3", "/usr/bin/roslaunch", "keepout", "task.launch",
                               "config:=" + Config(ReadFile(ConfigDir() + "/task.yaml")),
                               "participant:=P9", "modality:=unconstrained", "repetition:=3",
                               "order:=4", "record:=" + csv_.string()},
      LogPath());
  ASSERT_TRUE(dvrk.WaitForTaskNode(kTsanBuild ? 60 : 30)) << NodeLog();
  const std::optional<TrialRow> row =
      CutAndReadRow(&dvrk, &tool, Modality::kUnconstrained, "P9", 3);
  ASSERT_TRUE(row);
  EXPECT_EQ(row->order, 4);
  EXPECT_EQ(node_->Stop(SIGINT, 20), 0) << NodeLog();
  ros::param::del("/keepout");  // the next test's node must not find this launch's settings
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
}

}  // namespace
}  // namespace keepout::ros_node::testing
