#pragma once

// crtk_msgs/operating_state, the dVRK 2.x arms' CRTK state (/MTMR/operating_state), declared
// here because crtk_msgs is not packaged for Debian. The wire format, the type name and the MD5
// are crtk_msgs 1.x's (collaborative-robotics/crtk_msgs, msg/operating_state.msg):
//
//   Header header
//   string state      # DISABLED, ENABLED, PAUSED or FAULT
//   bool   is_homed
//   bool   is_busy
//
// The MD5 is roscpp's: md5 of "<md5 of std_msgs/Header> header\nstring state\nbool is_homed\n
// bool is_busy" (ros_convert_test recomputes it), so keepout_node connects to a real dVRK's
// publisher and a fake one alike.

#include <string>

#include <ros/message_traits.h>
#include <ros/serialization.h>
#include <std_msgs/Header.h>

namespace keepout::ros_node {

struct CrtkOperatingState {
  std_msgs::Header header;
  std::string state;
  bool is_homed = false;
  bool is_busy = false;
};
using CrtkOperatingStatePtr = boost::shared_ptr<CrtkOperatingState>;
using CrtkOperatingStateConstPtr = boost::shared_ptr<const CrtkOperatingState>;

/// The message definition roscpp sends in the connection header, comments stripped.
inline const char* CrtkOperatingStateDefinition() {
  return "Header  header\n"
         "string  state\n"
         "bool    is_homed\n"
         "bool    is_busy\n"
         "\n"
         "================================================================================\n"
         "MSG: std_msgs/Header\n"
         "uint32 seq\n"
         "time stamp\n"
         "string frame_id\n";
}

}  // namespace keepout::ros_node

namespace ros {
namespace message_traits {

template <>
struct MD5Sum<keepout::ros_node::CrtkOperatingState> {
  static const char* value() { return "b1bd4021639d9d9c5fbfff78d6ff3158"; }
  static const char* value(const keepout::ros_node::CrtkOperatingState&) { return value(); }
};
template <>
struct DataType<keepout::ros_node::CrtkOperatingState> {
  static const char* value() { return "crtk_msgs/operating_state"; }
  static const char* value(const keepout::ros_node::CrtkOperatingState&) { return value(); }
};
template <>
struct Definition<keepout::ros_node::CrtkOperatingState> {
  static const char* value() { return keepout::ros_node::CrtkOperatingStateDefinition(); }
  static const char* value(const keepout::ros_node::CrtkOperatingState&) { return value(); }
};
template <>
struct HasHeader<keepout::ros_node::CrtkOperatingState> : TrueType {};

}  // namespace message_traits

namespace serialization {

template <>
struct Serializer<keepout::ros_node::CrtkOperatingState> {
  template <typename Stream, typename T>
  inline static void allInOne(Stream& stream, T m) {
    stream.next(m.header);
    stream.next(m.state);
    stream.next(m.is_homed);
    stream.next(m.is_busy);
  }
  ROS_DECLARE_ALLINONE_SERIALIZER
};

}  // namespace serialization
}  // namespace ros
