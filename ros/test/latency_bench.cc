// keepout-bench-ros: pose message in -> wrench message out, through a private rosmaster.
//
//   keepout bench ros [--seconds S]
//
// Baseline: a bare roscpp echo node (the wrench is published inside the pose callback, with the
// pose's stamp): the transport's own round trip. Ours: keepout_node with an armed safety area;
// the fake PSM steps between 1 and 3 mm inside it every 20 ms at 1 kHz, and the latency is from
// the step's pose being published to the first wrench that shows it (|Δf| > 0.5 N), without and
// then with keepout_guard relaying the wrench, then on the loop's clock alone (haptics.tick_on_pose
// false: the ablation of the pose-woken tick). All run in this process's private ROS world, on
// the same machine, one after the other. Before the area is
// drawn, the node idles for the same time, and the servo_cf messages the MTM got are counted.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "ros/test/ros_harness.h"
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <ros/ros.h>

namespace {

using keepout::ros_node::testing::Child;
using keepout::ros_node::testing::FakeDvrk;
using keepout::ros_node::testing::GuardBinary;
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

  // keepout_node, passivity off (the step is a jump the master did not make: not a hand's motion),
  // alone and then through keepout_guard (the node publishes to the guard's input; the guard
  // relays to the MTM), each from a fresh node.
  struct NodeRun {
    Quantiles latency;
    Quantiles wire;  // the wrench's header stamp (the node's publish) to the MTM's receipt
    double loop_rate = 0, idle_s = 0;
    std::size_t idle_messages = 0;
    bool ok = false;
  };
  auto run_node = [&](bool guarded, bool tick_on_pose) {
    NodeRun run;
    const auto config = world.dir() / (guarded ? "bench_guarded.yaml" : "bench.yaml");
    std::ofstream(config) << "haptics: {passivity: false, realtime: true, tick_on_pose: "
                          << (tick_on_pose ? "true" : "false")
                          << "}\n"
                             "frames: {psm_in_camera: true}\n"  // the fake is a registered dVRK
                          << (guarded ? "guard: true\n" : "");
    FakeDvrk dvrk(options);
    std::unique_ptr<Child> guard;
    if (guarded)
      guard = std::make_unique<Child>(
          std::vector<std::string>{GuardBinary(), "--config", config.string()},
          world.dir() / "guard.log");
    Child node({NodeBinary(), "--config", config.string()}, world.dir() / "node.log");
    if (!dvrk.WaitForNode(20)) {
      std::fprintf(stderr, "keepout_node%s did not start\n", guarded ? " (guarded)" : "");
      return run;
    }
    // Idle first: poses and clouds flowing, nothing armed. Each servo_cf would switch the MTM to
    // effort mode and cancel its moves (the teleoperation's alignment): the goal is none.
    const double idle_from = FakeDvrk::Now();
    Sleep(seconds);
    run.idle_messages = dvrk.Wrenches(idle_from).size();
    run.idle_s = FakeDvrk::Now() - idle_from;
    dvrk.PlaceTool({0, 0, 0.09});
    dvrk.DrawRectangle(40, 30, 120, 90);
    if (!dvrk.WaitForState("armed", 5)) {
      std::fprintf(stderr, "no area: %s\n", dvrk.LastState().c_str());
      return run;
    }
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
    run.latency = Of(latency);
    std::vector<double> wire;
    wire.reserve(wrenches.size());
    for (const WrenchRecord& w : wrenches) wire.push_back(w.t - w.stamp);
    run.wire = Of(wire);
    const auto all = dvrk.Wrenches(from);
    if (all.size() > 1)
      run.loop_rate = static_cast<double>(all.size() - 1) / (all.back().t - all.front().t);
    run.ok = true;
    return run;
  };
  const NodeRun direct = run_node(false, true);
  const NodeRun guarded = run_node(true, true);
  // The ablation: the same node on its 1 kHz clock alone (a pose waits for the next tick).
  const NodeRun clock_only = run_node(false, false);
  if (!direct.ok || !guarded.ok || !clock_only.ok) return 1;
  const Quantiles& ours = direct.latency;
  const double loop_rate = direct.loop_rate, idle_s = direct.idle_s;
  const std::size_t idle_messages = direct.idle_messages;
  std::printf("%-34s %8s %8s %8s %7s\n", "", "p50 ms", "p99 ms", "max ms", "n");
  std::printf("%-34s %8.3f %8.3f %8.3f %7zu\n", "roscpp echo (baseline)", 1e3 * echo.p50,
              1e3 * echo.p99, 1e3 * echo.max, echo.n);
  std::printf("%-34s %8.3f %8.3f %8.3f %7zu\n", "keepout_node (pose -> loop -> wrench)",
              1e3 * ours.p50, 1e3 * ours.p99, 1e3 * ours.max, ours.n);
  std::printf("%-34s %8.3f %8.3f %8.3f %7zu\n", "keepout_node -> keepout_guard -> MTM",
              1e3 * guarded.latency.p50, 1e3 * guarded.latency.p99, 1e3 * guarded.latency.max,
              guarded.latency.n);
  std::printf("%-34s %8.3f %8.3f %8.3f %7zu\n", "keepout_node, clock only",
              1e3 * clock_only.latency.p50, 1e3 * clock_only.latency.p99,
              1e3 * clock_only.latency.max, clock_only.latency.n);
  std::printf(
      "ratio keepout / echo: p50 %.2f, p99 %.2f; wrenches at %.0f Hz (clock only: p50 %.2f, "
      "%.0f Hz)\n",
      ours.p50 / echo.p50, ours.p99 / echo.p99, loop_rate, clock_only.latency.p50 / echo.p50,
      clock_only.loop_rate);
  // The pose-to-wrench latency includes where in the loop's 1 ms tick the pose lands; the hop the
  // guard adds shows better from the node's publish (the stamp, which the guard keeps) to the MTM.
  std::printf("\n%-34s %8s %8s %8s %7s\n", "node's publish -> MTM receipt", "p50 ms", "p99 ms",
              "max ms", "n");
  std::printf("%-34s %8.3f %8.3f %8.3f %7zu\n", "direct", 1e3 * direct.wire.p50,
              1e3 * direct.wire.p99, 1e3 * direct.wire.max, direct.wire.n);
  std::printf("%-34s %8.3f %8.3f %8.3f %7zu\n", "through keepout_guard", 1e3 * guarded.wire.p50,
              1e3 * guarded.wire.p99, 1e3 * guarded.wire.max, guarded.wire.n);
  std::printf("the guard's hop: p50 %+.3f ms, p99 %+.3f ms; wrenches at %.0f Hz through it\n",
              1e3 * (guarded.wire.p50 - direct.wire.p50),
              1e3 * (guarded.wire.p99 - direct.wire.p99), guarded.loop_rate);
  std::printf(
      "servo_cf messages to the MTM while idle: %zu in %.1f s, %zu in %.1f s through the "
      "guard (goal: at most one)\n",
      idle_messages, idle_s, guarded.idle_messages, guarded.idle_s);
  return 0;
}
