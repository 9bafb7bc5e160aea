// keepout_node: the ROS 1 node for the da Vinci Research Kit. See README "Running on a dVRK".
//
//   keepout_node [--config FILE.yaml]
//
// Without --config it takes its settings from the parameter server (~, as keepout.launch loads
// them) or, if there are none, from the built-in defaults (dVRK 2.x, MTMR, PSM1).

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstring>
#include <iostream>
#include <string>
#include <thread>

#include "ros/live_node.h"
#include "ros/node_config.h"
#include "ros/program_args.h"
#include <ros/ros.h>

#include "keepout/common/error.h"

namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void OnSignal(int /*signal*/) { g_stop.store(true); }

YAML::Node ToYaml(XmlRpc::XmlRpcValue& value) {
  switch (value.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return YAML::Node(static_cast<bool>(value));
    case XmlRpc::XmlRpcValue::TypeInt:
      return YAML::Node(static_cast<int>(value));
    case XmlRpc::XmlRpcValue::TypeDouble:
      return YAML::Node(static_cast<double>(value));
    case XmlRpc::XmlRpcValue::TypeString:
      return YAML::Node(static_cast<std::string>(value));
    case XmlRpc::XmlRpcValue::TypeArray: {
      YAML::Node seq(YAML::NodeType::Sequence);
      for (int i = 0; i < value.size(); ++i) seq.push_back(ToYaml(value[i]));
      return seq;
    }
    case XmlRpc::XmlRpcValue::TypeStruct: {
      YAML::Node map(YAML::NodeType::Map);
      for (auto& entry : value) map[entry.first] = ToYaml(entry.second);
      return map;
    }
    default:
      return YAML::Node();
  }
}

constexpr const char* kUsage =
    "usage: keepout_node [--config FILE.yaml]\n"
    "  Runs keepout's haptic safety area against the ROS master at $ROS_MASTER_URI.\n"
    "  Settings: --config FILE, else the parameter server (~, as keepout.launch loads them),\n"
    "  else the built-in defaults (dVRK 2.x CRTK topics, MTMR, PSM1, /stereo/points2).\n"
    "  ros/config/dvrk2.yaml documents every setting.\n";

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "keepout", ros::init_options::NoSigintHandler);
  std::string config_path;
  if (const auto status =
          keepout::ros_node::ParseConfigArgs(argc, argv, "keepout_node", kUsage, &config_path))
    return *status;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  try {
    keepout::ros_node::NodeConfig config;
    if (!config_path.empty()) config = keepout::ros_node::LoadNodeConfig(config_path);
    bool warned = false;
    while (!ros::master::check()) {  // wait for the master, as roslaunch would
      if (!warned)
        std::cerr << "keepout_node: waiting for the ROS master at " << ros::master::getURI()
                  << " (start roscore, or set ROS_MASTER_URI)\n";
      warned = true;
      if (g_stop) return 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    ros::start();
    if (config_path.empty()) {
      XmlRpc::XmlRpcValue params;
      if (ros::param::get("~", params) && params.getType() == XmlRpc::XmlRpcValue::TypeStruct &&
          params.size() > 0) {
        try {
          config = keepout::ros_node::ParseNodeConfig(ToYaml(params));
        } catch (const keepout::InputError& e) {
          throw keepout::InputError("parameter server " + ros::this_node::getName() + ": " +
                                    e.what());
        }
      } else {
        config = keepout::ros_node::DefaultNodeConfig();
      }
    }
    config.RequireFrames();
    keepout::ros_node::LiveNode node(config);
    node.Start();
    while (!g_stop.load() && ros::ok()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    node.Shutdown();
  } catch (const keepout::InputError& e) {
    std::cerr << "keepout_node: error: " << e.what() << "\n";
    return 2;
  }
  ros::shutdown();
  return 0;
}
