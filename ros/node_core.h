#pragma once

#include <optional>
#include <utility>

#include "ros/crtk_operating_state.h"
#include "ros/node_config.h"
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/Joy.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Bool.h>

#include "keepout/console/live_console.h"

namespace keepout::ros_node {

/// Where NodeCore's decisions go (the console's outputs: ROS-free).
using NodeOutputs = ConsoleOutputs;

/// The node's message side, shared by keepout_node and `keepout replay`: ROS messages in (with
/// their arrival time on the haptic loop's clock), converted (ros_convert.h) and handed to the
/// ROS-free LiveConsole, which holds the console session, the cameras, the stereo pairing and the
/// frames. It holds no ROS handles, so a recorded bag runs through exactly this code.
///
/// Threads: as LiveConsole's (OnPsmPose and OnMtmPose may run on a fast thread).
class NodeCore {
 public:
  NodeCore(const NodeConfig& config, NodeOutputs* outputs);

  /// How many master-tool pairs (1 + NodeConfig::more_arms); `arm` below indexes them.
  std::size_t arms() const { return console_.arms(); }
  void OnMtmPose(double t, const Eigen::Vector3d& p_M, std::size_t arm = 0) {
    console_.OnMasterPose(t, p_M, arm);
  }
  void OnGripper(double t, const sensor_msgs::JointState& msg, std::size_t arm = 0);
  void OnClutch(double t, const sensor_msgs::Joy& msg);
  void OnCoag(double t, const sensor_msgs::Joy& msg);
  void OnCameraPedal(double t, const sensor_msgs::Joy& msg);
  /// The PSM tip in its base frame (LiveConsole::OnToolPose).
  void OnPsmPose(double t, const Eigen::Vector3d& p_P, const Eigen::Quaterniond* q_PT = nullptr,
                 std::size_t arm = 0) noexcept {
    console_.OnToolPose(t, p_P, q_PT, arm);
  }
  /// The ECM's pose: a camera that moves clears the area (LiveConsole::OnCameraPose).
  void OnEcmPose(double t, const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
    console_.OnCameraPose(t, p, q);
  }
  /// The task mode's virtual endoscope (ConsoleTask), as its camera_info and cloud would bring
  /// it: both rectified cameras, and then a cloud each frame.
  void OnSceneCameras(const CameraModel& left, const CameraModel& right) {
    console_.OnCamera(left);
    console_.OnRightCamera(right);
  }
  void OnSceneCloud(double t, PointCloud cloud) { console_.OnCloud(t, std::move(cloud)); }
  void OnCameraInfo(double t, const sensor_msgs::CameraInfo& msg);
  void OnRightCameraInfo(double t, const sensor_msgs::CameraInfo& msg);
  void OnCloud(double t, const sensor_msgs::PointCloud2& msg);
  /// A rectified image of the stereo pair (LiveConsole::OnImage, with the header's stamp).
  void OnImage(double t, const sensor_msgs::Image& msg, bool left);

  std::optional<CameraModel> RightCamera() const { return console_.RightCamera(); }
  void RunJob(const AreaJob& job) { console_.RunJob(job); }
  Eigen::Vector3d OnForce(double t, const ForceSample& sample) {
    return console_.OnForce(t, sample);
  }
  /// The MTM's crtk_msgs/operating_state: the force goes to it only while ENABLED and homed.
  void OnMasterState(double t, const CrtkOperatingState& msg, std::size_t arm = 0) {
    console_.OnMasterState(t, msg.state, msg.is_homed, arm);
  }
  /// The teleoperation's following flag (/MTMR_PSM1/following, through teleop).
  void OnFollowing(double t, const std_msgs::Bool& msg, std::size_t arm = 0) {
    console_.OnTeleopFollowing(t, msg.data, arm);
  }
  /// /console/teleop/enabled: whether pointer mode has a teleoperation to pause.
  void OnTeleopEnabled(double t, const std_msgs::Bool& msg) {
    console_.OnTeleopEnabled(t, msg.data);
  }
  /// OnForce, gated (LiveConsole::CommandMaster): what to publish on the wrench topic.
  LiveConsole::MasterWrench CommandMaster(double t, const ForceSample& sample) {
    return console_.CommandMaster(t, sample);
  }
  Eigen::Vector3d ToMaster(const Eigen::Vector3d& f_C, std::size_t arm = 0) const {
    return console_.ToMaster(f_C, arm);
  }
  Eigen::Vector3d ToolPosition(std::size_t arm = 0) const { return console_.ToolPosition(arm); }

  using Snapshot = LiveConsole::Snapshot;
  Snapshot Read() const { return console_.Read(); }
  LiveConsole::FollowLatency FollowLatency() const { return console_.FollowLatencyStats(); }
  const NodeConfig& config() const { return config_; }

 private:
  NodeConfig config_;
  LiveConsole console_;
};

}  // namespace keepout::ros_node
