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
#include "keepout/sim/nephrectomy_trial.h"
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
          throw InputError(Where() + "a setting's name must be a word, got '" + Dump(entry.first) +
                           "'");
      }
    }
  }

  /// Whether the key is set (without reading it).
  bool Has(const std::string& key) const {
    if (!node_ || !node_.IsMap()) return false;
    const YAML::Node& node = node_;
    return static_cast<bool>(node[key]);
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
  /// The key's node as it is (undefined if unset), marked as used.
  YAML::Node Raw(const std::string& key) { return Take(key); }
  std::string KeyName(const std::string& key) const { return Key(key); }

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

// The topics of one master-tool pair from its arms' names, for the fields left empty.
struct PairTopics {
  std::string *mtm_pose, *gripper, *psm_pose, *wrench, *wrench_orientation_absolute, *master_state,
      *following, *gravity_compensation, *guard_input;
};
void FillPairTopics(Profile profile, bool through_teleop, const std::string& mtm,
                    const std::string& psm, const PairTopics& t) {
  const bool v2 = profile != Profile::kDvrk1;
  const std::string m = v2 ? "/" + mtm : "/dvrk/" + mtm;
  const std::string p = v2 ? "/" + psm : "/dvrk/" + psm;
  auto fill = [](std::string* topic, const std::string& value) {
    if (topic->empty()) *topic = value;
  };
  fill(t.mtm_pose, v2 ? m + "/measured_cp" : m + "/position_cartesian_current");
  fill(t.gripper, v2 ? m + "/gripper/measured_js" : m + "/state_gripper_current");
  fill(t.psm_pose, v2 ? p + "/measured_cp" : p + "/position_cartesian_current");
  if (v2)
    fill(t.wrench, through_teleop ? "/" + mtm + "_" + psm + "/following/mtm/body/servo_cf"
                                  : m + "/body/servo_cf");
  else
    fill(t.wrench, m + "/set_wrench_body");
  fill(t.wrench_orientation_absolute,
       v2 ? m + "/body/set_cf_orientation_absolute" : m + "/set_wrench_body_orientation_absolute");
  const std::string teleop = "/" + mtm + "_" + psm;
  fill(t.master_state, v2 ? m + "/operating_state" : "none");
  fill(t.following, v2 && through_teleop ? teleop + "/following" : "none");
  fill(t.gravity_compensation, v2 && !through_teleop ? m + "/use_gravity_compensation" : "none");
  fill(t.guard_input, "/keepout/guard/" + mtm + "/" + (v2 ? "servo_cf" : "set_wrench_body"));
}

// Where one PSM's poses come from, relative to the left camera (frames: or an arm's frames:).
struct FramesChoice {
  Eigen::Isometry3d X_CP = Eigen::Isometry3d::Identity();
  FramesSource source = FramesSource::kMissing;
  std::string origin = "none";
};
// Reads identity, psm_in_camera, registration (+ registration_convention) and X_CP from
// `frames`, whose keys are named `where`.identity etc. in errors.
FramesChoice ReadFramesChoice(MapReader& frames, const std::string& where,
                              const std::filesystem::path& base_dir) {
  FramesChoice f;
  bool identity = false, psm_in_camera = false;
  std::string registration, convention;
  frames.Get("identity", &identity);
  frames.Get("psm_in_camera", &psm_in_camera);
  frames.Get("registration", &registration);
  frames.Get("registration_convention", &convention);
  if (!convention.empty() && convention != "open-cv" && convention != "dVRK")
    throw InputError(where + ".registration_convention: '" + convention +
                     "' is not one of open-cv, dVRK");
  Eigen::Matrix<double, 4, 4, Eigen::RowMajor> X = Eigen::Matrix4d::Constant(NAN);
  frames.Numbers("X_CP", 16, X.data());
  const bool have_matrix = !std::isnan(X(0, 0));
  const int sources =
      int{identity} + int{psm_in_camera} + int{!registration.empty()} + int{have_matrix};
  if (sources > 1)
    throw InputError(where + ": give one of identity, psm_in_camera, registration and X_CP");
  if (!convention.empty() && registration.empty())
    throw InputError(where + ".registration_convention: only with " + where + ".registration");
  if (have_matrix) {
    if ((X.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
      throw InputError(where + ".X_CP: the last row must be 0 0 0 1");
    f.X_CP.matrix() = X;
    f.source = FramesSource::kMatrix;
    f.origin = where + ".X_CP";
  } else if (identity) {
    f.source = FramesSource::kIdentity;
    f.origin = "identity (" + where + ".identity: true; PSM poses taken as camera-frame)";
  } else if (psm_in_camera) {
    f.X_CP.linear() = DvrkCameraToOpenCv();
    f.source = FramesSource::kPsmInCamera;
    f.origin = "the dVRK's camera frame (" + where + ".psm_in_camera: true)";
  } else if (!registration.empty()) {
    std::filesystem::path file(registration);
    if (file.is_relative() && !base_dir.empty()) file = base_dir / file;
    f.X_CP = ReadCameraRegistration(file, convention, where + ".registration");
    f.source = FramesSource::kRegistration;
    f.origin = "dvrk_camera_registration's " + file.string();
  }
  return f;
}

}  // namespace

void NodeConfig::ResolveTopics() {
  const bool v2 = profile != Profile::kDvrk1;
  const bool v24 = profile == Profile::kDvrk24;
  // dVRK 2.4 publishes the console's clutch and camera (and operator_present) under the
  // console's name; the raw pedals only with dvrk_system -K, under its IO component's name.
  const std::string pedals = v24 ? "/console/" : v2 ? "/footpedals/" : "/dvrk/footpedals/";
  auto fill = [](std::string* topic, const std::string& value) {
    if (topic->empty()) *topic = value;
  };
  FillPairTopics(profile, through_teleop, mtm, psm,
                 {&topics.mtm_pose, &topics.gripper, &topics.psm_pose, &topics.wrench,
                  &topics.wrench_orientation_absolute, &topics.master_state, &topics.following,
                  &topics.gravity_compensation, &topics.guard_input});
  for (ArmPair& arm : more_arms)
    FillPairTopics(
        profile, through_teleop, arm.mtm, arm.psm,
        {&arm.mtm_pose, &arm.gripper, &arm.psm_pose, &arm.wrench, &arm.wrench_orientation_absolute,
         &arm.master_state, &arm.following, &arm.gravity_compensation, &arm.guard_input});
  fill(&topics.clutch, pedals + "clutch");
  if (!v24) fill(&topics.coag, pedals + "coag");
  fill(&topics.camera_pedal, pedals + "camera");
  fill(&topics.ecm_pose, v2 ? "/ECM/measured_cp" : "/dvrk/ECM/position_cartesian_current");
  fill(&topics.teleop_enable, v2 ? "/console/teleop/enable" : "/dvrk/console/teleop/enable");
  fill(&topics.teleop_enabled, v2 ? "/console/teleop/enabled" : "/dvrk/console/teleop/enabled");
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
  c.stereo.half_resolution = stereo_half_resolution;
  c.follow_tissue = follow_tissue;
  c.follow_hold_s = follow_hold_s;
  c.follow_rigid = follow_rigid;
  c.fade_out_s = haptics.ramp_s;
  c.tracker = tracker;
  c.pose_max_age_s = haptics.watchdog.max_age_s;
  c.teleop_pause =
      teleop_pause && topics.teleop_enable != "none" && topics.teleop_enabled != "none";
  c.sources = {topics.psm_pose,          topics.cloud,      topics.camera_info,
               topics.right_camera_info, topics.left_image, topics.right_image,
               topics.master_state,      topics.following,  topics.ecm_pose};
  c.first_label = first_label();
  for (const ArmPair& arm : more_arms) {
    ConsoleArm& more = c.more_arms.emplace_back();
    more.X_CP = arm.X_CP;
    more.R_MC = arm.R_MC;
    more.label = arm.label();
    more.tool = arm.psm_pose;
    more.master_state = arm.master_state;
    more.following = arm.following;
  }
  return c;
}

void NodeConfig::Validate() const {
  if (profile == Profile::kDvrk24 && topics.coag.empty())
    throw InputError(
        "topics.coag: profile dvrk24 needs the pointer-mode pedal's topic. dVRK 2.4 publishes "
        "raw pedals only when dvrk_system runs with -K (read-only IO topics): start it so, find "
        "the pedal with `rostopic list | grep -i coag`, and set topics.coag (e.g. the BICOAG "
        "pedal's topic). Not /console/operator_present: on a console without a head sensor that "
        "is the COAG pedal held as the deadman switch");
  const double close = console.pointer.close_below_rad;
  Require(close > 0 && close < 0.8, "pointer.gripper_close_below_rad",
          "in (0, 0.8) rad (the dVRK gripper's range)", close);
  haptics.Validate("haptics");  // first: the console's camera pose age is a copy of haptics'
  console.Validate("pointer");
  RequireAbove("frames.motion_scale", motion_scale, 0);
  if (task.nephrectomy) {
    if (task.record.empty() && !task.training)
      throw InputError(
          "trial.record: task: nephrectomy needs the trials CSV each trial's row is appended to "
          "(e.g. trial: {record: trials.csv, participant: 1, modality: constrained})");
    if (task.participant.empty()) throw InputError("trial.participant: must name the participant");
    if (task.repetition < 1) throw InputError("trial.repetition: must be 1 or more");
    if (task.order < 0) throw InputError("trial.order: must be 0 (none) or more");
    RequireAbove("trial.time_limit_s", task.time_limit_s, 0);
    RequireAtLeast("trial.scale", task.scale, 0);
    if (task.kidney.empty() && (!task.tumour.empty() || !task.arteries.empty()))
      throw InputError("trial.tumour and trial.arteries need trial.kidney");
  }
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
  if (follow_tissue) {
    if (topics.left_image.empty())
      throw InputError(
          "tracker.follow_tissue: the area is followed in the left image: set topics.left_image "
          "(the cloud's rectified left image, e.g. /stereo/left/image_rect_color)");
    ToLiveConsoleConfig().Validate();  // tracker.*, and not with frames.track_camera
  }
  if (more_arms.size() + 1 > LiveConsole::kMaxArms)
    throw InputError("arms: at most " + std::to_string(LiveConsole::kMaxArms) +
                     " master-tool pairs (the dVRK has two MTMs)");
  for (std::size_t i = 0; i < more_arms.size(); ++i) {
    const ArmPair& arm = more_arms[i];
    const std::string where = "arms[" + std::to_string(i + 1) + "]";
    if (arm.mtm == mtm || arm.psm == psm)
      throw InputError(where + ": " + arm.label() + " shares an arm with arms[0] (" +
                       first_label() + "): each pair has its own MTM and its own PSM");
    const Eigen::Matrix3d Ra = arm.X_CP.linear();
    if ((Ra.transpose() * Ra - Eigen::Matrix3d::Identity()).norm() > 1e-6 || Ra.determinant() < 0)
      throw InputError(where + ".frames.X_CP: the upper-left 3x3 must be a rotation");
    if ((arm.R_MC.transpose() * arm.R_MC - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
        arm.R_MC.determinant() < 0)
      throw InputError(where + ".frames.R_MC must be a rotation");
    for (const std::string* topic :
         {&arm.mtm_pose, &arm.gripper, &arm.psm_pose, &arm.wrench, &arm.guard_input})
      if (topic->empty() || (*topic)[0] != '/')
        throw InputError(where + ": topic '" + *topic +
                         "' must be an absolute name starting with '/'");
    for (const std::string* topic : {&arm.master_state, &arm.following, &arm.gravity_compensation,
                                     &arm.wrench_orientation_absolute})
      if (*topic != "none" && (topic->empty() || (*topic)[0] != '/'))
        throw InputError(where + ": topic '" + *topic +
                         "' must be an absolute name starting with '/', or none");
  }
  if (!more_arms.empty()) ToLiveConsoleConfig().Validate();  // one X_CP with track_camera
  for (const std::string* topic :
       {&topics.mtm_pose, &topics.gripper, &topics.psm_pose, &topics.wrench, &topics.cloud,
        &topics.camera_info, &topics.state, &topics.guard_input, &topics.wrench_preview})
    if (topic->empty() || (*topic)[0] != '/')
      throw InputError("topic '" + *topic + "' must be an absolute name starting with '/'");
  for (const auto& [key, topic] : std::initializer_list<std::pair<const char*, const std::string*>>{
           {"topics.master_state", &topics.master_state},
           {"topics.following", &topics.following},
           {"topics.ecm_pose", &topics.ecm_pose},
           {"topics.gravity_compensation", &topics.gravity_compensation},
           {"topics.teleop_enable", &topics.teleop_enable},
           {"topics.teleop_enabled", &topics.teleop_enabled}})
    if (*topic != "none" && (topic->empty() || (*topic)[0] != '/'))
      throw InputError(std::string(key) + ": '" + *topic +
                       "' must be an absolute name starting with '/', or none");
}

NodeConfig DefaultNodeConfig() { return ParseNodeConfig(YAML::Node()); }

Eigen::Matrix3d DvrkCameraToOpenCv() { return Eigen::Vector3d(-1, -1, 1).asDiagonal(); }

Eigen::Isometry3d ReadCameraRegistration(const std::filesystem::path& file,
                                         const std::string& convention, const std::string& key) {
  const std::string name = file.filename().string();
  auto ends_with = [&](const std::string& tail) {
    return name.size() >= tail.size() &&
           name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
  };
  std::string conv = convention;
  if (conv.empty()) {
    if (ends_with("-open-cv.json"))
      conv = "open-cv";
    else if (ends_with("-dVRK.json"))
      conv = "dVRK";
    else
      throw InputError(key + ": cannot tell the convention of '" + name +
                       "' from its name (dvrk_camera_registration writes PSMx-registration-open-cv"
                       ".json and PSMx-registration-dVRK.json): set "
                       "frames.registration_convention to open-cv or dVRK");
  }
  const std::string where = key + ": " + file.string() + ": ";
  std::error_code error;
  if (!std::filesystem::is_regular_file(file, error))
    throw InputError(where +
                     "no such file (run dvrk_camera_registration's camera_registration.py; "
                     "it writes PSMx-registration-open-cv.json in its working directory)");
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in && !in.eof()) throw InputError(where + "cannot read the file");
  return ParseCameraRegistration(text.str(), conv, where);
}

Eigen::Isometry3d ParseCameraRegistration(const std::string& text, const std::string& conv,
                                          const std::string& where) {
  if (conv != "open-cv" && conv != "dVRK")
    throw InputError(where + "the convention must be open-cv or dVRK, got '" + conv + "'");
  YAML::Node root;
  try {
    root = YAML::Load(text);  // JSON is YAML; so is the -dVRK file's bare
                              // "base-frame": {...} fragment
  } catch (const YAML::Exception& e) {
    throw InputError(where + "not valid JSON (" + e.what() + ")");
  }
  if (!root.IsMap()) throw InputError(where + "expected a JSON object with \"base-frame\"");
  for (const auto& entry : root)  // yaml-cpp's lookups throw on a key that is a list or a map
    if (!entry.first.IsScalar()) throw InputError(where + "a key is not a name");
  if (root["measured_cp"] && !root["base-frame"])
    throw InputError(where +
                     "this is the registration for a Fixed SUJ (camera_registration.py "
                     "-e ECM: the PSM in the ECM's base frame, for suj-fixed.json). Paste it into "
                     "suj-fixed.json; the dVRK then reports the PSM in the camera frame: set "
                     "frames.psm_in_camera: true instead");
  YAML::Node base = root["base-frame"] ? root["base-frame"] : root["base_frame"];
  if (base && base.IsMap())
    for (const auto& entry : base)
      if (!entry.first.IsScalar()) throw InputError(where + "base-frame: a key is not a name");
  if (!base || !base.IsMap() || !base["transform"])
    throw InputError(where + "no \"base-frame\": {\"transform\": [[...], ...]} in it");
  const YAML::Node t = base["transform"];
  Eigen::Matrix4d T;
  if (!t.IsSequence() || t.size() != 4)
    throw InputError(where + "base-frame.transform: expected 4 rows of 4 numbers");
  for (int r = 0; r < 4; ++r) {
    if (!t[r].IsSequence() || t[r].size() != 4)
      throw InputError(where + "base-frame.transform: expected 4 rows of 4 numbers");
    for (int c = 0; c < 4; ++c) {
      try {
        T(r, c) = t[r][c].as<double>();
      } catch (const YAML::Exception&) {
        throw InputError(where + "base-frame.transform[" + std::to_string(r) + "][" +
                         std::to_string(c) + "]: expected a number");
      }
      if (!std::isfinite(T(r, c)))
        throw InputError(where + "base-frame.transform: the numbers must be finite");
    }
  }
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw InputError(where + "base-frame.transform: the last row must be 0 0 0 1");
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-5 || R.determinant() < 0)
    throw InputError(where + "base-frame.transform: the upper-left 3x3 is not a rotation");
  const double distance = T.topRightCorner<3, 1>().norm();
  if (distance > 2.0)
    throw InputError(where + "the camera is " + std::to_string(distance) +
                     " from the PSM's RCM: keepout works in metres (was the camera calibrated in "
                     "millimetres?)");
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() = T.topRightCorner<3, 1>();
  if (conv == "dVRK") X = Eigen::Isometry3d(DvrkCameraToOpenCv()) * X;  // undo its x, y flip
  return X;
}

void NodeConfig::RequireFrames() const {
  for (std::size_t i = 0; i < more_arms.size(); ++i)
    if (more_arms[i].frames_source == FramesSource::kMissing)
      throw InputError("arms[" + std::to_string(i + 1) + "].frames: no " + more_arms[i].psm +
                       "-to-camera transform, and keepout will not guess one: register " +
                       more_arms[i].psm + " and set arms[" + std::to_string(i + 1) +
                       "].frames.registration (or X_CP, psm_in_camera, or identity: true)");
  if (frames_source != FramesSource::kMissing) return;
  throw InputError(
      "frames: no PSM-to-camera transform, and keepout will not guess one (identity frames put "
      "the tool in the wrong place and push the hand the wrong way). Register the PSM to the "
      "camera with dvrk_camera_registration (rosrun dvrk_camera_registration "
      "camera_registration.py -p PSM1 -m 0.01 -c /stereo/left -M manual) and set "
      "frames.registration: PSM1-registration-open-cv.json; or, if the dVRK already reports the "
      "PSM in the camera frame (SUJ, or that registration pasted as its base-frame), set "
      "frames.psm_in_camera: true; or give frames.X_CP. For a simulator or a test whose poses are "
      "already in the camera frame: frames: {identity: true}");
}

NodeConfig ParseNodeConfig(const YAML::Node& root, const std::filesystem::path& base_dir) {
  NodeConfig c;
  MapReader top(root, "");
  std::string profile = "dvrk2";
  top.Choice("profile", {"dvrk2", "dvrk24", "dvrk1"}, &profile);
  c.profile = profile == "dvrk2"    ? Profile::kDvrk2
              : profile == "dvrk24" ? Profile::kDvrk24
                                    : Profile::kDvrk1;
  c.wrench_stamped = c.profile != Profile::kDvrk1;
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
  c.through_teleop = c.profile != Profile::kDvrk1 && !c.pose_is_transform;
  top.Get("through_teleop", &c.through_teleop);
  if (c.through_teleop && c.profile == Profile::kDvrk1)
    throw InputError("through_teleop: dVRK 1.x has no /MTMR_PSM1/following/mtm/body/servo_cf");
  top.Get("teleop_pause", &c.teleop_pause);
  top.Get("guard", &c.guard);
  top.Get("dry_run", &c.dry_run);
  std::string input = "cloud";
  top.Choice("input", {"cloud", "stereo"}, &input);
  c.stereo_input = input == "stereo";
  MapReader stereo = top.Sub("stereo");
  stereo.Get("num_disparities", &c.stereo_num_disparities);
  stereo.Get("block_size", &c.stereo_block_size);
  stereo.Get("half_resolution", &c.stereo_half_resolution);
  stereo.Finish();
  MapReader tracker = top.Sub("tracker");
  tracker.Get("follow_tissue", &c.follow_tissue);
  tracker.Get("hold_s", &c.follow_hold_s);
  tracker.Get("rigid", &c.follow_rigid);
  std::string model = "local";
  tracker.Choice("model", {"local", "affine", "similarity"}, &model);
  c.tracker.model = model == "affine"       ? TrackerConfig::Model::kAffine
                    : model == "similarity" ? TrackerConfig::Model::kSimilarity
                                            : TrackerConfig::Model::kLocalAffine;
  tracker.Get("max_features", &c.tracker.max_features);
  tracker.Get("min_inliers", &c.tracker.min_inliers);
  tracker.Finish();

  MapReader topics = top.Sub("topics");
  Topics& t = c.topics;
  for (auto [key, field] : std::initializer_list<std::pair<const char*, std::string*>>{
           {"mtm_pose", &t.mtm_pose},
           {"gripper", &t.gripper},
           {"clutch", &t.clutch},
           {"coag", &t.coag},
           {"camera_pedal", &t.camera_pedal},
           {"psm_pose", &t.psm_pose},
           {"ecm_pose", &t.ecm_pose},
           {"wrench", &t.wrench},
           {"wrench_orientation_absolute", &t.wrench_orientation_absolute},
           {"master_state", &t.master_state},
           {"following", &t.following},
           {"gravity_compensation", &t.gravity_compensation},
           {"teleop_enable", &t.teleop_enable},
           {"teleop_enabled", &t.teleop_enabled},
           {"guard_input", &t.guard_input},
           {"wrench_preview", &t.wrench_preview},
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
  // X_CP comes from exactly one of four settings.
  const FramesChoice first_frames = ReadFramesChoice(frames, "frames", base_dir);
  const bool identity = first_frames.source == FramesSource::kIdentity;
  const bool have_matrix = first_frames.source == FramesSource::kMatrix;
  c.X_CP = first_frames.X_CP;
  c.frames_source = first_frames.source;
  c.frames_origin = first_frames.origin;
  double lens[3] = {0, 0, 0};
  frames.Numbers("left_lens_m", 3, lens);
  const Eigen::Vector3d left_lens(lens[0], lens[1], lens[2]);
  if (!left_lens.isZero() && (identity || have_matrix))
    throw InputError(
        "frames.left_lens_m: only with registration or psm_in_camera (X_CP is "
        "already to the left lens)");
  // The cloud's frame is the left lens's; a camera frame between the lenses (the ECM tip, or a
  // registration against the other eye) is moved onto it.
  c.X_CP.pretranslate(-left_lens);
  if (!left_lens.isZero())
    c.frames_origin += ", left lens at (" + std::to_string(left_lens.x()) + ", " +
                       std::to_string(left_lens.y()) + ", " + std::to_string(left_lens.z()) + ") m";
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = c.R_MC;
  frames.Numbers("R_MC", 9, R.data());
  c.R_MC = R;
  // Both arms (issue 20): `arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2, frames: ...}]`.
  // The first pair is mtm and psm with the top-level topics and frames; each later one has its
  // own topics (from its names, or its topics:) and frames (its frames:, or the top-level ones
  // when they do not depend on the PSM: identity, psm_in_camera).
  if (const YAML::Node arms = top.Raw("arms")) {
    if (!arms.IsSequence() || arms.size() < 1 || arms.size() > LiveConsole::kMaxArms)
      throw InputError("arms: expected a list of 1 to " + std::to_string(LiveConsole::kMaxArms) +
                       " master-tool pairs, e.g. [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2}]");
    if (top.Has("mtm") || top.Has("psm"))
      throw InputError("arms: give the pairs there, not also mtm: and psm: (they are arms[0])");
    for (std::size_t i = 0; i < arms.size(); ++i) {
      const std::string where = "arms[" + std::to_string(i) + "]";
      MapReader entry(arms[i], where);
      std::string mtm, psm;
      entry.Get("mtm", &mtm);
      entry.Get("psm", &psm);
      if (mtm.empty() || psm.empty())
        throw InputError(where + ": needs mtm and psm (e.g. {mtm: MTML, psm: PSM2})");
      if (i == 0) {
        c.mtm = mtm;
        c.psm = psm;
        entry.Finish();  // the first pair's topics and frames are the top-level ones
        continue;
      }
      ArmPair& arm = c.more_arms.emplace_back();
      arm.mtm = mtm;
      arm.psm = psm;
      arm.R_MC = c.R_MC;
      MapReader arm_topics = entry.Sub("topics");
      for (auto [key, field] : std::initializer_list<std::pair<const char*, std::string*>>{
               {"mtm_pose", &arm.mtm_pose},
               {"gripper", &arm.gripper},
               {"psm_pose", &arm.psm_pose},
               {"wrench", &arm.wrench},
               {"wrench_orientation_absolute", &arm.wrench_orientation_absolute},
               {"master_state", &arm.master_state},
               {"following", &arm.following},
               {"gravity_compensation", &arm.gravity_compensation},
               {"guard_input", &arm.guard_input}})
        arm_topics.Get(key, field);
      arm_topics.Finish();
      MapReader arm_frames = entry.Sub("frames");
      const FramesChoice own = ReadFramesChoice(arm_frames, where + ".frames", base_dir);
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> arm_R = c.R_MC;
      arm_frames.Numbers("R_MC", 9, arm_R.data());
      arm.R_MC = arm_R;
      arm_frames.Finish();
      entry.Finish();
      if (own.source != FramesSource::kMissing) {
        arm.X_CP = own.X_CP;
        if (own.source == FramesSource::kRegistration || own.source == FramesSource::kPsmInCamera)
          arm.X_CP.pretranslate(-left_lens);  // the same camera: its left lens
        arm.frames_source = own.source;
        arm.frames_origin = own.origin;
      } else if (c.frames_source == FramesSource::kIdentity ||
                 c.frames_source == FramesSource::kPsmInCamera) {
        arm.X_CP = c.X_CP;  // not the PSM's own: the same for every PSM
        arm.frames_source = c.frames_source;
        arm.frames_origin = c.frames_origin + ", as the first pair's";
      } else if (c.frames_source != FramesSource::kMissing) {
        throw InputError(where + ".frames: " + psm +
                         " needs its own PSM-to-camera transform (the top-level frames are " +
                         c.psm + "'s: " + c.frames_origin + "); register " + psm + " too and set " +
                         where + ".frames.registration (or " + where + ".frames.X_CP)");
      }
    }
    c.console.pointer.workspace =
        c.mtm == "MTML" ? MasterWorkspace::LeftMtm() : MasterWorkspace::RightMtm();
  }
  frames.Get("motion_scale", &c.motion_scale);
  // A dVRK with its SUJ reports the PSM in the ECM's tip frame, which the ECM carries: the area
  // follows the camera by the ECM's pose (resolved once the topics are, below).
  std::optional<bool> track_camera;
  if (frames.Has("track_camera")) {
    bool track = false;
    frames.Get("track_camera", &track);
    track_camera = track;
  }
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
  pointer.Get("x_left", &pc.x_left);
  pointer.Get("min_vertex_spacing_px", &pc.min_vertex_spacing_px);
  pointer.Get("double_tap_s", &c.console.double_tap_s);
  pointer.Get("long_press_s", &c.console.long_press_s);
  pointer.Get("max_areas", &c.console.max_areas);
  // A registered fixed camera (dvrk_camera_registration without an ECM) does not move with the
  // camera pedal; an ECM does.
  c.console.camera_pedal_clears = c.frames_source != FramesSource::kRegistration;
  pointer.Get("camera_pedal_clears", &c.console.camera_pedal_clears);
  pointer.Get("camera_motion_m", &c.console.camera_motion_m);
  double motion_deg = c.console.camera_motion_rad * 180 / M_PI;
  pointer.Get("camera_motion_deg", &motion_deg);
  c.console.camera_motion_rad = motion_deg * M_PI / 180;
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
  haptics.Get("pixel_step", &c.console.solid.pixel_step);
  haptics.Get("jaw_length_m", &h.tool.jaw_length_m);
  haptics.Get("tool_radius_m", &h.tool.radius_m);
  haptics.Get("max_pose_age_s", &h.watchdog.max_age_s);
  haptics.Get("max_camera_pose_age_s", &h.max_camera_pose_age_s);
  haptics.Get("rearm_samples", &h.watchdog.rearm_samples);
  haptics.Get("ramp_s", &h.ramp_s);
  haptics.Get("velocity_cutoff_hz", &h.velocity_cutoff_hz);
  haptics.Get("passivity", &h.passivity.enabled);
  h.tick_on_pose = true;  // the node's default: a fresh PSM pose is answered at once
  haptics.Get("tick_on_pose", &h.tick_on_pose);
  haptics.Get("realtime", &c.realtime);
  haptics.Get("master_max_age_s", &c.master_max_age_s);
  haptics.Finish();

  // The task mode: the virtual nephrectomy instead of a camera and a PSM.
  std::string task = "none";
  top.Choice("task", {"none", "nephrectomy"}, &task);
  c.task.nephrectomy = task == "nephrectomy";
  MapReader trial = top.Sub("trial");
  if (!c.task.nephrectomy && top.Has("trial"))
    throw InputError("trial: only with task: nephrectomy (the virtual partial nephrectomy)");
  trial.Get("record", &c.task.record);
  trial.Get("participant", &c.task.participant);
  std::string modality = ModalityName(c.task.modality);
  trial.Choice("modality", {"constrained", "unconstrained"}, &modality);
  c.task.modality = *ParseModality(modality);
  trial.Get("repetition", &c.task.repetition);
  trial.Get("order", &c.task.order);
  trial.Get("training", &c.task.training);
  trial.Get("time_limit_s", &c.task.time_limit_s);
  for (auto [key, field] : std::initializer_list<std::pair<const char*, std::string*>>{
           {"kidney", &c.task.kidney},
           {"tumour", &c.task.tumour},
           {"arteries", &c.task.arteries}}) {
    trial.Get(key, field);
    if (!field->empty() && !base_dir.empty() && std::filesystem::path(*field).is_relative())
      *field = (base_dir / *field).string();
  }
  trial.Get("scale", &c.task.scale);
  trial.Get("tool_topic", &c.task.tool_topic);
  trial.Finish();
  if (!c.task.record.empty() && !base_dir.empty() &&
      std::filesystem::path(c.task.record).is_relative())
    c.task.record = (base_dir / c.task.record).string();
  if (c.task.nephrectomy) {
    // The virtual tool is keepout's own teleoperation, in the camera's frame: no dVRK
    // teleoperation to send the force through or to pause, no PSM to register, no camera arm.
    if (top.Has("through_teleop") && c.through_teleop)
      throw InputError(
          "through_teleop: not with task: nephrectomy (keepout teleoperates the virtual tool; "
          "the dVRK's teleoperation must stay off, and the force goes to the MTM directly)");
    c.through_teleop = false;
    if (!top.Has("teleop_pause")) c.teleop_pause = false;
    if (c.frames_source != FramesSource::kMissing)
      throw InputError(
          "frames: not with task: nephrectomy (the virtual tool is in the virtual camera's "
          "frame); leave frames: out");
    c.frames_source = FramesSource::kIdentity;
    c.frames_origin = "task: nephrectomy (the virtual tool is in the camera's frame)";
    if (c.stereo_input)
      throw InputError(
          "input: stereo: not with task: nephrectomy (the virtual endoscope gives "
          "the cloud)");
    if (c.follow_tissue)
      throw InputError("tracker.follow_tissue: not with task: nephrectomy (the tissue is still)");
    if (!c.more_arms.empty()) throw InputError("arms: task: nephrectomy takes one master");
    if (c.topics.ecm_pose.empty()) c.topics.ecm_pose = "none";
    // The jaws the trial scores are the ones the constraint keeps out.
    const TrialConfig trial_defaults;
    if (!top.Has("haptics") || !MapReader(root["haptics"], "haptics").Has("jaw_length_m"))
      h.tool.jaw_length_m = trial_defaults.jaw_length_m;
    if (!top.Has("haptics") || !MapReader(root["haptics"], "haptics").Has("tool_radius_m"))
      h.tool.radius_m = trial_defaults.tool_radius_m;
  }

  MapReader publish = top.Sub("publish");
  publish.Get("distance_rate_hz", &c.distance_rate_hz);
  publish.Get("marker_rate_hz", &c.marker_rate_hz);
  publish.Get("overlay_full_scale_m", &c.overlay_full_scale_m);
  publish.Finish();
  top.Finish();

  c.console.solid.thickness_m = h.law.thickness_m;  // one setting for the solid's depth
  c.ResolveTopics();
  const bool ecm = c.topics.ecm_pose != "none";
  auto carries = [](FramesSource source) {
    return source == FramesSource::kPsmInCamera || source == FramesSource::kMatrix ||
           source == FramesSource::kIdentity;
  };
  bool camera_carries_tool = carries(c.frames_source);
  for (const ArmPair& arm : c.more_arms) camera_carries_tool &= carries(arm.frames_source);
  if (track_camera.value_or(false)) {
    if (!ecm)
      throw InputError(
          "frames.track_camera: needs the camera arm's pose, but topics.ecm_pose is none");
    if (!camera_carries_tool)
      throw InputError(
          "frames.track_camera: the PSM's poses come in its own base (frames.registration), "
          "which the camera does not carry; follow the camera with frames.psm_in_camera: true "
          "(a dVRK with its SUJ), or set frames.track_camera: false");
  }
  c.console.track_camera =
      track_camera.value_or(c.frames_source == FramesSource::kPsmInCamera && ecm);
  h.track_camera = c.console.track_camera;
  c.console.max_camera_pose_age_s = h.max_camera_pose_age_s;
  c.Validate();
  return c;
}

NodeConfig ParseNodeConfigText(const std::string& text, const std::string& source,
                               const std::filesystem::path& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source + ": not valid YAML (" + e.what() + ")");
  }
  try {
    return ParseNodeConfig(root, base_dir);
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
  return ParseNodeConfigText(text.str(), path, std::filesystem::path(path).parent_path());
}

std::string DescribeNodeConfig(const NodeConfig& c) {
  std::ostringstream out;
  out << "profile "
      << (c.profile == Profile::kDvrk2    ? "dVRK 2.0-2.3 (CRTK)"
          : c.profile == Profile::kDvrk24 ? "dVRK 2.4 (CRTK, /console pedals)"
                                          : "dVRK 1.x")
      << ", " << c.mtm << " + " << c.psm << "; in: " << c.topics.mtm_pose << " ("
      << (c.pose_is_transform ? "TransformStamped" : "PoseStamped") << "), " << c.topics.gripper
      << ", " << c.topics.clutch << ", " << c.topics.coag << ", " << c.topics.camera_pedal << ", "
      << c.topics.psm_pose << ", " << c.topics.cloud << " + " << c.topics.camera_info
      << (c.stereo_input
              ? " (input: stereo " + c.topics.left_image + " + " + c.topics.right_image +
                    (c.stereo_half_resolution ? ", matched at half resolution" : "") + ")"
              : std::string())
      << "; force out: " << c.node_wrench_topic()
      << (c.dry_run ? " (dry run: the MTM gets no wrench)" : "")
      << (c.guard ? " (keepout_guard relays it to " + c.topics.wrench + ")" : std::string()) << " ("
      << (c.wrench_stamped ? "WrenchStamped" : "Wrench") << ") at " << c.haptics.rate_hz
      << " Hz while a force may be due, gated on " << c.topics.master_state << " and "
      << c.topics.following << "; X_CP from " << c.frames_origin
      << (c.console.solid.pixel_step > 1
              ? "; the keep-out solid on every " + std::to_string(c.console.solid.pixel_step) +
                    " pixels (haptics.pixel_step)"
              : std::string())
      << (c.console.track_camera ? "; the area follows the camera (" + c.topics.ecm_pose + ")"
                                 : std::string())
      <<
      [&] {
        std::string more;
        for (const ArmPair& arm : c.more_arms)
          more += "; and " + arm.label() + ": " + arm.mtm_pose + ", " + arm.gripper + ", " +
                  arm.psm_pose + ", force out: " +
                  (c.dry_run ? c.topics.wrench_preview + " (dry run)"
                   : c.guard ? arm.guard_input + " (relayed to " + arm.wrench + ")"
                             : arm.wrench) +
                  ", gated on " + arm.master_state + " and " + arm.following + ", X_CP from " +
                  arm.frames_origin;
        return more;
      }()
      << (c.follow_tissue ? "; each area follows the tissue in " + c.topics.left_image +
                                (c.follow_rigid && !c.stereo_input
                                     ? " (moved by its rigid motion each frame, then rebuilt)"
                                     : " (rebuilt each frame)")
                          : std::string());
  if (c.task.nephrectomy) {
    out << "; TASK MODE: the virtual partial nephrectomy ("
        << (c.task.kidney.empty() ? "built-in scene" : c.task.kidney) << ") instead of "
        << c.topics.psm_pose << " and " << c.topics.cloud << ": " << c.mtm
        << " teleoperates the virtual tool (motion scale " << c.motion_scale
        << "; the dVRK's own teleoperation must stay off), trial " << ModalityName(c.task.modality)
        << (c.task.training ? " (training: no row)" : "") << ", participant " << c.task.participant
        << ", repetition " << c.task.repetition << ", rows to " << c.task.record << "; overlays on "
        << c.topics.overlay_left << " and " << c.topics.overlay_right << ", the tool on "
        << c.task.tool_topic << ", the trial on /keepout/task/status";
  }
  return out.str();
}

}  // namespace keepout::ros_node
