// Two hosts as two network namespaces joined by a veth pair: the "dVRK PC" (this process: the
// rosmaster, the fake dVRK, keepout_guard) and the "keepout PC" (keepout_node). The link between
// them is cut while the tool pushes into the area: the dVRK has no timeout on servo_cf, so only
// the guard on the dVRK's side can zero the MTM. Needs root (CI runs as root); skips otherwise.

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include "ros/test/ros_harness.h"
#include <gtest/gtest.h>

namespace keepout::ros_node::testing {
namespace {

struct Hosts {
  std::string dvrk, keepout;        // namespace names
  std::string dvrk_if, keepout_if;  // the veth ends
  std::string dvrk_ip, keepout_ip;
  std::string why_not;  // set when the namespaces cannot be made
};
Hosts g_hosts;

bool Run(const std::string& command) {
  return std::system((command + " >/dev/null 2>&1").c_str()) == 0;
}

void RemoveHosts() {
  if (g_hosts.dvrk.empty()) return;
  Run("ip netns del " + g_hosts.dvrk);
  Run("ip netns del " + g_hosts.keepout);
}

// Makes the two namespaces and moves this process (before any thread exists) into the dVRK's.
void MakeHosts() {
  if (geteuid() != 0) {
    g_hosts.why_not = "needs root to make network namespaces (CI runs as root)";
    return;
  }
  const std::string id = std::to_string(getpid() % 100000);
  const int subnet = 10 + getpid() % 240;
  g_hosts = {"kodvrk" + id,
             "kokeep" + id,
             "kod" + id,
             "kok" + id,
             "10.213." + std::to_string(subnet) + ".1",
             "10.213." + std::to_string(subnet) + ".2",
             ""};
  // Removed at exit (whatever part was made), after the ROS world (a static made later, so
  // destroyed earlier) has shut down: removing the namespaces takes the veth pair, and with it
  // the master's address.
  std::atexit(RemoveHosts);
  const Hosts& h = g_hosts;
  const bool ok =
      Run("ip netns add " + h.dvrk) && Run("ip netns add " + h.keepout) &&
      Run("ip link add " + h.dvrk_if + " type veth peer name " + h.keepout_if) &&
      Run("ip link set " + h.dvrk_if + " netns " + h.dvrk) &&
      Run("ip link set " + h.keepout_if + " netns " + h.keepout) &&
      Run("ip -n " + h.dvrk + " addr add " + h.dvrk_ip + "/24 dev " + h.dvrk_if) &&
      Run("ip -n " + h.keepout + " addr add " + h.keepout_ip + "/24 dev " + h.keepout_if) &&
      Run("ip -n " + h.dvrk + " link set lo up") && Run("ip -n " + h.keepout + " link set lo up") &&
      Run("ip -n " + h.dvrk + " link set " + h.dvrk_if + " up") &&
      Run("ip -n " + h.keepout + " link set " + h.keepout_if + " up");
  if (!ok) {
    g_hosts.why_not = "cannot make the network namespaces with ip(8)";
    return;
  }
  const int fd = open(("/run/netns/" + h.dvrk).c_str(), O_RDONLY);
  if (fd < 0 || setns(fd, CLONE_NEWNET) != 0) g_hosts.why_not = "cannot enter " + h.dvrk;
  if (fd >= 0) close(fd);
  setenv("KEEPOUT_TEST_ROS_IP", h.dvrk_ip.c_str(), 1);
}

// Both ends of the cable, down or up.
void Link(bool up) {
  const std::string state = up ? " up" : " down";
  Run("ip -n " + g_hosts.dvrk + " link set " + g_hosts.dvrk_if + state);
  Run("ip -n " + g_hosts.keepout + " link set " + g_hosts.keepout_if + state);
}

TEST(TwoHostsTest, ALinkCutBetweenTheHostsZeroesTheMtmThroughTheGuard) {
  if (!g_hosts.why_not.empty()) GTEST_SKIP() << g_hosts.why_not;
  if (KEEPOUT_TSAN_BUILD) GTEST_SKIP() << "a 10 ms silence is not measurable under ThreadSanitizer";
  RosWorld& world = RosWorld::Get();
  const auto config = world.dir() / "two_hosts.yaml";
  std::ofstream(config)
      << "guard: true\nhaptics: {max_pose_age_s: 0.25, max_camera_pose_age_s: 0.25}\n"
         "frames: {psm_in_camera: true}\n";  // the fake is a registered dVRK
  FakeDvrk::Options options;
  FakeDvrk dvrk(options);
  Child guard({GuardBinary(), "--config", config.string()}, world.dir() / "guard.log");
  Child node({"ip", "netns", "exec", g_hosts.keepout, "env", "ROS_IP=" + g_hosts.keepout_ip,
              "ROS_MASTER_URI=" + world.master_uri(), NodeBinary(), "--config", config.string()},
             world.dir() / "node.log");
  ASSERT_TRUE(dvrk.WaitForNode(30)) << "keepout_node did not connect from the other host";
  dvrk.PlaceTool({0, 0, 0.09});
  dvrk.DrawRectangle(40, 30, 120, 90);
  ASSERT_TRUE(dvrk.WaitForState("armed", 10)) << dvrk.LastState();
  dvrk.MoveMtm(dvrk.Mtm() + Eigen::Vector3d(0, 0, (0.102 - dvrk.Tool().z()) / options.scale), 0.2);
  for (int i = 0; i < 100 && dvrk.AppliedForce().norm() < 1.9; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_GT(dvrk.AppliedForce().norm(), 1.9) << "no force across the link";

  const double cut = FakeDvrk::Now();
  Link(false);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const ZeroDelay delay = ZeroAfterLastGood(dvrk.Wrenches(cut - 0.2));
  std::printf("link cut: zero wrench %.1f ms after the last good one (%.1f ms received)\n",
              1e3 * delay.stamped_s, 1e3 * delay.received_s);
  EXPECT_EQ(dvrk.AppliedForce().norm(), 0.0) << "the force outlived the link";
  ASSERT_TRUE(std::isfinite(delay.stamped_s));
  // Published within 20 ms of the last good wrench's sending (one kernel clock: the stamps).
  EXPECT_LT(delay.stamped_s, 0.020);

  // The link comes back: TCP delivers what it held (wrenches stamped during the cut) as a burst,
  // which the guard must drop; only a fresh stream reaches the MTM again.
  const double restored = FakeDvrk::Now();
  Link(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(4000));
  std::size_t stale = 0, fresh = 0;
  for (const auto& r : dvrk.Wrenches(restored)) {
    if (r.stamp < restored - 0.05 && r.f.norm() > 0) ++stale;
    fresh += r.stamp >= restored;
  }
  std::printf("after the link came back: %zu stale wrenches reached the MTM, %zu fresh\n", stale,
              fresh);
  EXPECT_EQ(stale, 0u) << "a wrench that sat in a queue during the cut reached the MTM";
  // What the guard held back: the 4 + 4 messages each fresh run waits for (at the start, after
  // the cut), and the burst TCP delivered late (its size varies with what the kernel kept of the
  // dead link's queue: 3 to 28 seen), printed.
  EXPECT_EQ(guard.Stop(SIGINT, 10), 0);
  std::ifstream log(world.dir() / "guard.log");
  std::string line;
  long dropped = -1;
  while (std::getline(log, line)) {
    const auto at = line.find(" queued wrenches dropped");
    if (at == std::string::npos) continue;
    const auto comma = line.rfind(", ", at);
    dropped = std::stol(line.substr(comma + 2, at - comma - 2));
  }
  std::printf("the guard dropped %ld queued wrenches\n", dropped);
  EXPECT_GE(dropped, 8);
}

}  // namespace
}  // namespace keepout::ros_node::testing

int main(int argc, char** argv) {
  keepout::ros_node::testing::MakeHosts();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
