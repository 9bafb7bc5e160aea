#include "ros/ros_convert.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "ros/crtk_operating_state.h"
#include <gtest/gtest.h>
#include <ros/serialization.h>
#include <std_msgs/Header.h>

#include "keepout/common/error.h"

namespace keepout::ros_node {
namespace {

// A 3 x 2 cloud laid out as stereo_image_proc does (x y z then rgb, 16 bytes a point), with a
// NaN pixel and a row padding of 4 bytes.
sensor_msgs::PointCloud2 SmallCloud() {
  sensor_msgs::PointCloud2 msg;
  msg.width = 3;
  msg.height = 2;
  msg.point_step = 16;
  msg.row_step = 3 * 16 + 4;
  for (const char* name : {"x", "y", "z", "rgb"}) {
    sensor_msgs::PointField f;
    f.name = name;
    f.offset = static_cast<std::uint32_t>(4 * msg.fields.size());
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    msg.fields.push_back(f);
  }
  msg.data.assign(std::size_t{msg.row_step} * 2, 0);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) {
      const float xyz[3] = {static_cast<float>(c), static_cast<float>(r),
                            (r == 1 && c == 2) ? NAN : 0.5f + static_cast<float>(c)};
      std::memcpy(&msg.data[r * msg.row_step + c * msg.point_step], xyz, 12);
    }
  return msg;
}

TEST(RosConvertTest, PointCloud2KeepsTheGridThePaddingAndTheHoles) {
  const PointCloud cloud = FromPointCloud2(SmallCloud());
  ASSERT_TRUE(cloud.organized());
  EXPECT_EQ(cloud.width, 3u);
  EXPECT_EQ(cloud.height, 2u);
  EXPECT_EQ(cloud.points[1], Eigen::Vector3f(1, 0, 1.5f));  // row 0, col 1
  EXPECT_EQ(cloud.points[3], Eigen::Vector3f(0, 1, 0.5f));  // row 1, col 0 (after the padding)
  EXPECT_TRUE(std::isnan(cloud.points[5].z()));

  // Field order does not matter: z first.
  sensor_msgs::PointCloud2 swapped = SmallCloud();
  std::swap(swapped.fields[0].offset, swapped.fields[2].offset);
  EXPECT_EQ(FromPointCloud2(swapped).points[1], Eigen::Vector3f(1.5f, 0, 1));
}

TEST(RosConvertTest, PointCloud2ErrorsNameTheProblem) {
  auto expect_error = [](const sensor_msgs::PointCloud2& msg, const std::string& words) {
    try {
      FromPointCloud2(msg);
      ADD_FAILURE() << "accepted: " << words;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  auto no_z = SmallCloud();
  no_z.fields.erase(no_z.fields.begin() + 2);
  expect_error(no_z, "no 'z' field");
  auto doubles = SmallCloud();
  doubles.fields[0].datatype = sensor_msgs::PointField::FLOAT64;
  expect_error(doubles, "must be FLOAT32");
  auto short_data = SmallCloud();
  short_data.data.resize(20);
  expect_error(short_data, "bytes of data");
  auto big = SmallCloud();
  big.is_bigendian = true;
  expect_error(big, "big-endian");
  auto empty = SmallCloud();
  empty.width = 0;
  expect_error(empty, "empty");
  // An offset whose offset + 4 wraps round 2^32 to 0 lies beyond the point, not at its start
  // (it segfaulted the node and keepout replay).
  auto wrapped = SmallCloud();
  wrapped.fields[1].offset = 0xFFFFFFFCu;
  expect_error(wrapped, "field 'y' lies beyond point_step 16");
}

TEST(RosConvertTest, ImageSizesAreCheckedBeforeTheyReachOpenCv) {
  auto expect_error = [](const sensor_msgs::Image& msg, const std::string& words) {
    try {
      FromImage(msg);
      ADD_FAILURE() << "accepted: " << words;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  sensor_msgs::Image ok;
  ok.encoding = "rgb8";
  ok.width = 2;
  ok.height = 2;
  ok.step = 6;
  ok.data = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  const cv::Mat bgr = FromImage(ok);
  ASSERT_EQ(bgr.cols, 2);
  EXPECT_EQ(bgr.at<cv::Vec3b>(1, 1), cv::Vec3b(12, 11, 10));  // RGB to BGR
  // 2^30 + 1 pixels of 4 bytes is 4 bytes modulo 2^32: it must not pass for a step of 8 (it
  // crashed cv::cvtColor).
  sensor_msgs::Image wrapped = ok;
  wrapped.encoding = "rgba8";
  wrapped.width = (1u << 30) + 1;
  wrapped.height = 1;
  wrapped.step = 8;
  wrapped.data.assign(8, 0);
  expect_error(wrapped, "larger than 32768 on a side");
  wrapped.width = 3;  // 12 bytes a row, 8 declared
  expect_error(wrapped, "data shorter than height x step");
  sensor_msgs::Image tall = ok;
  tall.height = 40000;
  expect_error(tall, "larger than 32768");
}

TEST(RosConvertTest, CameraInfoGivesTheRectifiedCameraOfTheCloudsPixels) {
  sensor_msgs::CameraInfo info;
  info.width = 640;
  info.height = 480;
  info.distortion_model = "plumb_bob";
  info.D = {-0.3, 0.1, 0, 0, 0};
  info.K = {700, 0, 320, 0, 705, 240, 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {650, 0, 310, -3.25, 0, 650, 235, 0, 0, 0, 1, 0};
  const CameraModel camera = FromCameraInfo(info);
  EXPECT_EQ(camera.width, 640);
  EXPECT_DOUBLE_EQ(camera.fx, 650);
  EXPECT_DOUBLE_EQ(camera.cy, 235);
  EXPECT_FALSE(camera.HasDistortion());
  // Without P: K and D as they are.
  info.P.fill(0);
  const CameraModel raw = FromCameraInfo(info);
  EXPECT_DOUBLE_EQ(raw.fx, 700);
  EXPECT_TRUE(raw.HasDistortion());
  info.K[0] = -1;
  EXPECT_THROW(FromCameraInfo(info), InputError);
  info.K[0] = 700;
  info.distortion_model = "fisheye";
  EXPECT_THROW(FromCameraInfo(info), InputError);
}

TEST(RosConvertTest, PedalsAndGripper) {
  sensor_msgs::Joy joy;
  EXPECT_EQ(FromJoy(joy), PedalEvent::kReleased);
  joy.buttons = {1};
  EXPECT_EQ(FromJoy(joy), PedalEvent::kPressed);
  joy.buttons = {2};
  EXPECT_EQ(FromJoy(joy), PedalEvent::kTapped);
  joy.buttons = {0, 1};
  EXPECT_EQ(FromJoy(joy), PedalEvent::kReleased);
  sensor_msgs::JointState js;
  EXPECT_TRUE(std::isnan(GripperAngle(js)));
  js.position = {0.3};
  EXPECT_EQ(GripperAngle(js), 0.3);
}

// crtk_msgs/operating_state's MD5 as genmsg computes it (the message text with the embedded
// Header replaced by Header's own MD5), by coreutils' md5sum: a real dVRK's publisher connects
// only if this matches.
TEST(CrtkOperatingState, Md5IsGenmsgsOfTheDefinition) {
  const std::string text = std::string(ros::message_traits::md5sum<std_msgs::Header>()) +
                           " header\nstring state\nbool is_homed\nbool is_busy";
  const auto path = std::filesystem::temp_directory_path() /
                    ("keepout_crtk_md5_" + std::to_string(::getpid()) + ".txt");
  std::ofstream(path, std::ios::binary) << text;
  FILE* pipe = ::popen(("md5sum " + path.string()).c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char digest[33] = {};
  ASSERT_EQ(std::fread(digest, 1, 32, pipe), 32u);
  ::pclose(pipe);
  std::filesystem::remove(path);
  EXPECT_STREQ(ros::message_traits::md5sum<CrtkOperatingState>(), digest);
  EXPECT_STREQ(ros::message_traits::datatype<CrtkOperatingState>(), "crtk_msgs/operating_state");
}

// The wire layout, byte by byte: Header (seq, stamp sec, nsec, frame_id), state, two bools.
TEST(CrtkOperatingState, SerialisesAsTheRosWireFormat) {
  CrtkOperatingState m;
  m.header.seq = 7;
  m.header.stamp = ros::Time(5, 6);
  m.header.frame_id = "f";
  m.state = "ENABLED";
  m.is_homed = true;
  m.is_busy = false;
  const std::uint32_t n = ros::serialization::serializationLength(m);
  std::vector<std::uint8_t> bytes(n);
  ros::serialization::OStream out(bytes.data(), n);
  ros::serialization::serialize(out, m);
  // clang-format off
  const std::vector<std::uint8_t> expected = {
      7, 0, 0, 0,                                     // header.seq
      5, 0, 0, 0, 6, 0, 0, 0,                         // header.stamp: sec, nsec
      1, 0, 0, 0, 'f',                                // header.frame_id: length, bytes
      7, 0, 0, 0, 'E', 'N', 'A', 'B', 'L', 'E', 'D',  // state
      1, 0};                                          // is_homed, is_busy
  // clang-format on
  EXPECT_EQ(bytes, expected);
  CrtkOperatingState back;
  ros::serialization::IStream in(bytes.data(), n);
  ros::serialization::deserialize(in, back);
  EXPECT_EQ(back.state, "ENABLED");
  EXPECT_TRUE(back.is_homed);
  EXPECT_FALSE(back.is_busy);
  EXPECT_EQ(back.header.stamp, ros::Time(5, 6));
}

}  // namespace
}  // namespace keepout::ros_node
