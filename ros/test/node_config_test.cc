#include "ros/node_config.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/sim/nephrectomy_trial.h"

namespace keepout::ros_node {
namespace {

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseNodeConfig(YAML::Load(yaml));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(NodeConfigTest, DefaultsAreTheContract) {
  const NodeConfig c = DefaultNodeConfig();
  EXPECT_EQ(c.profile, Profile::kDvrk2);
  EXPECT_EQ(c.topics.mtm_pose, "/MTMR/measured_cp");
  EXPECT_EQ(c.topics.gripper, "/MTMR/gripper/measured_js");
  EXPECT_EQ(c.topics.psm_pose, "/PSM1/measured_cp");
  EXPECT_EQ(c.topics.clutch, "/footpedals/clutch");
  EXPECT_EQ(c.topics.coag, "/footpedals/coag");
  EXPECT_EQ(c.topics.camera_pedal, "/footpedals/camera");
  EXPECT_EQ(c.topics.wrench, "/MTMR_PSM1/following/mtm/body/servo_cf");
  EXPECT_EQ(c.topics.cloud, "/stereo/points2");
  EXPECT_EQ(c.topics.camera_info, "/stereo/left/camera_info");
  EXPECT_TRUE(c.wrench_stamped);
  EXPECT_FALSE(c.pose_is_transform);
  EXPECT_TRUE(c.X_CP.matrix().isIdentity());
  EXPECT_EQ(c.frames_source, FramesSource::kMissing);
  // A dVRK console's force frame: HRSV (x to the operator's left, y up, z away from the
  // operator) against the camera's optical frame (x right, y down, z into the scene).
  EXPECT_TRUE(c.R_MC.isApprox(Eigen::Vector3d(-1, -1, 1).asDiagonal().toDenseMatrix()));
  EXPECT_TRUE(c.console.pointer.x_left);
  EXPECT_EQ(c.console.pointer.workspace.x_max_m, MasterWorkspace::RightMtm().x_max_m);
  EXPECT_GT(c.console.pointer.close_below_rad, 0);
  EXPECT_LT(c.console.pointer.close_below_rad, 0.8);
  EXPECT_GT(c.console.pointer.open_above_rad, c.console.pointer.close_below_rad);
  EXPECT_EQ(c.haptics.law.kp_N_per_m, 1000);
  EXPECT_EQ(c.haptics.law.kd_Ns_per_m, 10);
  EXPECT_EQ(c.haptics.law.f_max_N, 4);
  EXPECT_EQ(c.haptics.rate_hz, 1000);
}

TEST(NodeConfigTest, TheShippedFilesRestateTheDefaultsAndTheOneXProfile) {
  const NodeConfig d = DefaultNodeConfig();
  const NodeConfig two = LoadNodeConfig(std::string(KEEPOUT_ROS_CONFIG_DIR) + "/dvrk2.yaml");
  EXPECT_EQ(DescribeNodeConfig(two), DescribeNodeConfig(d));
  EXPECT_EQ(two.console.pointer.workspace.x_min_m, d.console.pointer.workspace.x_min_m);
  EXPECT_EQ(two.motion_scale, d.motion_scale);
  EXPECT_EQ(two.console.max_areas, d.console.max_areas);
  EXPECT_EQ(two.console.long_press_s, d.console.long_press_s);
  const NodeConfig one = LoadNodeConfig(std::string(KEEPOUT_ROS_CONFIG_DIR) + "/dvrk1.yaml");
  EXPECT_EQ(one.topics.mtm_pose, "/dvrk/MTMR/position_cartesian_current");
  EXPECT_EQ(one.topics.gripper, "/dvrk/MTMR/state_gripper_current");
  EXPECT_EQ(one.topics.coag, "/dvrk/footpedals/coag");
  EXPECT_EQ(one.topics.wrench, "/dvrk/MTMR/set_wrench_body");
  EXPECT_FALSE(one.wrench_stamped);
}

TEST(NodeConfigTest, ArmsTeleopFramesAndOverrides) {
  const NodeConfig c = ParseNodeConfig(YAML::Load(R"(
mtm: MTML
psm: PSM2
through_teleop: true
pose_type: TransformStamped
topics: {cloud: /endoscope/points}
frames:
  X_CP: [0, -1, 0, 0.1,  1, 0, 0, 0,  0, 0, 1, 0.05,  0, 0, 0, 1]
  R_MC: [1, 0, 0,  0, -1, 0,  0, 0, -1]
haptics: {kp: 500, passivity: false}
)"));
  EXPECT_EQ(c.topics.mtm_pose, "/MTML/measured_cp");
  EXPECT_EQ(c.topics.psm_pose, "/PSM2/measured_cp");
  EXPECT_EQ(c.topics.wrench, "/MTML_PSM2/following/mtm/body/servo_cf");
  // Through teleop the wrench is gated on the arm and on the pair following; the teleoperation
  // owns the MTM's gravity compensation.
  EXPECT_EQ(c.topics.master_state, "/MTML/operating_state");
  EXPECT_EQ(c.topics.following, "/MTML_PSM2/following");
  EXPECT_EQ(c.topics.gravity_compensation, "none");
  EXPECT_EQ(c.topics.cloud, "/endoscope/points");
  EXPECT_TRUE(c.pose_is_transform);
  EXPECT_EQ(c.console.pointer.workspace.x_max_m, MasterWorkspace::LeftMtm().x_max_m);
  EXPECT_TRUE((c.X_CP * Eigen::Vector3d(1, 0, 0)).isApprox(Eigen::Vector3d(0.1, 1, 0.05)));
  EXPECT_TRUE((c.R_MC * Eigen::Vector3d(0, 1, 1)).isApprox(Eigen::Vector3d(0, -1, -1)));
  EXPECT_EQ(c.haptics.law.kp_N_per_m, 500);
  EXPECT_FALSE(c.haptics.passivity.enabled);
}

// Both arms (issue 20, point 4): `arms:` names the pairs; the second's topics come from its own
// arm names as the first's do, its frames from its own frames: (or the first's where they do not
// depend on the PSM), and the mistakes a lab would make are named.
TEST(NodeConfigTest, BothArmsAreTwoPairsWithTheirOwnTopics) {
  const NodeConfig c = ParseNodeConfig(
      YAML::Load("arms: [{mtm: MTML, psm: PSM2}, {mtm: MTMR, psm: PSM1, topics: {gripper: /g}}]\n"
                 "frames: {psm_in_camera: true}"));
  EXPECT_EQ(c.mtm, "MTML");
  EXPECT_EQ(c.psm, "PSM2");
  EXPECT_EQ(c.topics.mtm_pose, "/MTML/measured_cp");
  EXPECT_EQ(c.topics.wrench, "/MTML_PSM2/following/mtm/body/servo_cf");
  // The first pair's master draws first: the pointer's workspace is MTML's.
  EXPECT_EQ(c.console.pointer.workspace.x_max_m, MasterWorkspace::LeftMtm().x_max_m);
  ASSERT_EQ(c.more_arms.size(), 1u);
  EXPECT_EQ(c.arms(), 2u);
  const ArmPair& r = c.more_arms[0];
  EXPECT_EQ(r.label(), "MTMR + PSM1");
  EXPECT_EQ(r.mtm_pose, "/MTMR/measured_cp");
  EXPECT_EQ(r.gripper, "/g");
  EXPECT_EQ(r.psm_pose, "/PSM1/measured_cp");
  EXPECT_EQ(r.wrench, "/MTMR_PSM1/following/mtm/body/servo_cf");
  EXPECT_EQ(r.master_state, "/MTMR/operating_state");
  EXPECT_EQ(r.following, "/MTMR_PSM1/following");
  EXPECT_EQ(r.guard_input, "/keepout/guard/MTMR/servo_cf");
  EXPECT_EQ(r.frames_source, FramesSource::kPsmInCamera);
  EXPECT_TRUE(r.X_CP.isApprox(c.X_CP));
  EXPECT_NO_THROW(c.RequireFrames());
  EXPECT_EQ(c.ArmWrenchTopic(0), "/MTML_PSM2/following/mtm/body/servo_cf");
  EXPECT_EQ(c.ArmWrenchTopic(1), "/MTMR_PSM1/following/mtm/body/servo_cf");
  EXPECT_EQ(c.PairAt(1).mtm, "MTMR");
  EXPECT_EQ(c.PairAt(0).wrench, c.topics.wrench);
  const LiveConsoleConfig live = c.ToLiveConsoleConfig();
  ASSERT_EQ(live.more_arms.size(), 1u);
  EXPECT_EQ(live.more_arms[0].label, "MTMR + PSM1");
  EXPECT_EQ(live.more_arms[0].tool, "/PSM1/measured_cp");
  EXPECT_EQ(live.first_label, "MTML + PSM2");
  EXPECT_NE(DescribeNodeConfig(c).find("and MTMR + PSM1: /MTMR/measured_cp"), std::string::npos)
      << DescribeNodeConfig(c);
  // A dry run previews each pair's wrench on its own topic; with the guard, each goes to its
  // own relay.
  const NodeConfig dry = ParseNodeConfig(
      YAML::Load("dry_run: true\narms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2}]\n"
                 "frames: {identity: true}"));
  EXPECT_EQ(dry.ArmWrenchTopic(0), "/keepout/wrench_preview");
  EXPECT_EQ(dry.ArmWrenchTopic(1), "/keepout/wrench_preview/MTML");
  const NodeConfig guarded = ParseNodeConfig(
      YAML::Load("guard: true\narms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2}]\n"
                 "frames: {identity: true}"));
  EXPECT_EQ(guarded.ArmWrenchTopic(1), "/keepout/guard/MTML/servo_cf");

  // A registration is one PSM's: the second pair needs its own.
  const std::string own = ErrorOf(
      "arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2}]\n"
      "frames: {X_CP: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}");
  EXPECT_NE(own.find("arms[1].frames: PSM2 needs its own PSM-to-camera transform"),
            std::string::npos)
      << own;
  const NodeConfig given = ParseNodeConfig(YAML::Load(
      "arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2, frames: {X_CP: [0, -1, 0, 0.01, "
      "1, 0, 0, 0, 0, 0, 1, 0.1, 0, 0, 0, 1], R_MC: [1, 0, 0, 0, 1, 0, 0, 0, 1]}}]\n"
      "frames: {X_CP: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}"));
  EXPECT_TRUE((given.more_arms[0].X_CP * Eigen::Vector3d(0.02, 0, 0))
                  .isApprox(Eigen::Vector3d(0.01, 0.02, 0.1)));
  EXPECT_TRUE(given.more_arms[0].R_MC.isIdentity());
  EXPECT_TRUE(given.R_MC.isApprox(Eigen::Vector3d(-1, -1, 1).asDiagonal().toDenseMatrix()));
  // No frames at all: the node refuses both, naming the second.
  const NodeConfig none =
      ParseNodeConfig(YAML::Load("arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2}]"));
  EXPECT_THROW(none.RequireFrames(), InputError);

  EXPECT_NE(ErrorOf("arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM1}]\n"
                    "frames: {identity: true}")
                .find("arms[1]: MTML + PSM1 shares an arm with arms[0] (MTMR + PSM1)"),
            std::string::npos);
  EXPECT_NE(ErrorOf("arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2}, {mtm: MTMX, "
                    "psm: PSM3}]")
                .find("arms: expected a list of 1 to 2 master-tool pairs"),
            std::string::npos);
  EXPECT_NE(ErrorOf("mtm: MTMR\narms: [{mtm: MTML, psm: PSM2}]").find("not also mtm: and psm:"),
            std::string::npos);
  EXPECT_NE(ErrorOf("arms: [{mtm: MTMR}]").find("arms[0]: needs mtm and psm"), std::string::npos);
  EXPECT_NE(ErrorOf("arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2, topics: {cloud: /c}}]")
                .find("arms[1].topics.cloud: unknown setting"),
            std::string::npos)
      << ErrorOf("arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2, topics: {cloud: /c}}]");
  EXPECT_NE(ErrorOf("arms: [{mtm: MTMR, psm: PSM1, frames: {identity: true}}]")
                .find("arms[0].frames: unknown setting"),
            std::string::npos);
  EXPECT_NE(ErrorOf("arms: {mtm: MTMR, psm: PSM1}").find("arms: expected a list"),
            std::string::npos);
}

TEST(NodeConfigTest, TheWrenchGatesFollowTheProfile) {
  const NodeConfig teleop = DefaultNodeConfig();  // dVRK 2.2: through the teleoperation
  EXPECT_TRUE(teleop.through_teleop);
  EXPECT_EQ(teleop.topics.wrench, "/MTMR_PSM1/following/mtm/body/servo_cf");
  EXPECT_EQ(teleop.topics.master_state, "/MTMR/operating_state");
  EXPECT_EQ(teleop.topics.following, "/MTMR_PSM1/following");
  EXPECT_EQ(teleop.topics.gravity_compensation, "none");  // the teleoperation's business
  const NodeConfig direct = ParseNodeConfig(YAML::Load("through_teleop: false"));
  EXPECT_EQ(direct.topics.wrench, "/MTMR/body/servo_cf");
  EXPECT_EQ(direct.topics.following, "none");
  EXPECT_EQ(direct.topics.gravity_compensation, "/MTMR/use_gravity_compensation");
  // dVRK 2.0 and 2.1 (TransformStamped poses): directly, unless told otherwise.
  EXPECT_FALSE(ParseNodeConfig(YAML::Load("pose_type: TransformStamped")).through_teleop);
  EXPECT_EQ(ErrorOf("profile: dvrk1\nthrough_teleop: true"),
            "through_teleop: dVRK 1.x has no /MTMR_PSM1/following/mtm/body/servo_cf");
  EXPECT_EQ(DefaultNodeConfig().topics.teleop_enable, "/console/teleop/enable");
  EXPECT_TRUE(DefaultNodeConfig().ToLiveConsoleConfig().teleop_pause);
  EXPECT_FALSE(ParseNodeConfig(YAML::Load("topics: {teleop_enable: none}"))
                   .ToLiveConsoleConfig()
                   .teleop_pause);
  const NodeConfig one = ParseNodeConfig(YAML::Load("profile: dvrk1"));
  EXPECT_EQ(one.topics.master_state, "none");  // dVRK 1.x has no CRTK operating state
  const NodeConfig off = ParseNodeConfig(YAML::Load("topics: {master_state: none}"));
  EXPECT_EQ(off.topics.master_state, "none");
  EXPECT_EQ(ErrorOf("topics: {following: MTMR_PSM1/following}"),
            "topics.following: 'MTMR_PSM1/following' must be an absolute name starting with '/', "
            "or none");
}

TEST(NodeConfigTest, StereoInputNamesTheImagePair) {
  const NodeConfig c = ParseNodeConfig(YAML::Load("input: stereo"));
  EXPECT_TRUE(c.stereo_input);
  EXPECT_EQ(c.topics.left_image, "/stereo/left/image_rect");
  EXPECT_EQ(c.topics.right_image, "/stereo/right/image_rect");
  EXPECT_EQ(c.topics.right_camera_info, "/stereo/right/camera_info");
  EXPECT_FALSE(DefaultNodeConfig().stereo_input);
  EXPECT_TRUE(DefaultNodeConfig().topics.left_image.empty());  // no overlay unless asked for
  EXPECT_EQ(ErrorOf("input: stereo\nstereo: {num_disparities: 50}"),
            "stereo.num_disparities must be a positive multiple of 16, at most 1024, got 50");
  EXPECT_FALSE(c.ToLiveConsoleConfig().stereo.half_resolution);
  const NodeConfig half =
      ParseNodeConfig(YAML::Load("input: stereo\nstereo: {half_resolution: true}"));
  EXPECT_TRUE(half.ToLiveConsoleConfig().stereo.half_resolution);
}

TEST(NodeConfigTest, FollowingTheTissueNeedsTheLeftImageAndNamesItsSettings) {
  EXPECT_FALSE(DefaultNodeConfig().follow_tissue);
  const NodeConfig c = ParseNodeConfig(
      YAML::Load("tracker: {follow_tissue: true, hold_s: 0.3, model: affine, min_inliers: 30}\n"
                 "topics: {left_image: /stereo/left/image_rect_color}"));
  EXPECT_NO_THROW(c.Validate());
  const LiveConsoleConfig live = c.ToLiveConsoleConfig();
  EXPECT_TRUE(live.follow_tissue);
  EXPECT_DOUBLE_EQ(live.follow_hold_s, 0.3);
  EXPECT_DOUBLE_EQ(live.fade_out_s, c.haptics.ramp_s);  // the fade is the loop's ramp
  EXPECT_EQ(live.tracker.model, TrackerConfig::Model::kAffine);
  EXPECT_EQ(live.tracker.min_inliers, 30);
  EXPECT_EQ(live.sources.left_image, "/stereo/left/image_rect_color");
  EXPECT_NE(DescribeNodeConfig(c).find("each area follows the tissue in /stereo/left/image_rect"),
            std::string::npos);
  // Each frame moves the areas by the tissue's rigid motion first, unless told not to.
  EXPECT_TRUE(live.follow_rigid);
  EXPECT_NE(DescribeNodeConfig(c).find("(moved by its rigid motion each frame, then rebuilt)"),
            std::string::npos);
  const NodeConfig rebuilt = ParseNodeConfig(YAML::Load(
      "tracker: {follow_tissue: true, rigid: false}\ntopics: {left_image: /stereo/left/image}"));
  EXPECT_FALSE(rebuilt.ToLiveConsoleConfig().follow_rigid);
  EXPECT_NE(DescribeNodeConfig(rebuilt).find("(rebuilt each frame)"), std::string::npos);
  EXPECT_NE(ErrorOf("tracker: {rigid: sometimes}").find("tracker.rigid"), std::string::npos)
      << ErrorOf("tracker: {rigid: sometimes}");
  // With stereo input the left image is the pair's.
  EXPECT_NO_THROW(
      ParseNodeConfig(YAML::Load("input: stereo\ntracker: {follow_tissue: true}")).Validate());
  auto validate = [](const std::string& yaml) {
    try {
      ParseNodeConfig(YAML::Load(yaml)).Validate();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(validate("tracker: {follow_tissue: true}").find("set topics.left_image"),
            std::string::npos);
  EXPECT_EQ(validate("input: stereo\ntracker: {follow_tissue: true, hold_s: -1}"),
            "tracker.hold_s must be in [0, 10], got -1");
  EXPECT_NE(ErrorOf("tracker: {model: rigid}").find("tracker.model"), std::string::npos)
      << ErrorOf("tracker: {model: rigid}");
  EXPECT_NE(ErrorOf("tracker: {follow: true}").find("tracker.follow"), std::string::npos);
}

TEST(NodeConfigTest, MistakesAreNamed) {
  EXPECT_EQ(ErrorOf("haptics: {kp: stiff}"), "haptics.kp: expected a number, got 'stiff'");
  EXPECT_EQ(ErrorOf("hapitcs: {kp: 3}"), "hapitcs: unknown setting (a typo?)");
  EXPECT_EQ(ErrorOf("topics: {clouds: /x}"), "topics.clouds: unknown setting (a typo?)");
  EXPECT_EQ(ErrorOf("profile: dvrk3"), "profile: 'dvrk3' is not one of dvrk2, dvrk24, dvrk1");
  EXPECT_NE(ErrorOf("pointer: {gripper_close_below_rad: 0.9}").find("(0, 0.8)"), std::string::npos);
  EXPECT_NE(ErrorOf("frames: {R_MC: [1, 0, 0, 0, 1, 0, 0, 0, 2]}").find("rotation"),
            std::string::npos);
  EXPECT_NE(ErrorOf("frames: {X_CP: [1, 2]}").find("list of 16 numbers"), std::string::npos);
  EXPECT_NE(ErrorOf("topics: {cloud: points}").find("absolute"), std::string::npos);
  // Each setting's rule is named with the key as the file spells it, and the value as written.
  EXPECT_EQ(ErrorOf("haptics: {max_force: -1}"),
            "haptics.max_force must be finite and >= 0, got -1");
  EXPECT_EQ(ErrorOf("haptics: {kp: -1}"), "haptics.kp must be finite and >= 0, got -1");
  EXPECT_EQ(ErrorOf("haptics: {rate_hz: 5}"), "haptics.rate_hz must be in [10, 20000], got 5");
  EXPECT_EQ(ErrorOf("haptics: {velocity_cutoff_hz: 0}"),
            "haptics.velocity_cutoff_hz must be finite and > 0, got 0");
  EXPECT_EQ(ErrorOf("haptics: {jaw_length_m: 0.1}"),
            "haptics.jaw_length_m must be in [0, 0.064], got 0.1");
  EXPECT_EQ(ErrorOf("haptics: {rearm_samples: 0}"),
            "haptics.rearm_samples must be a whole number in [1, 1000], got 0");
  EXPECT_EQ(ErrorOf("haptics: {thickness_m: 0}"),
            "haptics.thickness_m must be finite and > 0, got 0");
  EXPECT_EQ(ErrorOf("haptics: {pixel_step: 0}"),
            "haptics.pixel_step must be a whole number in [1, 16], got 0");
  EXPECT_EQ(ErrorOf("haptics: {pixel_step: 1.5}").rfind("haptics.pixel_step", 0), 0u)
      << ErrorOf("haptics: {pixel_step: 1.5}");
  EXPECT_EQ(DefaultNodeConfig().console.solid.pixel_step, 1);
  EXPECT_EQ(ParseNodeConfig(YAML::Load("haptics: {pixel_step: 2}")).console.solid.pixel_step, 2);
  // The startup line says so when the solid is not on every pixel, and not otherwise.
  EXPECT_NE(DescribeNodeConfig(ParseNodeConfig(YAML::Load("haptics: {pixel_step: 2}")))
                .find("; the keep-out solid on every 2 pixels (haptics.pixel_step)"),
            std::string::npos);
  EXPECT_EQ(DescribeNodeConfig(DefaultNodeConfig()).find("pixel_step"), std::string::npos);
  EXPECT_EQ(ErrorOf("pointer: {build_threads: 0}"),
            "pointer.build_threads must be a whole number in [1, 64], got 0");
  EXPECT_EQ(ErrorOf("pointer: {double_tap_s: 3}"),
            "pointer.double_tap_s must be in (0, 2] s, got 3");
  EXPECT_EQ(ErrorOf("pointer: {max_areas: 17}"),
            "pointer.max_areas must be a whole number in [1, 16], got 17");
  EXPECT_EQ(ErrorOf("pointer: {long_press_s: 0}"),
            "pointer.long_press_s must be in (0, 10] s, got 0");
  EXPECT_EQ(ErrorOf("pointer: {gripper_open_above_rad: 0.2}"),
            "pointer.gripper_open_above_rad must be above gripper_close_below_rad (0.25), got 0.2");
  EXPECT_EQ(ErrorOf("pointer: {workspace: [0.1, 0.05, 0, 0.1]}"),
            "pointer.workspace x_max must be above x_min (0.1 m), got 0.05");
  EXPECT_EQ(ErrorOf("frames: {motion_scale: 0}"),
            "frames.motion_scale must be finite and > 0, got 0");
  EXPECT_NE(ErrorOf("[1, 2]").find("map"), std::string::npos);
  EXPECT_THROW(LoadNodeConfig("/nonexistent/keepout.yaml"), InputError);
  // A key that is not a name (yaml-cpp's TypedBadConversion escaped and aborted the node), a
  // value that is a map where a name is expected, and a directory for the file.
  EXPECT_NE(ErrorOf("[a, b]: 1").find("a setting's name must be a word"), std::string::npos);
  EXPECT_NE(ErrorOf("haptics: {{x: 1}: 2}").find("haptics: a setting's name must be a word"),
            std::string::npos);
  EXPECT_NE(ErrorOf("profile: {a: 1}").find("profile: expected a string"), std::string::npos);
  try {
    LoadNodeConfig(KEEPOUT_ROS_CONFIG_DIR);
    ADD_FAILURE() << "a directory was read as a config";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

// dVRK 2.4 (sawIntuitiveResearchKit 2.4.0, system_ROS::add_topics_console): the console's
// events are <console>/clutch, /camera and /operator_present (sensor_msgs/Joy); raw pedals only
// with dvrk_system -K, so the pointer pedal must be named; the arms and teleop are 2.2's.

// The area follows the camera where the tool's poses come in the camera arm's moving tip frame
// (psm_in_camera: a dVRK with its SUJ) and the ECM's pose is subscribed; it can be asked for
// with X_CP or identity frames, and refused where the tool's frame is its own fixed base.
// The task mode (issue 19): the virtual tool is keepout's own teleoperation in the camera frame,
// so the node drives the MTM directly, pauses no dVRK teleoperation and needs no frames; the
// jaws are the trial's.
TEST(NodeConfigTest, TheTaskModeDrivesTheMtmDirectlyAndNeedsNoFrames) {
  const NodeConfig c = ParseNodeConfig(YAML::Load(
      "task: nephrectomy\ntrial: {record: /tmp/t.csv, participant: P1, modality: unconstrained, "
      "repetition: 2, order: 3, time_limit_s: 90}\n"));
  EXPECT_TRUE(c.task.nephrectomy);
  EXPECT_EQ(c.task.record, "/tmp/t.csv");
  EXPECT_EQ(c.task.participant, "P1");
  EXPECT_EQ(c.task.modality, Modality::kUnconstrained);
  EXPECT_EQ(c.task.repetition, 2);
  EXPECT_EQ(c.task.order, 3);
  EXPECT_EQ(c.task.time_limit_s, 90);
  EXPECT_FALSE(c.through_teleop);
  EXPECT_FALSE(c.teleop_pause);
  EXPECT_EQ(c.topics.wrench, "/MTMR/body/servo_cf");
  EXPECT_EQ(c.topics.following, "none");
  EXPECT_EQ(c.topics.gravity_compensation, "/MTMR/use_gravity_compensation");
  EXPECT_EQ(c.topics.ecm_pose, "none");
  EXPECT_EQ(c.frames_source, FramesSource::kIdentity);
  EXPECT_NO_THROW(c.RequireFrames());
  const TrialConfig trial;
  EXPECT_EQ(c.haptics.tool.jaw_length_m, trial.jaw_length_m);
  EXPECT_EQ(c.haptics.tool.radius_m, trial.tool_radius_m);
  EXPECT_NE(DescribeNodeConfig(c).find("TASK MODE"), std::string::npos);
  EXPECT_EQ(DescribeNodeConfig(DefaultNodeConfig()).find("TASK MODE"), std::string::npos);
  // The defaults: constrained, participant 1, repetition 1, no order, 120 s; a tool set stays.
  const NodeConfig d = ParseNodeConfig(
      YAML::Load("task: nephrectomy\ntrial: {record: t.csv}\nhaptics: {tool_radius_m: 0.001}\n"));
  EXPECT_EQ(d.task.modality, Modality::kConstrained);
  EXPECT_EQ(d.task.participant, "1");
  EXPECT_EQ(d.task.repetition, 1);
  EXPECT_EQ(d.task.order, 0);
  EXPECT_EQ(d.task.time_limit_s, 120);
  EXPECT_EQ(d.haptics.tool.radius_m, 0.001);
  EXPECT_EQ(d.haptics.tool.jaw_length_m, trial.jaw_length_m);
  EXPECT_FALSE(DefaultNodeConfig().task.nephrectomy);
}

TEST(NodeConfigTest, TaskModeMistakesAreNamed) {
  const std::string task = "task: nephrectomy\n";
  const std::string record = "trial: {record: t.csv}\n";
  for (const auto& [yaml, words] : std::vector<std::pair<std::string, std::string>>{
           {"trial: {record: t.csv}\n", "trial: only with task: nephrectomy"},
           {"task: kidney\n", "task: 'kidney' is not one of none, nephrectomy"},
           {task, "trial.record: task: nephrectomy needs the trials CSV"},
           {task + record + "frames: {psm_in_camera: true}\n", "frames: not with task"},
           {task + record + "through_teleop: true\n", "through_teleop: not with task"},
           {task + record + "input: stereo\n", "input: stereo: not with task"},
           {task + record + "tracker: {follow_tissue: true, }\ntopics: {left_image: /l}\n",
            "tracker.follow_tissue: not with task"},
           {task + "trial: {record: t.csv, modality: both}\n",
            "trial.modality: 'both' is not one of constrained, unconstrained"},
           {task + "trial: {record: t.csv, repetition: 0}\n", "trial.repetition: must be 1"},
           {task + "trial: {record: t.csv, order: -1}\n", "trial.order"},
           {task + "trial: {record: t.csv, time_limit_s: 0}\n", "trial.time_limit_s"},
           {task + "trial: {record: t.csv, tumour: t.stl}\n", "need trial.kidney"},
           {task + "trial: {record: t.csv, participnt: 2}\n", "trial.participnt: unknown setting"},
           {task + "trial: {record: t.csv, participant: ''}\n", "trial.participant"},
       }) {
    const std::string error = ErrorOf(yaml);
    EXPECT_NE(error.find(words), std::string::npos) << yaml << " gave '" << error << "'";
  }
}

TEST(NodeConfigTest, TheShippedTaskFileKeepsItsRecordBesideIt) {
  const std::string dir = KEEPOUT_ROS_CONFIG_DIR;
  const NodeConfig c = LoadNodeConfig(dir + "/task.yaml");
  EXPECT_TRUE(c.task.nephrectomy);
  EXPECT_EQ(std::filesystem::path(c.task.record), std::filesystem::path(dir) / "trials.csv");
  EXPECT_EQ(c.task.modality, Modality::kConstrained);
  EXPECT_NO_THROW(c.RequireFrames());
}

TEST(NodeConfigTest, TheAreaFollowsTheCameraWhereThePsmIsInTheCamerasFrame) {
  const NodeConfig suj = ParseNodeConfig(YAML::Load("frames: {psm_in_camera: true}"));
  EXPECT_TRUE(suj.console.track_camera);
  EXPECT_TRUE(suj.haptics.track_camera);
  EXPECT_EQ(suj.haptics.max_camera_pose_age_s, 0.1);
  EXPECT_EQ(suj.ToLiveConsoleConfig().sources.camera_pose, "/ECM/measured_cp");
  const NodeConfig no_ecm =
      ParseNodeConfig(YAML::Load("frames: {psm_in_camera: true}\ntopics: {ecm_pose: none}"));
  EXPECT_FALSE(no_ecm.console.track_camera);
  EXPECT_FALSE(no_ecm.haptics.track_camera);
  const NodeConfig off =
      ParseNodeConfig(YAML::Load("frames: {psm_in_camera: true, track_camera: false}"));
  EXPECT_FALSE(off.console.track_camera);
  const NodeConfig identity = ParseNodeConfig(YAML::Load("frames: {identity: true}"));
  EXPECT_FALSE(identity.console.track_camera);  // a simulator's choice: asked for, not assumed
  const NodeConfig asked = ParseNodeConfig(
      YAML::Load("frames: {identity: true, track_camera: true}\nhaptics: {max_camera_pose_age_s: "
                 "0.05}"));
  EXPECT_TRUE(asked.haptics.track_camera);
  EXPECT_EQ(asked.haptics.max_camera_pose_age_s, 0.05);
  EXPECT_EQ(asked.console.max_camera_pose_age_s, 0.05);
  EXPECT_NE(ErrorOf("frames: {psm_in_camera: true, track_camera: true}\ntopics: {ecm_pose: none}")
                .find("frames.track_camera: needs the camera arm's pose"),
            std::string::npos);
  EXPECT_EQ(ErrorOf("haptics: {max_camera_pose_age_s: 0}"),
            "haptics.max_camera_pose_age_s must be finite and > 0, got 0");
}

TEST(NodeConfigTest, TheDvrk24ProfileUsesTheConsolesPedalsAndAsksForThePointerPedal) {
  const std::string missing = ErrorOf("profile: dvrk24");
  EXPECT_NE(missing.find("topics.coag"), std::string::npos) << missing;
  EXPECT_NE(missing.find("-K"), std::string::npos) << missing;
  EXPECT_NE(missing.find("operator_present"), std::string::npos) << missing;
  const NodeConfig c = LoadNodeConfig(std::string(KEEPOUT_ROS_CONFIG_DIR) + "/dvrk24.yaml");
  EXPECT_EQ(c.profile, Profile::kDvrk24);
  EXPECT_EQ(c.topics.clutch, "/console/clutch");
  EXPECT_EQ(c.topics.camera_pedal, "/console/camera");
  EXPECT_EQ(c.topics.coag, "/IO/IO1/bicoag");
  EXPECT_EQ(c.topics.mtm_pose, "/MTMR/measured_cp");
  EXPECT_TRUE(c.through_teleop);
  EXPECT_EQ(c.topics.wrench, "/MTMR_PSM1/following/mtm/body/servo_cf");
  EXPECT_EQ(c.topics.following, "/MTMR_PSM1/following");
  EXPECT_EQ(c.topics.teleop_enable, "/console/teleop/enable");
  EXPECT_TRUE(c.wrench_stamped);
  EXPECT_NE(DescribeNodeConfig(c).find("dVRK 2.4"), std::string::npos);
}

// The node will not start on frames nobody gave it; the message says how to get them.
TEST(NodeConfigTest, MissingFramesAreRefusedWithHowToGetThem) {
  const NodeConfig none = DefaultNodeConfig();
  try {
    none.RequireFrames();
    ADD_FAILURE() << "missing frames were accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("dvrk_camera_registration"), std::string::npos) << m;
    EXPECT_NE(m.find("frames.registration"), std::string::npos) << m;
    EXPECT_NE(m.find("frames.psm_in_camera: true"), std::string::npos) << m;
    EXPECT_NE(m.find("frames: {identity: true}"), std::string::npos) << m;
  }
  const NodeConfig identity = ParseNodeConfig(YAML::Load("frames: {identity: true}"));
  EXPECT_NO_THROW(identity.RequireFrames());
  EXPECT_TRUE(identity.X_CP.matrix().isIdentity());
  const NodeConfig matrix =
      ParseNodeConfig(YAML::Load("frames: {X_CP: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}"));
  EXPECT_NO_THROW(matrix.RequireFrames());  // an identity given on purpose is given
  // A registered dVRK reports the PSM in its camera frame, OpenCV's with x and y negated.
  const NodeConfig registered = ParseNodeConfig(YAML::Load("frames: {psm_in_camera: true}"));
  EXPECT_NO_THROW(registered.RequireFrames());
  EXPECT_TRUE((registered.X_CP * Eigen::Vector3d(0.01, 0.02, 0.1))
                  .isApprox(Eigen::Vector3d(-0.01, -0.02, 0.1)));
  // The ECM tip's frame sits between the lenses; the cloud's is the left lens's, 2.5 mm to the
  // left (OpenCV x is right): a point on the camera's axis is 2.5 mm right of the left lens.
  const NodeConfig lens =
      ParseNodeConfig(YAML::Load("frames: {psm_in_camera: true, left_lens_m: [-0.0025, 0, 0]}"));
  EXPECT_TRUE((lens.X_CP * Eigen::Vector3d(0, 0, 0.1)).isApprox(Eigen::Vector3d(0.0025, 0, 0.1)));
  EXPECT_NE(ErrorOf("frames: {identity: true, psm_in_camera: true}").find("give one of"),
            std::string::npos);
  EXPECT_NE(ErrorOf("frames: {identity: true, left_lens_m: [0.01, 0, 0]}").find("only with"),
            std::string::npos);
}

// dvrk_camera_registration's two output files, written as its camera_registration.py writes
// them (the -open-cv one a JSON object; the -dVRK one a bare "base-frame": {...} fragment, meant
// for pasting into the dVRK's configuration, with x and y negated). Both give the same X_CP, and
// X_CP maps a point of the PSM's RCM frame where the registration's transform (R p + t) does.
class RegistrationFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("keepout_registration_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    T_ = Eigen::Isometry3d::Identity();
    T_.linear() = (Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()) *
                   Eigen::AngleAxisd(2.0, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
    T_.translation() = Eigen::Vector3d(0.05, -0.02, 0.15);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  static std::string Rows(const Eigen::Matrix4d& M) {
    std::ostringstream out;
    out.precision(17);
    out << "[";
    for (int r = 0; r < 4; ++r) {
      out << (r ? ", [" : "[");
      for (int c = 0; c < 4; ++c) out << (c ? ", " : "") << M(r, c);
      out << "]";
    }
    out << "]";
    return out.str();
  }
  std::filesystem::path Write(const std::string& name, const std::string& text) {
    auto path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }
  std::filesystem::path OpenCvFile(const std::string& name = "PSM1-registration-open-cv.json") {
    return Write(name, "{\n\"base-frame\": {\"reference-frame\": \"camera\", \"transform\": " +
                           Rows(T_.matrix()) + "}\n}\n");
  }
  std::filesystem::path DvrkFile(double scale = 1) {
    Eigen::Matrix4d M = T_.matrix();
    M.row(0) *= -1;
    M.row(1) *= -1;
    M(0, 3) *= scale;
    M(1, 3) *= scale;
    M(2, 3) *= scale;
    return Write(
        "PSM1-registration-dVRK.json",
        "\"base-frame\": {\"reference-frame\": \"camera\", \"transform\": " + Rows(M) + "}\n");
  }
  std::string ErrorOfFile(const std::filesystem::path& file, const std::string& extra = "") {
    try {
      ParseNodeConfig(YAML::Load("frames: {registration: " + file.string() + extra + "}"));
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  std::filesystem::path dir_;
  Eigen::Isometry3d T_;
};

TEST_F(RegistrationFileTest, BothVariantsGiveTheRegistrationsTransform) {
  const NodeConfig cv =
      ParseNodeConfig(YAML::Load("frames: {registration: " + OpenCvFile().string() + "}"));
  const NodeConfig dvrk =
      ParseNodeConfig(YAML::Load("frames: {registration: " + DvrkFile().string() + "}"));
  EXPECT_EQ(cv.frames_source, FramesSource::kRegistration);
  EXPECT_NO_THROW(cv.RequireFrames());
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.01, -0.03, 0.12),
                                   Eigen::Vector3d(-0.05, 0.02, 0.2)}) {
    const Eigen::Vector3d expected = T_.linear() * p + T_.translation();
    EXPECT_TRUE((cv.X_CP * p).isApprox(expected, 1e-12)) << (cv.X_CP * p).transpose();
    EXPECT_TRUE((dvrk.X_CP * p).isApprox(expected, 1e-12)) << (dvrk.X_CP * p).transpose();
  }
  EXPECT_NE(DescribeNodeConfig(cv).find("PSM1-registration-open-cv.json"), std::string::npos);
}

TEST_F(RegistrationFileTest, ARelativePathIsTheConfigFilesNeighbour) {
  OpenCvFile();
  const auto config =
      Write("keepout.yaml", "frames: {registration: PSM1-registration-open-cv.json}\n");
  const NodeConfig c = LoadNodeConfig(config.string());
  EXPECT_TRUE((c.X_CP * Eigen::Vector3d::Zero()).isApprox(T_.translation()));
}

TEST_F(RegistrationFileTest, ARegisteredPsmInItsOwnBaseCannotFollowTheCamera) {
  const NodeConfig c =
      ParseNodeConfig(YAML::Load("frames: {registration: " + OpenCvFile().string() + "}"));
  EXPECT_FALSE(c.console.track_camera);
  EXPECT_NE(ErrorOfFile(OpenCvFile(), ", track_camera: true")
                .find("frames.track_camera: the PSM's poses come in its own base"),
            std::string::npos)
      << ErrorOfFile(OpenCvFile(), ", track_camera: true");
}

TEST_F(RegistrationFileTest, BadFilesAreNamed) {
  EXPECT_NE(ErrorOfFile(dir_ / "PSM1-registration-open-cv.json").find("no such file"),
            std::string::npos);
  // An unknown name needs the convention said.
  const auto renamed = OpenCvFile("psm1.json");
  EXPECT_NE(ErrorOfFile(renamed).find("registration_convention"), std::string::npos);
  const NodeConfig said = ParseNodeConfig(YAML::Load("frames: {registration: " + renamed.string() +
                                                     ", registration_convention: open-cv}"));
  EXPECT_TRUE((said.X_CP * Eigen::Vector3d::Zero()).isApprox(T_.translation()));
  // A camera calibrated in millimetres gives a registration in millimetres.
  EXPECT_NE(ErrorOfFile(DvrkFile(1000)).find("millimetres"), std::string::npos);
  // The Fixed-SUJ variant (-e ECM) belongs in suj-fixed.json.
  const auto suj = Write("PSM1-registration-dVRK.json",
                         "{\"name\": \"PSM1\", \"measured_cp\": " + Rows(T_.matrix()) + "}\n");
  EXPECT_NE(ErrorOfFile(suj).find("psm_in_camera"), std::string::npos) << ErrorOfFile(suj);
  EXPECT_NE(ErrorOfFile(Write("PSM1-registration-open-cv.json", "{\"base-frame\": ")).find("JSON"),
            std::string::npos);
  EXPECT_NE(ErrorOfFile(Write("PSM1-registration-open-cv.json",
                              "{\"base-frame\": {\"transform\": [[1, 0, 0, 0], [0, 1, 0, 0]]}}"))
                .find("4 rows"),
            std::string::npos);
  EXPECT_NE(ErrorOfFile(Write("PSM1-registration-open-cv.json",
                              "{\"base-frame\": {\"transform\": [[2, 0, 0, 0], [0, 1, 0, 0], "
                              "[0, 0, 1, 0], [0, 0, 0, 1]]}}"))
                .find("not a rotation"),
            std::string::npos);
}

}  // namespace
}  // namespace keepout::ros_node
