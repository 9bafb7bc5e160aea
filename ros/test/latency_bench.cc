// keepout-bench-ros: pose message in -> wrench message out, through a private rosmaster.
//
//   keepout bench ros [--seconds S]
//
// Baseline: a bare roscpp echo node (the wrench is published inside the pose callback, with the
// pose's stamp): the transport's own round trip. Ours: keepout_node with an armed safety area;
// the fake PSM steps between 1 and 3 mm inside it every 20 ms at 1 kHz, and the latency is from
// the step's pose being published to the first wrench that shows it (|Δf| > 0.5 N). Both run in
// this process's private ROS world, on the same machine, one after the other. Before the area is
// drawn, the node idles for the same time, and the servo_cf messages the MTM got are counted.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "ros/test/ros_harness.h"
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <ros/ros.h>

namespace {

using keepout::ros_node::testing::Child;
using keepout::ros_node::testing::FakeDvrk;
using keepout::ros_node::testing::NodeBinary;
using keepout::ros_node::testing::RosWorld;
using keepout::ros_node::testing::WrenchRecord;

int Echo(int argc, char** argv) {
  ros::init(argc, argv, "echo", ros::init_options::NoRosout);
  ros::NodeHandle nh;
  ros::Publisher pub = nh.advertise<geometry_msgs::WrenchStamped>("/MTMR/body/servo_cf", 10);
  ros::Subscriber sub = nh.subscribe<geometry_msgs::PoseStamped>(
      "/PSM1/measured_cp", 10,
      [&pub](const geometry_msgs::PoseStampedConstPtr& pose) {
        geometry_msgs::WrenchStamped w;
        w.header.stamp = pose->header.stamp;
        w.wrench.force.z = pose->pose.position.z;
        pub.publish(w);
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  ros::spin();
  return 0;
}

struct Quantiles {
  double p50 = NAN, p99 = NAN, max = NAN;
  std::size_t n = 0;
};
Quantiles Of(std::vector<double> v) {
  Quantiles q;
  q.n = v.size();
  if (v.empty()) return q;
  std::sort(v.begin(), v.end());
  q.p50 = v[v.size() / 2];
  q.p99 = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  q.max = v.back();
  return q;
}

void Sleep(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--echo") return Echo(argc, argv);
    if (arg == "--seconds" && i + 1 < argc) {
      seconds = std::stod(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: keepout bench ros [--seconds S]\n");
      return 2;
    }
  }
  RosWorld& world = RosWorld::Get();
  FakeDvrk::Options options;
  options.rate_hz = 1000;
  std::printf("pose in -> wrench out at %.0f Hz over a private rosmaster (%s), %.0f s each\n\n",
              options.rate_hz, world.master_uri().c_str(), seconds);

  // Baseline: the bare roscpp echo.
  Quantiles echo;
  {
    FakeDvrk dvrk(options);
    Child node({argv[0], "--echo"}, world.dir() / "echo.log");
    for (int i = 0; i < 400 && dvrk.Wrenches().empty(); ++i) Sleep(0.05);
    if (dvrk.Wrenches().empty()) return std::fprintf(stderr, "the echo node did not answer\n"), 1;
    Sleep(0.5);
    const double from = FakeDvrk::Now();
    Sleep(seconds);
    std::vector<double> latency;
    for (const WrenchRecord& w : dvrk.Wrenches(from)) latency.push_back(w.t - w.stamp);
    echo = Of(latency);
  }

  // keepout_node, passivity off (the step is a jump the master did not make: not a hand's motion).
  Quantiles ours;
  double loop_rate = 0, idle_s = 0;
  std::size_t idle_messages = 0;
  {
    const auto config = world.dir() / "bench.yaml";
    std::ofstream(config) << "haptics: {passivity: false, realtime: true}\n"
                             "frames: {psm_in_camera: true}\n";  // the fake is a registered dVRK
    FakeDvrk dvrk(options);
    Child node({NodeBinary(), "--config", config.string()}, world.dir() / "node.log");
    if (!dvrk.WaitForNode(20)) return std::fprintf(stderr, "keepout_node did not start\n"), 1;
    // Idle first: poses and clouds flowing, nothing armed. Each servo_cf would switch the MTM to
    // effort mode and cancel its moves (the teleoperation's alignment): the goal is none.
    const double idle_from = FakeDvrk::Now();
    Sleep(seconds);
    idle_messages = dvrk.Wrenches(idle_from).size();
    idle_s = FakeDvrk::Now() - idle_from;
    dvrk.PlaceTool({0, 0, 0.09});
    dvrk.DrawRectangle(40, 30, 120, 90);
    if (!dvrk.WaitForState("armed", 5))
      return std::fprintf(stderr, "no area: %s\n", dvrk.LastState().c_str()), 1;
    dvrk.PlaceTool({0, 0, 0.101});
    Sleep(0.5);
    const double from = FakeDvrk::Now();
    const int steps = static_cast<int>(seconds / 0.02);
    for (int i = 0; i < steps; ++i) {
      dvrk.PlaceTool({0, 0, i % 2 == 0 ? 0.103 : 0.101});
      Sleep(0.02);
    }
    const auto wrenches = dvrk.Wrenches(from - 0.02);
    std::vector<double> changes;
    for (const double t : dvrk.ToolChanges())
      if (t >= from) changes.push_back(t);
    std::vector<double> latency;
    std::size_t j = 0;
    for (const double sent : changes) {
      // The force just before the step, then the first wrench after it that differs.
      while (j < wrenches.size() && wrenches[j].t < sent) ++j;
      if (j == 0 || j >= wrenches.size()) continue;
      const double before = wrenches[j - 1].f.norm();
      for (std::size_t k = j; k < wrenches.size() && wrenches[k].t < sent + 0.015; ++k)
        if (std::abs(wrenches[k].f.norm() - before) > 0.5) {
          latency.push_back(wrenches[k].t - sent);
          break;
        }
    }
    ours = Of(latency);
    const auto all = dvrk.Wrenches(from);
    if (all.size() > 1)
      loop_rate = static_cast<double>(all.size() - 1) / (all.back().t - all.front().t);
  }
  std::printf("%-34s %8s %8s %8s %7s\n", "", "p50 ms", "p99 ms", "max ms", "n");
  std::printf("%-34s %8.3f %8.3f %8.3f %7zu\n", "roscpp echo (baseline)", 1e3 * echo.p50,
              1e3 * echo.p99, 1e3 * echo.max, echo.n);
  std::printf("%-34s %8.3f %8.3f %8.3f %7zu\n", "keepout_node (pose -> loop -> wrench)",
              1e3 * ours.p50, 1e3 * ours.p99, 1e3 * ours.max, ours.n);
  std::printf("ratio keepout / echo: p50 %.2f, p99 %.2f; wrenches at %.0f Hz\n",
              ours.p50 / echo.p50, ours.p99 / echo.p99, loop_rate);
  std::printf("servo_cf messages to the MTM while idle: %zu in %.1f s (goal: at most one)\n",
              idle_messages, idle_s);
  return 0;
}
