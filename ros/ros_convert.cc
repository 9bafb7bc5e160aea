#include "ros/ros_convert.h"

#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "keepout/common/error.h"
#include "keepout/common/read_limits.h"

namespace keepout::ros_node {

PointCloud FromPointCloud2(const sensor_msgs::PointCloud2& msg) {
  if (msg.is_bigendian) throw InputError("PointCloud2: big-endian clouds are not supported");
  std::uint32_t offset[3];
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    bool found = false;
    for (const auto& field : msg.fields) {
      if (field.name != names[k]) continue;
      if (field.datatype != sensor_msgs::PointField::FLOAT32)
        throw InputError(std::string("PointCloud2: field '") + names[k] +
                         "' must be FLOAT32 (datatype 7), got datatype " +
                         std::to_string(field.datatype));
      // In 64 bits: an offset near 2^32 must not wrap round to a small one.
      if (std::uint64_t{field.offset} + 4 > msg.point_step)
        throw InputError(std::string("PointCloud2: field '") + names[k] +
                         "' lies beyond point_step " + std::to_string(msg.point_step));
      offset[k] = field.offset;
      found = true;
    }
    if (!found)
      throw InputError(std::string("PointCloud2: no '") + names[k] +
                       "' field (is this an organised xyz cloud?)");
  }
  const std::size_t width = msg.width, height = msg.height;
  if (width == 0 || height == 0) throw InputError("PointCloud2: the cloud is empty (0 points)");
  if (static_cast<std::size_t>(msg.row_step) < width * msg.point_step)
    throw InputError("PointCloud2: row_step " + std::to_string(msg.row_step) +
                     " < width x point_step");
  if (msg.data.size() < height * static_cast<std::size_t>(msg.row_step))
    throw InputError("PointCloud2: " + std::to_string(msg.data.size()) + " bytes of data for " +
                     std::to_string(height) + " rows of " + std::to_string(msg.row_step));
  CheckPointCount(width * height, "PointCloud2: width x height");
  std::vector<Eigen::Vector3f> points(width * height);
  for (std::size_t r = 0; r < height; ++r) {
    const std::uint8_t* row = msg.data.data() + r * msg.row_step;
    for (std::size_t c = 0; c < width; ++c) {
      const std::uint8_t* p = row + c * msg.point_step;
      float xyz[3];
      for (int k = 0; k < 3; ++k) std::memcpy(&xyz[k], p + offset[k], 4);
      points[r * width + c] = {xyz[0], xyz[1], xyz[2]};
    }
  }
  return height > 1 ? PointCloud::Organized(width, height, std::move(points))
                    : PointCloud::Unorganized(std::move(points));
}

CameraModel FromCameraInfo(const sensor_msgs::CameraInfo& msg) {
  CameraModel camera;
  camera.width = static_cast<int>(msg.width);
  camera.height = static_cast<int>(msg.height);
  camera.fx = msg.K[0];
  camera.skew = msg.K[1];
  camera.cx = msg.K[2];
  camera.fy = msg.K[4];
  camera.cy = msg.K[5];
  camera.distortion.assign(msg.D.begin(), msg.D.end());
  if (msg.distortion_model == "plumb_bob" || (msg.distortion_model.empty() && !msg.D.empty()))
    camera.distortion_model = DistortionModel::kPlumbBob;
  else if (msg.distortion_model == "rational_polynomial")
    camera.distortion_model = DistortionModel::kRationalPolynomial;
  else if (msg.distortion_model.empty() || msg.distortion_model == "none")
    camera.distortion_model = DistortionModel::kNone;
  else
    throw InputError("camera_info: distortion_model '" + msg.distortion_model +
                     "' is not supported (plumb_bob, rational_polynomial or none)");
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) camera.rectification(r, c) = msg.R[3 * r + c];
  if (camera.rectification.isZero()) camera.rectification.setIdentity();
  bool has_p = false;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      camera.projection(r, c) = msg.P[4 * r + c];
      has_p |= msg.P[4 * r + c] != 0;
    }
  if (!has_p) camera.projection.setConstant(NAN);
  try {
    camera.Validate();
  } catch (const InputError& e) {
    throw InputError(std::string("camera_info: ") + e.what());
  }
  return has_p ? camera.Rectified() : camera;
}

cv::Mat FromImage(const sensor_msgs::Image& msg) {
  int type = 0, code = -1;
  if (msg.encoding == "bgr8") {
    type = CV_8UC3;
  } else if (msg.encoding == "rgb8") {
    type = CV_8UC3;
    code = cv::COLOR_RGB2BGR;
  } else if (msg.encoding == "bgra8") {
    type = CV_8UC4;
    code = cv::COLOR_BGRA2BGR;
  } else if (msg.encoding == "rgba8") {
    type = CV_8UC4;
    code = cv::COLOR_RGBA2BGR;
  } else if (msg.encoding == "mono8") {
    type = CV_8UC1;
    code = cv::COLOR_GRAY2BGR;
  } else {
    throw InputError("image encoding '" + msg.encoding +
                     "' is not supported (bgr8, rgb8, bgra8, rgba8, mono8)");
  }
  if (msg.width == 0 || msg.height == 0) throw InputError("image: empty (0 pixels)");
  // Far above any endoscope, and within what cv::Mat's int sizes hold.
  constexpr std::uint32_t kMaxSide = 32768;
  if (msg.width > kMaxSide || msg.height > kMaxSide)
    throw InputError("image: " + std::to_string(msg.width) + " x " + std::to_string(msg.height) +
                     " pixels is larger than " + std::to_string(kMaxSide) + " on a side");
  // In 64 bits: width x element size must not wrap round to fit under step.
  if (msg.step < std::uint64_t{msg.width} * static_cast<std::uint64_t>(CV_ELEM_SIZE(type)) ||
      msg.data.size() < static_cast<std::size_t>(msg.step) * msg.height)
    throw InputError("image: data shorter than height x step (" + std::to_string(msg.height) +
                     " x " + std::to_string(msg.step) + " for " + std::to_string(msg.width) +
                     " pixels a row, " + std::to_string(msg.data.size()) + " bytes)");
  const cv::Mat view(static_cast<int>(msg.height), static_cast<int>(msg.width), type,
                     const_cast<std::uint8_t*>(msg.data.data()), msg.step);
  cv::Mat bgr;
  if (code < 0)
    bgr = view.clone();
  else
    cv::cvtColor(view, bgr, code);
  return bgr;
}

double GripperAngle(const sensor_msgs::JointState& msg) {
  return msg.position.empty() ? NAN : msg.position[0];
}

PedalEvent FromJoy(const sensor_msgs::Joy& msg) {
  if (msg.buttons.empty() || msg.buttons[0] == 0) return PedalEvent::kReleased;
  return msg.buttons[0] == 2 ? PedalEvent::kTapped : PedalEvent::kPressed;
}

}  // namespace keepout::ros_node
