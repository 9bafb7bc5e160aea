#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

#include "keepout/common/modality.h"
#include "keepout/console/console_session.h"
#include "keepout/console/live_console.h"
#include "keepout/haptics/haptic_controller.h"

namespace keepout::ros_node {

/// The dVRK's topic layouts.
enum class Profile {
  kDvrk2,   ///< dVRK 2.0-2.3, CRTK names: /MTMR/measured_cp, /MTMR/body/servo_cf, /footpedals/*
  kDvrk24,  ///< dVRK 2.4 (dvrk_system): CRTK arms, the console's /console/{clutch,camera}; the
            ///< pointer pedal's topic must be given (raw pedals exist only with dvrk_system -K)
  kDvrk1,   ///< dVRK 1.x: /dvrk/MTMR/position_cartesian_current, /dvrk/MTMR/set_wrench_body
};

/// Where the PSM-to-camera transform X_CP came from. The node refuses kMissing: identity frames on
/// a real dVRK mean a tool in the wrong place and forces in the wrong direction.
enum class FramesSource {
  kMissing,       ///< nothing said: the node does not start (RequireFrames)
  kIdentity,      ///< frames.identity: true (simulators and tests)
  kMatrix,        ///< frames.X_CP given
  kRegistration,  ///< frames.registration: dvrk_camera_registration's JSON, applied by keepout
  kPsmInCamera,   ///< frames.psm_in_camera: the dVRK already reports the PSM in the camera frame
};

/// Every topic the node uses. Defaults come from the profile and the arm names; the config
/// overrides any of them.
struct Topics {
  /// `coag` is the pointer-mode pedal (the dVRK's COAG by default on 2.0-2.3 and 1.x; any
  /// sensor_msgs/Joy pedal, e.g. /footpedals/bicoag).
  std::string mtm_pose, gripper, clutch, coag, camera_pedal, psm_pose;
  /// The ECM's pose, as the arms' (/ECM/measured_cp; "none": no ECM): a camera that moves
  /// clears the area.
  std::string ecm_pose;
  std::string wrench, wrench_orientation_absolute;
  /// The gates on the wrench ("none": not gated): the MTM's crtk_msgs/operating_state (dVRK 2.x:
  /// /MTMR/operating_state) and, through teleop, the teleoperation's std_msgs/Bool following
  /// (/MTMR_PSM1/following).
  std::string master_state, following;
  /// std_msgs/Bool, sent once (true) when the node drives the MTM directly (dVRK 2.x:
  /// /MTMR/use_gravity_compensation): the arm carries its own weight in effort mode.
  std::string gravity_compensation;
  /// The console's teleoperation (std_msgs/Bool): paused on teleop_enable in pointer mode when
  /// teleop_enabled last said true (dVRK 2.x: /console/teleop/enable and /enabled).
  std::string teleop_enable, teleop_enabled;
  /// With guard: true, keepout_node publishes its wrench here, and keepout_guard (on the dVRK's
  /// PC) relays it to `wrench`, zeroing the MTM when the stream stops
  /// (/keepout/guard/MTMR/servo_cf).
  std::string guard_input;
  /// With dry_run: true, the would-be wrench (WrenchStamped, the MTM's frame) goes here and the
  /// MTM gets nothing (/keepout/wrench_preview).
  std::string wrench_preview = "/keepout/wrench_preview";
  std::string cloud, camera_info;
  std::string left_image, right_image, right_camera_info;  ///< for the overlay ("": none)
  std::string state = "/keepout/state", distance = "/keepout/distance", volume = "/keepout/volume",
              overlay_left = "/keepout/overlay/left/image_raw",
              overlay_right = "/keepout/overlay/right/image_raw";
};

/// A master-tool pair after the first (`arms:` in the config; issue 20): the dVRK's other MTM
/// with its PSM. Its topics come from its arm names as the first pair's do from `mtm` and `psm`
/// (topics: overrides them), its frames from its own `frames:` (a registration is per PSM).
struct ArmPair {
  std::string mtm, psm;
  std::string mtm_pose, gripper, psm_pose, wrench, wrench_orientation_absolute, master_state,
      following, gravity_compensation, guard_input;
  Eigen::Isometry3d X_CP = Eigen::Isometry3d::Identity();
  FramesSource frames_source = FramesSource::kMissing;
  std::string frames_origin = "none";
  Eigen::Matrix3d R_MC = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  std::string label() const { return mtm + " + " + psm; }
};

/// keepout_node's task mode (`task: nephrectomy`, issue 19): the thesis's experiment at a real
/// console (§4.1, its Fig. 4.4). The virtual partial nephrectomy stands in for the camera and the
/// PSM: the MTM teleoperates a virtual tool (frames.motion_scale, the clutch; pointer mode holds
/// it), the node renders both eyes' overlays of the virtual endoscope, the force goes to the MTM
/// as ever, and each finished trial is appended to `record` (ConsoleTask). The `trial:` settings.
struct TaskSettings {
  bool nephrectomy = false;  ///< task: nephrectomy (default none: a real camera and PSM)
  std::string record;        ///< the trials CSV each finished trial's row is appended to
  std::string participant = "1";
  Modality modality = Modality::kConstrained;
  int repetition = 1;
  /// The trial's place in its participant's protocol (the row's `order`; 0: none), as
  /// `keepout protocol` prints it.
  int order = 0;
  /// A training trial (the protocol's first): run as any other, and no row is written.
  bool training = false;
  double time_limit_s = 120;
  /// Organ meshes (none: the built-in scene); scale in metres per file unit, 0 to guess.
  std::string kidney, tumour, arteries;
  double scale = 0;
  /// The virtual tool's pose (geometry_msgs/PoseStamped in the camera frame, stamped with the
  /// master pose it follows): for rosbag, and for a test.
  std::string tool_topic = "/keepout/task/tool";
};

/// The node's whole configuration: built-in defaults (the contract), overridden by a YAML
/// file (--config) or by the parameter server (~ namespace, loaded by keepout.launch).
struct NodeConfig {
  Profile profile = Profile::kDvrk2;
  std::string mtm = "MTMR";
  std::string psm = "PSM1";
  /// dVRK 2.2 publishes measured_cp as PoseStamped; 2.0 and 2.1 as TransformStamped.
  bool pose_is_transform = false;
  /// Send the force through dVRK teleoperation (/MTMR_PSM1/following/mtm/body/servo_cf): the
  /// default for dVRK 2.2 and later (PoseStamped poses), which adds it to the teleoperation's
  /// own command while following; false for 2.0/2.1 and 1.x.
  bool through_teleop = true;
  /// Pause the teleoperation in pointer mode (LiveConsoleConfig::teleop_pause).
  bool teleop_pause = true;
  /// keepout_guard relays the wrench (topics.guard_input to topics.wrench).
  bool guard = false;
  /// Compute everything, and publish the wrench on topics.wrench_preview instead of sending it
  /// to the MTM (nor set_cf_orientation_absolute or gravity compensation): a first session's
  /// rehearsal. The teleoperation is still paused while drawing.
  bool dry_run = false;
  /// The topic keepout_node publishes its wrench on: the preview, the guard's input, or the
  /// MTM's.
  const std::string& node_wrench_topic() const {
    return dry_run ? topics.wrench_preview : guard ? topics.guard_input : topics.wrench;
  }
  /// The topic keepout_node publishes pair `arm`'s wrench on (0: node_wrench_topic(); a later
  /// pair's preview is wrench_preview/<its MTM>).
  std::string ArmWrenchTopic(std::size_t arm) const {
    if (arm == 0 || arm > more_arms.size()) return node_wrench_topic();
    const ArmPair& a = more_arms[arm - 1];
    return dry_run ? topics.wrench_preview + "/" + a.mtm : guard ? a.guard_input : a.wrench;
  }
  /// The preview is always stamped; the MTM's topic is as its profile says.
  bool node_wrench_stamped() const { return dry_run || wrench_stamped; }
  /// dVRK 1.x's set_wrench_body takes geometry_msgs/Wrench; 2.x's servo_cf WrenchStamped.
  bool wrench_stamped = true;
  /// false: an organised PointCloud2 (topics.cloud). true: rectified left and right images with
  /// their camera_info (topics.left_image, right_image, camera_info, right_camera_info) through
  /// keepout's stereo pipeline, matched only when a lasso closes.
  bool stereo_input = false;
  int stereo_num_disparities = 64;
  int stereo_block_size = 5;
  bool stereo_half_resolution = false;  ///< SgbmParams::half_resolution
  /// tracker.follow_tissue: each area follows the tissue it was drawn on (the left image tracked,
  /// the area rebuilt from each new cloud; LiveConsoleConfig::follow_tissue). With cloud input
  /// it needs topics.left_image (the cloud's rectified left image).
  bool follow_tissue = false;
  double follow_hold_s = 0.5;  ///< tracker.hold_s
  /// tracker.rigid: with cloud input, each frame first moves the areas by the tissue's rigid
  /// motion, at once, and the rebuild follows (LiveConsoleConfig::follow_rigid).
  bool follow_rigid = true;
  TrackerConfig tracker;  ///< tracker.model, tracker.max_features, tracker.min_inliers
  Topics topics;

  /// p_C = X_CP p_P: the frame the PSM's poses come in (P) to the left camera's optical frame C
  /// (OpenCV: x right, y down, z forward; the cloud's frame).
  Eigen::Isometry3d X_CP = Eigen::Isometry3d::Identity();
  FramesSource frames_source = FramesSource::kMissing;
  std::string frames_origin = "none";  ///< for the log: which setting gave X_CP, and how
  /// v_M = R_MC v_C: camera frame to the frame of the MTM's poses (the force's direction on the
  /// master). The default is a dVRK console's: MTM poses and forces (set_cf_orientation_absolute)
  /// in HRSV (x to the operator's left, y up, z away from the operator), the camera's image
  /// upright in the eyepieces: diag(-1, -1, 1).
  Eigen::Matrix3d R_MC = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  /// Tool motion per master motion (dVRK teleoperation's scale): the passivity port is the
  /// master's displacement in tool units.
  double motion_scale = 0.2;
  /// The pairs after the first (`arms:`, at most one more: the dVRK has two MTMs). Each has its
  /// own pose watchdog, jaws and force in the one 1 kHz loop against the shared areas, and its
  /// own wrench topic and gates; either master can draw (LiveConsole).
  std::vector<ArmPair> more_arms;
  std::string first_label() const { return mtm + " + " + psm; }
  /// Pair `arm` (0: mtm, psm, their topics and frames; then more_arms) in one shape.
  ArmPair PairAt(std::size_t arm) const {
    if (arm > 0 && arm <= more_arms.size()) return more_arms[arm - 1];
    return {mtm,
            psm,
            topics.mtm_pose,
            topics.gripper,
            topics.psm_pose,
            topics.wrench,
            topics.wrench_orientation_absolute,
            topics.master_state,
            topics.following,
            topics.gravity_compensation,
            topics.guard_input,
            X_CP,
            frames_source,
            frames_origin,
            R_MC};
  }
  std::size_t arms() const { return 1 + more_arms.size(); }

  TaskSettings task;
  ConsoleConfig console;
  HapticConfig haptics;
  bool realtime = true;             ///< ask for SCHED_FIFO for the haptic thread
  double master_max_age_s = 0.025;  ///< an older master pose is not used for passivity
  double distance_rate_hz = 100;
  double marker_rate_hz = 10;
  double overlay_full_scale_m = 0.01;  ///< the proximity bar's range

  /// The ROS-free console's part of it, its inputs named by their topics.
  LiveConsoleConfig ToLiveConsoleConfig() const;
  /// Fills the topic names the config left empty from the profile and arm names.
  void ResolveTopics();
  /// @throws InputError naming the bad setting.
  void Validate() const;
  /// @throws InputError, saying how to obtain the frames, unless X_CP was given (frames.X_CP,
  /// registration, psm_in_camera) or identity frames were asked for (frames.identity: true).
  void RequireFrames() const;
};

/// The dVRK's camera convention (an ECM-tip or registered camera frame): OpenCV's optical frame
/// with x and y negated.
Eigen::Matrix3d DvrkCameraToOpenCv();

/// Reads dvrk_camera_registration's output (PSMx-registration-open-cv.json or
/// PSMx-registration-dVRK.json: "base-frame": {"reference-frame", "transform": 4x4}), the PSM's
/// RCM frame in the registration's camera frame, and returns it in OpenCV's convention.
/// `convention` is "open-cv", "dVRK", or "" (from the file's name). `key` names the setting in
/// errors. @throws InputError naming the file and what is wrong with it.
Eigen::Isometry3d ReadCameraRegistration(const std::filesystem::path& file,
                                         const std::string& convention, const std::string& key);
/// The same from the file's text; `convention` is "open-cv" or "dVRK"; `where` starts each error.
Eigen::Isometry3d ParseCameraRegistration(const std::string& text, const std::string& convention,
                                          const std::string& where);

/// The built-in defaults, topics resolved.
NodeConfig DefaultNodeConfig();

/// Applies a YAML map onto the defaults. Unknown keys are errors (a typo must not silently leave
/// a default in place), and so are values of the wrong type.
/// @throws InputError naming the key, e.g. "haptics.kp: expected a number, got 'stiff'".
/// A relative frames.registration is taken from `base_dir` (the config file's folder; empty: the
/// working directory).
NodeConfig ParseNodeConfig(const YAML::Node& root, const std::filesystem::path& base_dir = {});
/// The config file's text: YAML, then ParseNodeConfig. `source` names it in the errors.
/// @throws InputError naming the source and the key, or the YAML syntax error.
NodeConfig ParseNodeConfigText(const std::string& text, const std::string& source,
                               const std::filesystem::path& base_dir = {});
/// @throws InputError naming the file and the key.
NodeConfig LoadNodeConfig(const std::string& path);

/// A summary for the log: profile, arms, the topics in and out.
std::string DescribeNodeConfig(const NodeConfig& config);

}  // namespace keepout::ros_node
