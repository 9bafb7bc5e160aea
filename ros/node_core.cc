#include "ros/node_core.h"

#include "ros/ros_convert.h"

#include "keepout/common/error.h"

namespace keepout::ros_node {

NodeCore::NodeCore(const NodeConfig& config, NodeOutputs* outputs)
    : config_((config.Validate(), config)), console_(config.ToLiveConsoleConfig(), outputs) {}

void NodeCore::OnGripper(double t, const sensor_msgs::JointState& msg, std::size_t arm) {
  console_.OnGripper(t, GripperAngle(msg), arm);
}

void NodeCore::OnClutch(double t, const sensor_msgs::Joy& msg) {
  console_.OnPedal(t, Pedal::kClutch, FromJoy(msg));
}
void NodeCore::OnCoag(double t, const sensor_msgs::Joy& msg) {
  console_.OnPedal(t, Pedal::kPointer, FromJoy(msg));
}
void NodeCore::OnCameraPedal(double t, const sensor_msgs::Joy& msg) {
  console_.OnPedal(t, Pedal::kCamera, FromJoy(msg));
}

void NodeCore::OnCameraInfo(double /*t*/, const sensor_msgs::CameraInfo& msg) {
  try {
    console_.OnCamera(FromCameraInfo(msg));
  } catch (const InputError& e) {
    console_.Drop(config_.topics.camera_info, e.what());
  }
}

void NodeCore::OnRightCameraInfo(double /*t*/, const sensor_msgs::CameraInfo& msg) {
  try {
    console_.OnRightCamera(FromCameraInfo(msg));
  } catch (const InputError& e) {
    console_.Drop(config_.topics.right_camera_info, e.what());
  }
}

void NodeCore::OnImage(double t, const sensor_msgs::Image& msg, bool left) {
  // Without stereo input the left image only serves the followed areas (the overlay has its own
  // subscription).
  if (!config_.stereo_input && !(config_.follow_tissue && left)) return;
  try {
    console_.OnImage(t, FromImage(msg), msg.header.stamp.toSec(), left);
  } catch (const InputError& e) {
    console_.Drop(left ? config_.topics.left_image : config_.topics.right_image, e.what());
  }
}

void NodeCore::OnCloud(double t, const sensor_msgs::PointCloud2& msg) {
  if (config_.stereo_input) return;
  PointCloud cloud;
  try {
    cloud = FromPointCloud2(msg);
  } catch (const InputError& e) {
    console_.Drop(config_.topics.cloud, e.what());
    return;
  }
  console_.OnCloud(t, std::move(cloud));
}

}  // namespace keepout::ros_node
