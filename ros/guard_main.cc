// keepout_guard: runs on the dVRK's own PC, relays keepout_node's wrench to the MTM, and zeroes
// the MTM when that stream stops. See README "The guard".
//
//   keepout_guard [--config FILE.yaml]
//
// The dVRK has no timeout on servo_cf: a network cut, a hang or a SIGKILL of keepout_node would
// leave the last force applied. The guard judges the stream on its own clock (the two PCs'
// clocks need not agree): after 10 ms without a message it publishes one zero wrench; after a
// silence it forwards again only once a fresh stream is back (keepout/haptics/link_guard.h), so
// the burst TCP delivers when a link comes back is dropped. It reads keepout_node's own config
// (the arm names, the profile, through_teleop and the topics): it relays topics.guard_input
// (/keepout/guard/MTMR/servo_cf) to topics.wrench.

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <iostream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ros/node_config.h"
#include "ros/program_args.h"
#include <geometry_msgs/Wrench.h>
#include <geometry_msgs/WrenchStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include "keepout/common/error.h"
#include "keepout/haptics/link_guard.h"

namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int /*signal*/) { g_stop.store(true); }

double MonotonicS() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

constexpr const char* kUsage =
    "usage: keepout_guard [--config FILE.yaml]\n"
    "  Relays keepout_node's wrench (topics.guard_input, /keepout/guard/MTMR/servo_cf) to the\n"
    "  MTM (topics.wrench) and sends one zero wrench when that stream stops for 10 ms. Run it on\n"
    "  the dVRK's PC with keepout_node's config, and set guard: true in that config.\n";

class Guard {
 public:
  /// Relays pair `arm`'s wrench (NodeConfig::PairAt): its guard_input to its wrench topic.
  Guard(const keepout::ros_node::NodeConfig& config, std::size_t arm)
      : config_(config), pair_(config.PairAt(arm)) {
    if (config_.wrench_stamped) {
      out_ = nh_.advertise<geometry_msgs::WrenchStamped>(pair_.wrench, 10);
      Subscribe<geometry_msgs::WrenchStamped>();
    } else {
      out_ = nh_.advertise<geometry_msgs::Wrench>(pair_.wrench, 10);
      Subscribe<geometry_msgs::Wrench>();
    }
    spinner_ = std::make_unique<ros::AsyncSpinner>(1, &queue_);
    spinner_->start();
    watchdog_ = std::thread([this] { Watch(); });
    ROS_INFO_STREAM("keepout_guard: relaying "
                    << pair_.guard_input << " to " << pair_.wrench << "; one zero wrench after "
                    << 1e3 * keepout::LinkGuardConfig{}.silence_s << " ms of silence");
  }

  ~Guard() {
    running_ = false;
    watchdog_.join();
    spinner_->stop();
    PublishZero();  // the last word, as keepout_node's
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ROS_INFO("keepout_guard: %llu zero wrenches on silence, %llu queued wrenches dropped",
             static_cast<unsigned long long>(guard_.zeros()),
             static_cast<unsigned long long>(guard_.dropped()));
  }

 private:
  template <typename Msg>
  void Subscribe() {
    ros::SubscribeOptions ops = ros::SubscribeOptions::create<Msg>(
        pair_.guard_input, 1,  // only the newest: nothing waits in a queue here
        boost::function<void(const boost::shared_ptr<const Msg>&)>(
            [this](const boost::shared_ptr<const Msg>& m) { OnWrench(*m); }),
        ros::VoidPtr(), &queue_);
    ops.transport_hints = ros::TransportHints().tcpNoDelay();
    in_ = nh_.subscribe(ops);
  }

  static bool IsZero(const geometry_msgs::Wrench& w) {
    return w.force.x == 0 && w.force.y == 0 && w.force.z == 0 && w.torque.x == 0 &&
           w.torque.y == 0 && w.torque.z == 0;
  }
  static const geometry_msgs::Wrench& Of(const geometry_msgs::WrenchStamped& m) { return m.wrench; }
  static const geometry_msgs::Wrench& Of(const geometry_msgs::Wrench& m) { return m; }

  template <typename Msg>
  void OnWrench(const Msg& m) {
    bool forward, was_live;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      was_live = guard_.live();
      forward = guard_.OnMessage(MonotonicS(), IsZero(Of(m)));
      if (forward) out_.publish(m);
    }
    if (forward && !was_live)
      ROS_INFO_STREAM("keepout_guard: " << pair_.guard_input << " is streaming: relaying it");
  }

  void PublishZero() {
    if (config_.wrench_stamped) {
      geometry_msgs::WrenchStamped zero;
      zero.header.stamp = ros::Time::now();
      zero.header.frame_id = pair_.mtm + "_base";
      out_.publish(zero);
    } else {
      out_.publish(geometry_msgs::Wrench());
    }
  }

  // The guard's own 1 kHz clock: the stream's silence is judged here, not in a callback (a dead
  // link delivers none).
  void Watch() {
    sched_param param{};
    param.sched_priority = std::min(80, sched_get_priority_max(SCHED_FIFO));
    const bool realtime = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) == 0;
    ROS_INFO("keepout_guard: watchdog thread SCHED_FIFO %s", realtime ? "granted" : "not granted");
    timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    while (running_.load()) {
      next.tv_nsec += 1'000'000;
      if (next.tv_nsec >= 1'000'000'000) {
        next.tv_nsec -= 1'000'000'000;
        ++next.tv_sec;
      }
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
      bool zero;
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        zero = guard_.OnTimer(MonotonicS());
        if (zero) PublishZero();
      }
      if (zero)
        ROS_WARN_STREAM("keepout_guard: " << pair_.guard_input
                                          << " silent for more than 10 ms: zero wrench sent to "
                                          << pair_.wrench);
    }
  }

  keepout::ros_node::NodeConfig config_;
  keepout::ros_node::ArmPair pair_;
  ros::NodeHandle nh_;
  ros::CallbackQueue queue_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::Publisher out_;
  ros::Subscriber in_;
  std::mutex mutex_;  // the guard's state, between the stream's thread and the watchdog's
  keepout::LinkGuard guard_;
  std::atomic<bool> running_{true};
  std::thread watchdog_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "keepout_guard", ros::init_options::NoSigintHandler);
  std::string config_path;
  if (const auto status =
          keepout::ros_node::ParseConfigArgs(argc, argv, "keepout_guard", kUsage, &config_path))
    return *status;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  try {
    const keepout::ros_node::NodeConfig config =
        config_path.empty() ? keepout::ros_node::DefaultNodeConfig()
                            : keepout::ros_node::LoadNodeConfig(config_path);
    while (!ros::master::check()) {
      if (g_stop) return 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    ros::start();
    {
      // One relay, with its own watchdog, per master-tool pair (both arms: each MTM's).
      std::vector<std::unique_ptr<Guard>> guards;
      for (std::size_t arm = 0; arm < config.arms(); ++arm)
        guards.push_back(std::make_unique<Guard>(config, arm));
      while (!g_stop.load() && ros::ok()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  } catch (const keepout::InputError& e) {
    std::cerr << "keepout_guard: error: " << e.what() << "\n";
    return 2;
  }
  ros::shutdown();
  return 0;
}
