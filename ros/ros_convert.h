#pragma once

// Conversions between ROS 1 messages and keepout's types. Nothing else: no topics, no state.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <opencv2/core.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/Joy.h>
#include <sensor_msgs/PointCloud2.h>

#include "keepout/camera/camera_model.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/console/pedal.h"

namespace keepout::ros_node {

/// x, y, z (FLOAT32, little-endian) of any point layout; NaN stays NaN. Organised iff height > 1.
/// @throws InputError naming the problem (missing field, wrong type, short data, big-endian).
PointCloud FromPointCloud2(const sensor_msgs::PointCloud2& msg);

/// The camera whose pixels an organised cloud of stereo_image_proc indexes: the rectified camera
/// (K = P's left 3x3, no distortion) when P is given, else K and D as they are.
/// @throws InputError for an invalid camera_info (zero size, fx <= 0, ...).
CameraModel FromCameraInfo(const sensor_msgs::CameraInfo& msg);

/// An 8-bit image (bgr8, rgb8, bgra8, rgba8 or mono8) as a BGR copy.
/// @throws InputError naming an unsupported encoding or a short buffer.
cv::Mat FromImage(const sensor_msgs::Image& msg);

inline Eigen::Vector3d Position(const geometry_msgs::PoseStamped& msg) {
  return {msg.pose.position.x, msg.pose.position.y, msg.pose.position.z};
}
inline Eigen::Vector3d Position(const geometry_msgs::TransformStamped& msg) {
  return {msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z};
}

inline Eigen::Quaterniond Orientation(const geometry_msgs::PoseStamped& msg) {
  const auto& q = msg.pose.orientation;
  return {q.w, q.x, q.y, q.z};
}
inline Eigen::Quaterniond Orientation(const geometry_msgs::TransformStamped& msg) {
  const auto& q = msg.transform.rotation;
  return {q.w, q.x, q.y, q.z};
}

/// The gripper's opening angle (position[0]); NaN if the message has no position.
double GripperAngle(const sensor_msgs::JointState& msg);

/// A dVRK foot pedal: buttons[0] is 1 while pressed, 0 released, and 2 for a quick tap (dVRK 2.x
/// sends it for a press shorter than its debounce). No buttons reads as released.
PedalEvent FromJoy(const sensor_msgs::Joy& msg);

}  // namespace keepout::ros_node
