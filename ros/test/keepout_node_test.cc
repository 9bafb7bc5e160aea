// keepout_node against a fake dVRK, through a real rosmaster on a free loopback port.

#include <signal.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "ros/test/ros_harness.h"
#include <geometry_msgs/WrenchStamped.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

namespace keepout::ros_node::testing {
namespace {

constexpr double kKp = 1000, kFMax = 4;

FakeDvrk::Options Dvrk(double rate_hz, bool dvrk1 = false) {
  FakeDvrk::Options o;
  o.rate_hz = rate_hz;
  o.dvrk1 = dvrk1;
  return o;
}

// The rectangle the surgeon draws (pixels of the 160 x 120 image) and a tool inside it.
constexpr double kU0 = 40, kV0 = 30, kU1 = 120, kV1 = 90;

double MaxForce(const std::vector<WrenchRecord>& w) {
  double m = 0;
  for (const auto& r : w) m = std::max(m, r.f.norm());
  return m;
}

class NodeTest : public ::testing::Test {
 protected:
  void StartNode(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv = {NodeBinary()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    node_ = std::make_unique<Child>(argv, LogPath());
  }
  std::string NodeLog() {
    std::ifstream in(LogPath());
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  // Draws the area with the tool 10 mm in front of the plane, and waits for "armed".
  void DrawAndArm(FakeDvrk* dvrk) {
    ASSERT_TRUE(dvrk->WaitForNode(20)) << NodeLog();
    dvrk->PlaceTool({0, 0, 0.09});
    const double drawing_from = FakeDvrk::Now();
    dvrk->DrawRectangle(kU0, kV0, kU1, kV1);
    ASSERT_TRUE(dvrk->WaitForState("armed", 5)) << dvrk->LastState() << "\n" << NodeLog();
    EXPECT_EQ(MaxForce(dvrk->Wrenches(drawing_from)), 0.0);
  }
  // Pushes the tool `depth` into the plane over 0.2 s (the hand moves the MTM), holds it still for
  // `hold_s`, and returns the wrenches of the last half of the hold.
  std::vector<WrenchRecord> PushAndHold(FakeDvrk* dvrk, double depth, double hold_s,
                                        double scale = 0.2) {
    const double dz = (0.1 + depth - dvrk->Tool().z()) / scale;
    dvrk->MoveMtm(dvrk->Mtm() + Eigen::Vector3d(0, 0, dz), 0.2);
    std::this_thread::sleep_for(std::chrono::duration<double>(hold_s / 2));
    const double from = FakeDvrk::Now();
    std::this_thread::sleep_for(std::chrono::duration<double>(hold_s / 2));
    return dvrk->Wrenches(from);
  }

  std::filesystem::path LogPath() const {
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '_');
    return world_.dir() / (name + ".log");
  }

  RosWorld& world_ = RosWorld::Get();
  std::unique_ptr<Child> node_;
};

// Thesis eq. 3.2 at rest: f = min(kp e, f_max) along the plane's normal (towards the camera,
// -z in the camera frame; R_MC = identity, so the same in the MTM frame).
void ExpectRestingForce(const std::vector<WrenchRecord>& w, double depth) {
  ASSERT_GT(w.size(), 50u);
  const double expected = std::min(kKp * depth, kFMax);
  for (const auto& r : w) {
    EXPECT_NEAR(r.f.z(), -expected, 0.02 * expected + 0.02);
    EXPECT_NEAR(r.f.x(), 0, 0.02);
    EXPECT_NEAR(r.f.y(), 0, 0.02);
  }
}

class CrtkRates : public NodeTest, public ::testing::WithParamInterface<double> {};

TEST_P(CrtkRates, DrawTheAreaThenFeelTheForceLawAtTheLoopRate) {
  FakeDvrk dvrk(Dvrk(GetParam()));
  StartNode();
  DrawAndArm(&dvrk);
  EXPECT_NE(dvrk.LastState().find("points selected"), std::string::npos) << dvrk.LastState();

  const auto two_mm = PushAndHold(&dvrk, 0.002, 0.8);
  ExpectRestingForce(two_mm, 0.002);
  // Published at the loop's rate (1 kHz), not at the pose rate.
  const double span = two_mm.back().t - two_mm.front().t;
  EXPECT_GT(static_cast<double>(two_mm.size()) / span, 700) << two_mm.size() << " in " << span;

  const auto deep = PushAndHold(&dvrk, 0.006, 0.6);  // 6 N by the spring: capped at 4 N
  ExpectRestingForce(deep, 0.006);

  // Pointer mode again with the tool inside: the force is off while the pointer is in use.
  dvrk.TapPedal("coag");
  ASSERT_TRUE(dvrk.WaitForState("drawing", 2));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(MaxForce(dvrk.Wrenches(FakeDvrk::Now() - 0.02)), 0.0);
  dvrk.TapPedal("coag");  // leave pointer mode: the previous area comes back
  ASSERT_TRUE(dvrk.WaitForState("armed", 2)) << dvrk.LastState();
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  ExpectRestingForce(dvrk.Wrenches(FakeDvrk::Now() - 0.1), 0.006);

  // A double tap of the camera pedal clears the area: zero force.
  dvrk.TapPedal("camera");
  dvrk.TapPedal("camera");
  ASSERT_TRUE(dvrk.WaitForState("idle", 2)) << dvrk.LastState();
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_EQ(MaxForce(dvrk.Wrenches(FakeDvrk::Now() - 0.02)), 0.0);
}

INSTANTIATE_TEST_SUITE_P(PoseRates, CrtkRates, ::testing::Values(100.0, 1000.0),
                         [](const ::testing::TestParamInfo<double>& param) {
                           return std::to_string(static_cast<int>(param.param)) + "Hz";
                         });

TEST_F(NodeTest, StoppingThePoseStreamZeroesTheWrenchWithin50ms) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode();
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndHold(&dvrk, 0.002, 0.6), 0.002);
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
  for (const auto& r : after) {
    if (r.t > first_zero) {
      EXPECT_EQ(r.f.norm(), 0.0);
    }
  }
  EXPECT_TRUE(dvrk.WaitForState("fault", 1)) << dvrk.LastState();
  EXPECT_NE(dvrk.LastState().find("/PSM1/measured_cp"), std::string::npos) << dvrk.LastState();
  // The stream comes back: the force returns through the ramp, and the state is armed again.
  dvrk.StartPoses();
  ASSERT_TRUE(dvrk.WaitForState("armed", 2)) << dvrk.LastState();
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  ExpectRestingForce(dvrk.Wrenches(FakeDvrk::Now() - 0.1), 0.002);
}

TEST_F(NodeTest, SigtermLeavesAZeroWrenchAsTheLastMessage) {
  FakeDvrk dvrk(Dvrk(1000));
  StartNode();
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndHold(&dvrk, 0.003, 0.6), 0.003);
  EXPECT_EQ(node_->Stop(SIGTERM, 10), 0) << NodeLog();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto all = dvrk.Wrenches();
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.back().f.norm(), 0.0);
  EXPECT_GT(MaxForce(all), 2.9);  // the force was there until the end
}

TEST_F(NodeTest, Dvrk1ProfileThroughItsConfigFile) {
  FakeDvrk dvrk(Dvrk(1000, true));
  StartNode({"--config", ConfigDir() + "/dvrk1.yaml"});
  DrawAndArm(&dvrk);
  ExpectRestingForce(PushAndHold(&dvrk, 0.002, 0.6), 0.002);
}

TEST_F(NodeTest, ABadConfigIsRefusedWithTheKeyNamed) {
  const auto path = world_.dir() / "bad.yaml";
  std::ofstream(path) << "haptics:\n  kp: stiff\n";
  StartNode({"--config", path.string()});
  int status = -1;
  for (int i = 0; i < 100 && status == -1; ++i) status = node_->Stop(0, 0.1);
  EXPECT_EQ(status, 2);
  EXPECT_NE(NodeLog().find("haptics.kp: expected a number, got 'stiff'"), std::string::npos)
      << NodeLog();
}

}  // namespace
}  // namespace keepout::ros_node::testing
