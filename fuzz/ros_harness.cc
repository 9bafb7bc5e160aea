// The node's harnesses: its YAML config, and the messages it converts. Built where ROS 1 is
// (C++17, as every translation unit that includes a ROS header).

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "fuzz/checks.h"
#include "fuzz/harness.h"
#include "ros/crtk_operating_state.h"
#include "ros/node_config.h"
#include "ros/ros_convert.h"

#include "keepout/common/error.h"

namespace keepout::fuzz {
namespace {

// Reads fixed-size fields from the front of the input; past its end they read as zero, so any
// input makes some message.
class Reader {
 public:
  explicit Reader(std::string_view bytes) : bytes_(bytes) {}
  template <typename T>
  T Get() {
    T value{};
    const std::size_t n = std::min(sizeof(T), bytes_.size() - at_);
    std::memcpy(&value, bytes_.data() + at_, n);
    at_ += n;
    return value;
  }
  std::vector<std::uint8_t> Rest() {
    std::vector<std::uint8_t> rest(bytes_.begin() + static_cast<std::ptrdiff_t>(at_), bytes_.end());
    at_ = bytes_.size();
    return rest;
  }

 private:
  std::string_view bytes_;
  std::size_t at_ = 0;
};

const char* const kFieldNames[] = {"x", "y", "z", "rgb", "intensity"};
const char* const kEncodings[] = {"bgr8", "rgb8", "bgra8", "rgba8", "mono8", "mono16", "32FC1", ""};
const char* const kModels[] = {"plumb_bob", "rational_polynomial", "equidistant", ""};

int PointCloud2(Reader& in) {
  sensor_msgs::PointCloud2 msg;
  msg.height = in.Get<std::uint32_t>();
  msg.width = in.Get<std::uint32_t>();
  msg.point_step = in.Get<std::uint32_t>();
  msg.row_step = in.Get<std::uint32_t>();
  msg.is_bigendian = in.Get<std::uint8_t>() & 1;
  const int fields = in.Get<std::uint8_t>() % 9;
  for (int i = 0; i < fields; ++i) {
    sensor_msgs::PointField f;
    f.name = kFieldNames[in.Get<std::uint8_t>() % 5];
    f.offset = in.Get<std::uint32_t>();
    f.datatype = in.Get<std::uint8_t>();
    f.count = in.Get<std::uint32_t>();
    msg.fields.push_back(f);
  }
  msg.data = in.Rest();
  return Tolerate([&] {
    const PointCloud cloud = ros_node::FromPointCloud2(msg);
    Expect(cloud.size() == std::size_t{msg.width} * msg.height, "PointCloud2: points != w x h");
    Expect(cloud.organized() == (msg.height > 1), "PointCloud2: organisation");
  });
}

int Image(Reader& in) {
  sensor_msgs::Image msg;
  msg.height = in.Get<std::uint32_t>();
  msg.width = in.Get<std::uint32_t>();
  msg.step = in.Get<std::uint32_t>();
  msg.encoding = kEncodings[in.Get<std::uint8_t>() % 8];
  msg.is_bigendian = in.Get<std::uint8_t>() & 1;
  msg.data = in.Rest();
  return Tolerate([&] {
    const cv::Mat bgr = ros_node::FromImage(msg);
    Expect(bgr.cols == static_cast<int>(msg.width) && bgr.rows == static_cast<int>(msg.height) &&
               bgr.type() == CV_8UC3,
           "Image: not a w x h BGR image");
  });
}

int CameraInfo(Reader& in) {
  sensor_msgs::CameraInfo msg;
  msg.height = in.Get<std::uint32_t>();
  msg.width = in.Get<std::uint32_t>();
  msg.distortion_model = kModels[in.Get<std::uint8_t>() % 4];
  msg.D.resize(in.Get<std::uint8_t>() % 16);
  for (double& d : msg.D) d = in.Get<double>();
  for (double& k : msg.K) k = in.Get<double>();
  for (double& r : msg.R) r = in.Get<double>();
  for (double& p : msg.P) p = in.Get<double>();
  return Tolerate([&] { ros_node::FromCameraInfo(msg).Validate(); });
}

}  // namespace

int NodeConfig(std::string_view bytes) {
  return Tolerate([&] {
           const ros_node::NodeConfig config =
               ros_node::ParseNodeConfigText(std::string(bytes), "config");
           config.Validate();  // what the parser returns is valid
           (void)ros_node::DescribeNodeConfig(config);
         }) |
         Tolerate([&] {
           // The same bytes as dvrk_camera_registration's JSON: what it returns is a rigid
           // transform in metres (the reader refuses the rest).
           for (const char* convention : {"open-cv", "dVRK"}) {
             const Eigen::Isometry3d X = ros_node::ParseCameraRegistration(
                 std::string(bytes), convention, "registration: ");
             const Eigen::Matrix3d R = X.linear();
             Expect(X.matrix().allFinite(), "registration: a non-finite transform");
             Expect((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-4 &&
                        R.determinant() > 0,
                    "registration: not a rotation");
             Expect(X.translation().norm() <= 2.0, "registration: more than 2 m");
           }
         });
}

// crtk_msgs/operating_state off the wire (ros/crtk_operating_state.h's serializer): a short or
// lying input is a StreamOverrunException, never a read past the buffer.
int OperatingState(Reader& in) {
  std::vector<std::uint8_t> wire = in.Rest();
  wire.push_back(0);  // roscpp's buffers are never null (an empty vector's data() may be); the
  wire.pop_back();    // capacity keeps data() valid, the size is the input's
  ros_node::CrtkOperatingState msg;
  try {
    ros::serialization::IStream stream(wire.data(), static_cast<std::uint32_t>(wire.size()));
    ros::serialization::deserialize(stream, msg);
  } catch (const ros::serialization::StreamOverrunException&) {
    return 0;
  }
  Expect(msg.state.size() + 4 + 12 + 4 + msg.header.frame_id.size() + 2 <= wire.size(),
         "operating_state: fields longer than the message");
  return 0;
}

int RosMessages(std::string_view bytes) {
  Reader in(bytes);
  const std::uint8_t kind = in.Get<std::uint8_t>();
  if (kind == 0xff) return OperatingState(in);  // (the other kinds keep their seeds' mapping)
  switch (kind % 3) {
    case 0:
      return PointCloud2(in);
    case 1:
      return Image(in);
    default:
      return CameraInfo(in);
  }
}

}  // namespace keepout::fuzz
