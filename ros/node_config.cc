#include "ros/node_config.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/stereo/stereo_depth.h"

namespace keepout::ros_node {
namespace {

// Reads one YAML map, remembering which keys were used so that the rest can be reported.
class MapReader {
 public:
  MapReader(const YAML::Node& node, std::string path) : node_(node), path_(std::move(path)) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      throw InputError(Where() + "expected a map of settings");
    // A key that is a list or a map is no setting's name (and yaml-cpp's lookups throw on it).
    if (node_ && node_.IsMap()) {
      for (const auto& entry : node_) {
        if (!entry.first.IsScalar())
          throw InputError(Where() + "a setting's name must be a word, got '" +
                           Dump(entry.first) + "'");
      }
    }
  }

  template <typename T>
  void Get(const std::string& key, T* value) {
    const YAML::Node child = Take(key);
    if (!child) return;
    try {
      *value = child.as<T>();
    } catch (const YAML::Exception&) {
      throw InputError(Key(key) + ": expected " + TypeName<T>() + ", got '" + Dump(child) + "'");
    }
    if constexpr (std::is_floating_point_v<T>)
      if (!std::isfinite(*value)) throw InputError(Key(key) + ": must be finite");
  }

  void Numbers(const std::string& key, std::size_t count, double* out) {
    const YAML::Node child = Take(key);
    if (!child) return;
    if (!child.IsSequence() || child.size() != count)
      throw InputError(Key(key) + ": expected a list of " + std::to_string(count) +
                       " numbers, got '" + Dump(child) + "'");
    for (std::size_t i = 0; i < count; ++i) {
      try {
        out[i] = child[i].as<double>();
      } catch (const YAML::Exception&) {
        throw InputError(Key(key) + "[" + std::to_string(i) + "]: expected a number, got '" +
                         Dump(child[i]) + "'");
      }
      if (!std::isfinite(out[i]))
        throw InputError(Key(key) + "[" + std::to_string(i) + "]: must be finite");
    }
  }

  /// One of `choices` (case as written).
  void Choice(const std::string& key, const std::vector<std::string>& choices, std::string* out) {
    std::string value = *out;
    Get(key, &value);
    for (const auto& c : choices)
      if (value == c) {
        *out = value;
        return;
      }
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
    throw InputError(Key(key) + ": '" + value + "' is not one of " + list);
  }

  MapReader Sub(const std::string& key) { return MapReader(Take(key), Key(key)); }

  /// @throws InputError for the first key nobody asked for.
  void Finish() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& entry : node_) {
      const std::string key = entry.first.as<std::string>();
      if (!used_.count(key)) throw InputError(Key(key) + ": unknown setting (a typo?)");
    }
  }

 private:
  YAML::Node Take(const std::string& key) {
    used_.insert(key);
    if (!node_ || !node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node child = node_[key];
    if (!child || child.IsNull()) return YAML::Node(YAML::NodeType::Undefined);
    return child;
  }
  std::string Where() const { return path_.empty() ? "" : path_ + ": "; }
  std::string Key(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  static std::string Dump(const YAML::Node& node) {
    YAML::Emitter out;
    out << YAML::Flow << node;
    return out.c_str();
  }
  template <typename T>
  static const char* TypeName() {
    if constexpr (std::is_same_v<T, bool>)
      return "true or false";
    else if constexpr (std::is_integral_v<T>)
      return "an integer";
    else if constexpr (std::is_floating_point_v<T>)
      return "a number";
    else
      return "a string";
  }

  YAML::Node node_;
  std::string path_;
  std::set<std::string> used_;
};

}  // namespace

void NodeConfig::ResolveTopics() {
  const bool v2 = profile == Profile::kDvrk2;
  const std::string m = v2 ? "/" + mtm : "/dvrk/" + mtm;
  const std::string p = v2 ? "/" + psm : "/dvrk/" + psm;
  const std::string pedals = v2 ? "/footpedals/" : "/dvrk/footpedals/";
  auto fill = [](std::string* topic, const std::string& value) {
    if (topic->empty()) *topic = value;
  };
  fill(&topics.mtm_pose, v2 ? m + "/measured_cp" : m + "/position_cartesian_current");
  fill(&topics.gripper, v2 ? m + "/gripper/measured_js" : m + "/state_gripper_current");
  fill(&topics.clutch, pedals + "clutch");
  fill(&topics.coag, pedals + "coag");
  fill(&topics.camera_pedal, pedals + "camera");
  fill(&topics.psm_pose, v2 ? p + "/measured_cp" : p + "/position_cartesian_current");
  if (v2)
    fill(&topics.wrench, through_teleop ? "/" + mtm + "_" + psm + "/following/mtm/body/servo_cf"
                                        : m + "/body/servo_cf");
  else
    fill(&topics.wrench, m + "/set_wrench_body");
  fill(&topics.wrench_orientation_absolute,
       v2 ? m + "/body/set_cf_orientation_absolute" : m + "/set_wrench_body_orientation_absolute");
  const std::string teleop = "/" + mtm + "_" + psm;
  fill(&topics.master_state, v2 ? m + "/operating_state" : "none");
  fill(&topics.following, v2 && through_teleop ? teleop + "/following" : "none");
  fill(&topics.gravity_compensation,
       v2 && !through_teleop ? m + "/use_gravity_compensation" : "none");
  fill(&topics.teleop_enable, v2 ? "/console/teleop/enable" : "/dvrk/console/teleop/enable");
  fill(&topics.teleop_enabled, v2 ? "/console/teleop/enabled" : "/dvrk/console/teleop/enabled");
  fill(&topics.guard_input, "/keepout/guard/" + mtm + "/" + (v2 ? "servo_cf" : "set_wrench_body"));
  fill(&topics.cloud, "/stereo/points2");
  fill(&topics.camera_info, "/stereo/left/camera_info");
  if (stereo_input) {
    fill(&topics.left_image, "/stereo/left/image_rect");
    fill(&topics.right_image, "/stereo/right/image_rect");
    fill(&topics.right_camera_info, "/stereo/right/camera_info");
  }
}

LiveConsoleConfig NodeConfig::ToLiveConsoleConfig() const {
  LiveConsoleConfig c;
  c.console = console;
  c.frames = {X_CP, R_MC, motion_scale, master_max_age_s};
  c.stereo_input = stereo_input;
  c.stereo.num_disparities = stereo_num_disparities;
  c.stereo.block_size = stereo_block_size;
  c.pose_max_age_s = haptics.watchdog.max_age_s;
  c.teleop_pause =
      teleop_pause && topics.teleop_enable != "none" && topics.teleop_enabled != "none";
  c.sources = {topics.psm_pose,   topics.cloud,       topics.camera_info,  topics.right_camera_info,
               topics.left_image, topics.right_image, topics.master_state, topics.following};
  return c;
}

void NodeConfig::Validate() const {
  const double close = console.pointer.close_below_rad;
  Require(close > 0 && close < 0.8, "pointer.gripper_close_below_rad",
          "in (0, 0.8) rad (the dVRK gripper's range)", close);
  console.Validate("pointer");
  haptics.Validate("haptics");
  RequireAbove("frames.motion_scale", motion_scale, 0);
  RequireAbove("haptics.master_max_age_s", master_max_age_s, 0);
  RequireAbove("publish.distance_rate_hz", distance_rate_hz, 0);
  RequireAbove("publish.marker_rate_hz", marker_rate_hz, 0);
  RequireAbove("publish.overlay_full_scale_m", overlay_full_scale_m, 0);
  const Eigen::Matrix3d R = X_CP.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    throw InputError("frames.X_CP: the upper-left 3x3 must be a rotation");
  if ((R_MC.transpose() * R_MC - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      R_MC.determinant() < 0)
    throw InputError("frames.R_MC must be a rotation");
  if (stereo_input) {
    SgbmParams sgbm;
    sgbm.num_disparities = stereo_num_disparities;
    sgbm.block_size = stereo_block_size;
    sgbm.Validate("stereo");
  }
  for (const std::string* topic :
       {&topics.mtm_pose, &topics.gripper, &topics.psm_pose, &topics.wrench, &topics.cloud,
        &topics.camera_info, &topics.state, &topics.guard_input})
    if (topic->empty() || (*topic)[0] != '/')
      throw InputError("topic '" + *topic + "' must be an absolute name starting with '/'");
  for (const auto& [key, topic] : std::initializer_list<std::pair<const char*, const std::string*>>{
           {"topics.master_state", &topics.master_state},
           {"topics.following", &topics.following},
           {"topics.gravity_compensation", &topics.gravity_compensation},
           {"topics.teleop_enable", &topics.teleop_enable},
           {"topics.teleop_enabled", &topics.teleop_enabled}})
    if (*topic != "none" && (topic->empty() || (*topic)[0] != '/'))
      throw InputError(std::string(key) + ": '" + *topic +
                       "' must be an absolute name starting with '/', or none");
}

NodeConfig DefaultNodeConfig() { return ParseNodeConfig(YAML::Node()); }

NodeConfig ParseNodeConfig(const YAML::Node& root) {
  NodeConfig c;
  MapReader top(root, "");
  std::string profile = "dvrk2";
  top.Choice("profile", {"dvrk2", "dvrk1"}, &profile);
  c.profile = profile == "dvrk2" ? Profile::kDvrk2 : Profile::kDvrk1;
  c.wrench_stamped = c.profile == Profile::kDvrk2;
  top.Get("mtm", &c.mtm);
  top.Get("psm", &c.psm);
  if (c.mtm.empty() || c.psm.empty()) throw InputError("mtm and psm must name the arms");
  c.console.pointer.workspace =
      c.mtm == "MTML" ? MasterWorkspace::LeftMtm() : MasterWorkspace::RightMtm();
  std::string pose_type = "PoseStamped";
  top.Choice("pose_type", {"PoseStamped", "TransformStamped"}, &pose_type);
  c.pose_is_transform = pose_type == "TransformStamped";
  std::string wrench_type = c.wrench_stamped ? "WrenchStamped" : "Wrench";
  top.Choice("wrench_type", {"WrenchStamped", "Wrench"}, &wrench_type);
  c.wrench_stamped = wrench_type == "WrenchStamped";
  // dVRK 2.2 on (PoseStamped poses) composes an outside wrench with its teleoperation: through
  // it by default, so that the node never fights the teleoperation for the MTM.
  c.through_teleop = c.profile == Profile::kDvrk2 && !c.pose_is_transform;
  top.Get("through_teleop", &c.through_teleop);
  if (c.through_teleop && c.profile != Profile::kDvrk2)
    throw InputError("through_teleop: dVRK 1.x has no /MTMR_PSM1/following/mtm/body/servo_cf");
  top.Get("teleop_pause", &c.teleop_pause);
  top.Get("guard", &c.guard);
  std::string input = "cloud";
  top.Choice("input", {"cloud", "stereo"}, &input);
  c.stereo_input = input == "stereo";
  MapReader stereo = top.Sub("stereo");
  stereo.Get("num_disparities", &c.stereo_num_disparities);
  stereo.Get("block_size", &c.stereo_block_size);
  stereo.Finish();

  MapReader topics = top.Sub("topics");
  Topics& t = c.topics;
  for (auto [key, field] : std::initializer_list<std::pair<const char*, std::string*>>{
           {"mtm_pose", &t.mtm_pose},
           {"gripper", &t.gripper},
           {"clutch", &t.clutch},
           {"coag", &t.coag},
           {"camera_pedal", &t.camera_pedal},
           {"psm_pose", &t.psm_pose},
           {"wrench", &t.wrench},
           {"wrench_orientation_absolute", &t.wrench_orientation_absolute},
           {"master_state", &t.master_state},
           {"following", &t.following},
           {"gravity_compensation", &t.gravity_compensation},
           {"teleop_enable", &t.teleop_enable},
           {"teleop_enabled", &t.teleop_enabled},
           {"guard_input", &t.guard_input},
           {"cloud", &t.cloud},
           {"camera_info", &t.camera_info},
           {"left_image", &t.left_image},
           {"right_image", &t.right_image},
           {"right_camera_info", &t.right_camera_info},
           {"state", &t.state},
           {"distance", &t.distance},
           {"volume", &t.volume},
           {"overlay_left", &t.overlay_left},
           {"overlay_right", &t.overlay_right}})
    topics.Get(key, field);
  topics.Finish();

  MapReader frames = top.Sub("frames");
  Eigen::Matrix<double, 4, 4, Eigen::RowMajor> X = Eigen::Matrix4d::Identity();
  frames.Numbers("X_CP", 16, X.data());
  if ((X.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw InputError("frames.X_CP: the last row must be 0 0 0 1");
  c.X_CP.matrix() = X;
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = Eigen::Matrix3d::Identity();
  frames.Numbers("R_MC", 9, R.data());
  c.R_MC = R;
  frames.Get("motion_scale", &c.motion_scale);
  frames.Finish();

  MapReader pointer = top.Sub("pointer");
  PointerConfig& pc = c.console.pointer;
  pointer.Get("gripper_close_below_rad", &pc.close_below_rad);
  pointer.Get("gripper_open_above_rad", &pc.open_above_rad);
  double ws[4] = {pc.workspace.x_min_m, pc.workspace.x_max_m, pc.workspace.y_min_m,
                  pc.workspace.y_max_m};
  pointer.Numbers("workspace", 4, ws);
  pc.workspace = {ws[0], ws[1], ws[2], ws[3]};
  pointer.Get("y_up", &pc.y_up);
  pointer.Get("min_vertex_spacing_px", &pc.min_vertex_spacing_px);
  pointer.Get("double_tap_s", &c.console.double_tap_s);
  pointer.Get("max_cloud_age_s", &c.console.max_cloud_age_s);
  pointer.Get("build_threads", &c.console.build_threads);
  pointer.Finish();

  MapReader haptics = top.Sub("haptics");
  HapticConfig& h = c.haptics;
  haptics.Get("rate_hz", &h.rate_hz);
  haptics.Get("kp", &h.law.kp_N_per_m);
  haptics.Get("kd", &h.law.kd_Ns_per_m);
  haptics.Get("max_force", &h.law.f_max_N);
  haptics.Get("margin_m", &h.law.margin_m);
  haptics.Get("thickness_m", &h.law.thickness_m);
  haptics.Get("jaw_length_m", &h.tool.jaw_length_m);
  haptics.Get("tool_radius_m", &h.tool.radius_m);
  haptics.Get("max_pose_age_s", &h.watchdog.max_age_s);
  haptics.Get("rearm_samples", &h.watchdog.rearm_samples);
  haptics.Get("ramp_s", &h.ramp_s);
  haptics.Get("velocity_cutoff_hz", &h.velocity_cutoff_hz);
  haptics.Get("passivity", &h.passivity.enabled);
  haptics.Get("realtime", &c.realtime);
  haptics.Get("master_max_age_s", &c.master_max_age_s);
  haptics.Finish();

  MapReader publish = top.Sub("publish");
  publish.Get("distance_rate_hz", &c.distance_rate_hz);
  publish.Get("marker_rate_hz", &c.marker_rate_hz);
  publish.Get("overlay_full_scale_m", &c.overlay_full_scale_m);
  publish.Finish();
  top.Finish();

  c.console.solid.thickness_m = h.law.thickness_m;  // one setting for the solid's depth
  c.ResolveTopics();
  c.Validate();
  return c;
}

NodeConfig ParseNodeConfigText(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source + ": not valid YAML (" + e.what() + ")");
  }
  try {
    return ParseNodeConfig(root);
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  } catch (const YAML::Exception& e) {  // anything the readers above did not word
    throw InputError(source + ": " + e.what());
  }
}

NodeConfig LoadNodeConfig(const std::string& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw InputError(path + ": is a directory, expected a YAML config file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the config file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(path + ": cannot read the config file");
  return ParseNodeConfigText(text.str(), path);
}

std::string DescribeNodeConfig(const NodeConfig& c) {
  std::ostringstream out;
  out << "profile " << (c.profile == Profile::kDvrk2 ? "dVRK 2.x (CRTK)" : "dVRK 1.x") << ", "
      << c.mtm << " + " << c.psm << "; in: " << c.topics.mtm_pose << " ("
      << (c.pose_is_transform ? "TransformStamped" : "PoseStamped") << "), " << c.topics.gripper
      << ", " << c.topics.clutch << ", " << c.topics.coag << ", " << c.topics.camera_pedal << ", "
      << c.topics.psm_pose << ", " << c.topics.cloud << " + " << c.topics.camera_info
      << (c.stereo_input
              ? " (input: stereo " + c.topics.left_image + " + " + c.topics.right_image + ")"
              : std::string())
      << "; force out: " << c.node_wrench_topic()
      << (c.guard ? " (keepout_guard relays it to " + c.topics.wrench + ")" : std::string()) << " ("
      << (c.wrench_stamped ? "WrenchStamped" : "Wrench") << ") at " << c.haptics.rate_hz
      << " Hz while a force may be due, gated on " << c.topics.master_state << " and "
      << c.topics.following;
  return out.str();
}

}  // namespace keepout::ros_node
