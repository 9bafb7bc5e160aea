#pragma once

// A private ROS world for the node's tests and its latency benchmark: a rosmaster on a free
// loopback port, keepout_node (and rosbag) as child processes, and a fake dVRK in this process.

#include <atomic>
#include <cmath>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/PointCloud2.h>
#include <sys/types.h>

namespace keepout::ros_node::testing {

/// A child process (its own process group), stopped with SIGINT, then SIGKILL, when destroyed.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::filesystem::path& log);
  ~Child();
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  pid_t pid() const { return pid_; }
  /// Sends `signal` and waits up to `timeout_s`; returns the exit status (-1: still running).
  int Stop(int signal, double timeout_s);
  bool Running();

 private:
  pid_t pid_ = -1;
  int status_ = -1;
};

/// rosmaster on a free port; sets ROS_MASTER_URI, ROS_IP and ROS_HOME for this process and its
/// children, and ros::init()s this process as the fake dVRK. One per process (roscpp initialises
/// once): Get() starts it on first use; it stops at exit.
class RosWorld {
 public:
  static RosWorld& Get();
  ~RosWorld();
  const std::filesystem::path& dir() const { return dir_; }
  std::string master_uri() const { return master_uri_; }

 private:
  RosWorld();
  std::filesystem::path dir_;
  std::string master_uri_;
  std::unique_ptr<Child> master_;
};

/// What the fake dVRK receives from the node.
struct WrenchRecord {
  double t = 0;  ///< receipt, ros::WallTime seconds
  Eigen::Vector3d f{0, 0, 0};
  double stamp = 0;  ///< the WrenchStamped's header stamp (0 for a plain Wrench)
  /// When the node sent it: its stamp, or the receipt for a plain Wrench.
  double sent() const { return stamp > 0 ? stamp : t; }
};

/// The fake dVRK: MTM and PSM poses at `rate_hz` (dVRK teleoperation: the PSM follows the MTM
/// at `scale` from an offset), gripper and pedals, and a 10 Hz organised cloud of a flat plane at
/// depth `plane_z` (160 x 120, fx = fy = 150) with its camera_info.
///
/// Its frames are a registered dVRK's: MTM poses in the console's HRSV frame (x to the operator's
/// left, y up, z away from the operator); PSM poses in the dVRK's camera frame (OpenCV's optical
/// frame with x and y negated), which keepout_node reads with frames.psm_in_camera: true. Tool
/// positions in this class's interface (PlaceTool, Tool) are in the patient frame W: the OpenCV
/// camera frame at the start (the camera's own until the ECM moves, MoveEcm).
class FakeDvrk {
 public:
  struct Options {
    bool dvrk1 = false;
    /// dVRK 2.4 (dvrk_system): the console's /console/{clutch,camera,operator_present}, and the
    /// raw pedals (dvrk_system -K) under /IO/IO1/; the pointer pedal is `pointer_pedal`.
    bool dvrk24 = false;
    std::string pointer_pedal = "/IO/IO1/bicoag";
    /// The endoscope's namespace: the cloud on CAMERA/points2, the camera_info on
    /// CAMERA/left/camera_info (a dvrk_video rig publishes under its own name).
    std::string camera = "/stereo";
    double rate_hz = 1000;
    double scale = 0.2;
    double plane_z = 0.1;
    /// Publish a rectified stereo pair of the textured plane (mono8, baseline 20 mm) on
    /// /stereo/{left,right}/image_rect with both camera_infos, instead of the cloud.
    bool stereo = false;
    /// With the cloud, also publish the textured plane's left image (mono8) on
    /// /stereo/left/image_rect, as a stereo rig's driver publishes its rectified left image beside
    /// the cloud: what the node follows the tissue in (tracker.follow_tissue).
    bool left_image = false;
    /// Both arms (issue 20): a second teleoperated pair, MTML + PSM2, beside MTMR + PSM1. Each
    /// pair is its own teleoperation component on the dVRK (/MTML_PSM2/following, its own
    /// servo_cf, the MTM's own operating_state and gripper); /console/teleop/enable switches
    /// both. Its PSM is reported in the camera frame too (the SUJ), its poses at the same rate.
    bool second_pair = false;
  };
  /// The pairs: 0 is MTMR + PSM1, 1 is MTML + PSM2 (Options::second_pair). Below, `arm` names
  /// one (default the first).
  explicit FakeDvrk(const Options& options);
  ~FakeDvrk();

  /// Waits until keepout_node subscribes to the PSM pose and the cloud and advertises the wrench.
  /// `wrench`: and that its wrench reaches the MTM (false for a dry run, whose MTM gets none).
  bool WaitForNode(double timeout_s, bool wrench = true);
  /// Waits until `count` subscribers listen to the PSM pose, the coag pedal and the cloud (the
  /// node, and rosbag record when it runs).
  bool WaitForSubscribers(int count, double timeout_s);
  /// A pedal press and release (sensor_msgs/Joy buttons[0] 1 then 0).
  void TapPedal(const std::string& pedal);  // "coag", "camera", "clutch"
  void SetGripper(double rad, int arm = 0);
  /// Moves the MTM (base frame) to p over `duration_s`, the PSM following.
  void MoveMtm(const Eigen::Vector3d& p, double duration_s, int arm = 0);
  /// The MTM position (HRSV) that places the node's pointer at pixel (u, v) of an image
  /// `width` x `height` (the plane's by default): the inverse of appendix A on the thesis's
  /// right-MTM workspace, restated in HRSV.
  static Eigen::Vector3d MtmForPixel(double u, double v, int width = kWidth, int height = kHeight);
  /// Waits until keepout_node in its task mode listens to the MTM (its pose, gripper and the
  /// pointer pedal) and advertises its wrench: it takes no PSM pose and no cloud.
  bool WaitForTaskNode(double timeout_s);
  /// Draws a closed outline (pixels of an image `width` x `height`) in pointer mode: coag tap
  /// until the node says "drawing", the hand to the first vertex, the gripper closed round the
  /// outline, `segment_s` a side, and opened.
  void DrawOutline(const std::vector<Eigen::Vector2d>& outline_px, int width, int height,
                   double segment_s = 0.02);
  /// A hand motion (HRSV) as the tool's motion in C, before the teleoperation's scale.
  static Eigen::Vector3d HandToCamera(const Eigen::Vector3d& v_M);
  /// Sets the PSM's offset so that the tool is at p_W (the patient frame W: the camera's OpenCV
  /// frame at the start) for the current MTM.
  void PlaceTool(const Eigen::Vector3d& p_W, int arm = 0);
  Eigen::Vector3d Tool(int arm = 0) const;
  Eigen::Vector3d Mtm(int arm = 0) const;
  /// Draws the rectangle (u0, v0)-(u1, v1): coag tap, gripper closed, trace, gripper open; with
  /// `arm` 1 the second master takes the pointer first (a squeeze of its gripper) and draws.
  void DrawRectangle(double u0, double v0, double u1, double v1, int arm = 0);
  /// Moves the ECM (the camera) by `delta_C` along its own optical axes and turns it by `turn`
  /// about its own origin (axis in its own frame), over `duration_s` (0: at once; returns when
  /// done). As a dVRK with its SUJ does, the PSM, fixed in the patient, is reported in the moved
  /// camera's frame, the ECM's pose goes out on /ECM/measured_cp with the arms', the cloud shows
  /// the plane as the moved camera sees it, and the teleoperation then moves the tool along the
  /// hand's motion as the new view shows it.
  void MoveEcm(const Eigen::Vector3d& delta_C,
               const Eigen::AngleAxisd& turn = Eigen::AngleAxisd(0, Eigen::Vector3d::UnitZ()),
               double duration_s = 0);
  /// The camera's pose X_WC in the patient frame W (OpenCV axes; the camera's frame at the start).
  Eigen::Isometry3d Ecm() const;
  /// The tissue slides along the plane by `delta_W` (x, y in W) over `duration_s`, in ten steps
  /// a second (returns when done): its texture moves in the images, its depth stays (the cloud
  /// is unchanged). Shifts accumulate. The images also follow an ECM moved across the plane
  /// (MoveEcm along x and y, not turned): a turn or a move along the axis is seen by the cloud
  /// alone.
  void SlideTissue(const Eigen::Vector2d& delta_W, double duration_s);
  /// Stops (starts) publishing pair `arm`'s MTM and PSM poses (a dead arm's bridge).
  void StopPoses(int arm = 0) { pairs_[arm].poses_on = false; }
  void StartPoses(int arm = 0) { pairs_[arm].poses_on = true; }
  /// Waits for /keepout/state to start with `prefix` ("armed", "drawing"...).
  bool WaitForState(const std::string& prefix, double timeout_s);
  /// Waits for /keepout/state to contain `part`.
  bool WaitForStateText(const std::string& part, double timeout_s);
  std::string LastState();
  /// Publishes malformed clouds (data shorter than the header says) instead of the plane.
  void SendBadClouds(bool on) { bad_clouds_ = on; }
  /// Every wrench (servo_cf) the MTM received since `since_t`, on /MTMR/body/servo_cf or through
  /// the teleoperation (/MTMR_PSM1/following/mtm/body/servo_cf, applied only while following):
  /// on the dVRK each direct one switches the MTM to effort mode and cancels a running move, so
  /// their number is part of the contract.
  std::vector<WrenchRecord> Wrenches(double since_t = 0, int arm = 0);
  /// The wrenches the node sent (by their stamps) since `since_t`, once every one sent before
  /// this call has arrived: it waits (up to `timeout_s`) for one sent after the call. A loaded
  /// machine delivers the 1 kHz stream late and in bursts, so wrenches received after a moment
  /// can have been sent, from an earlier pose, before it: a test of what the node did from a
  /// moment on reads this, not the receipt times.
  std::vector<WrenchRecord> WrenchesSentSince(double since_t, double timeout_s = 10, int arm = 0);
  /// The force the MTM applies now: the last wrench it received while ENABLED, held with no
  /// timeout (as the dVRK does); zero before the first.
  Eigen::Vector3d AppliedForce(int arm = 0);
  /// The MTM's CRTK operating state (dVRK 2.x): published on /MTMR/operating_state when it
  /// changes, as the dVRK's ROS bridge does (an event, not latched). A servo_cf that arrives while
  /// the arm is not ENABLED and homed is refused (recorded, not applied). Starts ENABLED, homed.
  void SetMtmState(const std::string& state, bool homed, int arm = 0);
  /// servo_cf messages refused because the arm was not ENABLED and homed.
  std::size_t RefusedWrenches(int arm = 0);
  /// What keepout_node last sent on /MTMR/use_gravity_compensation (false: nothing).
  bool GravityCompensation();
  /// The console's teleoperation, as the dVRK's: while enabled the PSM follows the MTM and its
  /// jaws the MTM's gripper; while disabled the PSM stays where it is, and enabling it again
  /// re-aligns without a jump. It starts enabled; /console/teleop/enable (std_msgs/Bool) switches
  /// it, and /console/teleop/enabled and /MTMR_PSM1/following report each change (events, not
  /// latched).
  /// The operator switching it (the console's own button): reported on /enabled, once the node
  /// listens there (up to 10 s).
  void SetTeleopEnabled(bool enabled);
  bool TeleopEnabled();
  /// What keepout_node asked on /console/teleop/enable, in order.
  std::vector<bool> TeleopRequests();
  /// How often the PSM's jaws closed (the MTM's gripper closing while the teleoperation follows).
  int JawClosings(int arm = 0);
  /// When each PSM pose that differed from the one before was published (wall time).
  std::vector<double> ToolChanges();
  /// The largest distance of a published PSM position from `from`, since wall time `since_t`.
  double ToolExcursion(const Eigen::Vector3d& from, double since_t);
  /// The wall time of the last PSM pose published.
  double LastPoseSent() const { return last_pose_sent_.load(); }
  static double Now() { return ros::WallTime::now().toSec(); }

  /// The plane's camera_info (kWidth x kHeight, fx = fy = kF, principal point at the centre) and
  /// its organised cloud at depth plane_z (float x y z and a pad per point).
  static sensor_msgs::CameraInfo PlaneCameraInfo();
  static sensor_msgs::PointCloud2 PlaneCloud(double plane_z);
  /// The plane z_W = plane_z as a camera at X_WC sees it.
  static sensor_msgs::PointCloud2 PlaneCloud(double plane_z, const Eigen::Isometry3d& X_WC);

  static constexpr int kWidth = 160, kHeight = 120;
  static constexpr double kF = 150;

 private:
  void PoseThread();
  void CloudThread();

  Options options_;
  ros::NodeHandle nh_;
  ros::Publisher ecm_pub_;
  Eigen::Isometry3d ecm_ = Eigen::Isometry3d::Identity();  // X_WC: the camera in the patient
  ros::Publisher clutch_pub_, coag_pub_, camera_pub_;
  ros::Publisher cloud_pub_, info_pub_, left_pub_, right_pub_, right_info_pub_;
  ros::Publisher teleop_enabled_pub_, operator_present_pub_;
  ros::Subscriber state_sub_, gravity_sub_, teleop_enable_sub_;
  void OnWrench(const WrenchRecord& record, bool through_teleop = false, int arm = 0);
  void PublishGripper(double rad, int arm);    // with gripper_publish_ held
  void SwitchTeleop(bool enabled);             // with mutex_ held
  Eigen::Vector3d PsmPosition(int arm) const;  // with mutex_ held
  void PublishFollowing(bool following);       // every pair's /MTMx_PSMy/following
  int pairs() const { return options_.second_pair ? 2 : 1; }
  std::unique_ptr<ros::AsyncSpinner> spinner_;

  mutable std::mutex mutex_;
  // One teleoperated pair's state (mutex_), and its topics.
  struct Pair {
    Eigen::Vector3d mtm{-0.2, 0.065, 0};  // HRSV: the right hand, right of the eyepieces' centre
    Eigen::Vector3d psm_offset{0, 0, 0.09};
    Eigen::Vector3d psm_held{0, 0, 0};  // where the PSM stays while the teleoperation is off
    std::vector<WrenchRecord> wrenches;
    Eigen::Vector3d applied{0, 0, 0};
    bool applied_through_teleop = false;
    std::string mtm_state = "ENABLED";
    bool mtm_homed = true;
    std::size_t refused = 0;
    double gripper = 0.6;
    int jaw_closings = 0;
    std::atomic<bool> poses_on{true};
    ros::Publisher mtm_pub, psm_pub, gripper_pub, operating_state_pub, following_pub;
    ros::Subscriber wrench_sub, teleop_wrench_sub;
  };
  Pair pairs_[2];
  bool gravity_compensation_ = false;
  bool teleop_enabled_ = true;
  std::vector<bool> teleop_requests_;
  Eigen::Vector2d tissue_offset_{0, 0};  // SlideTissue's, in W
  /// Held from reading gripper_ to publishing it, so that the stream never goes back in time.
  std::mutex gripper_publish_;
  std::vector<std::string> states_;
  std::vector<double> tool_changes_;
  std::vector<std::pair<double, Eigen::Vector3d>> tool_path_;  // at each change

  std::atomic<bool> running_{true}, bad_clouds_{false};
  std::atomic<double> last_pose_sent_{0};
  std::thread pose_thread_, cloud_thread_;
};

/// How long after the last non-zero wrench the first zero came, in `wrenches` (in receipt
/// order): by the fake's receipt times, and by the two messages' header stamps (when each was
/// published: on one machine's clock, so free of the fake's own delays). NaN without a zero.
struct ZeroDelay {
  double received_s = NAN, stamped_s = NAN;
};
ZeroDelay ZeroAfterLastGood(const std::vector<WrenchRecord>& wrenches);

/// One row of `keepout replay`'s CSV: a haptic tick.
struct ReplayRow {
  double t = 0;  ///< bag time, s
  std::string state;
  Eigen::Vector3d f{0, 0, 0};  ///< the wrench in the MTM's base frame, N
  double d = 0;                ///< signed distance (inf with no surface), m
  double scale = 0;
  bool fault = false;
};
/// Reads a replay CSV. @throws std::runtime_error if its header is not the replay's.
std::vector<ReplayRow> ReadReplayCsv(const std::filesystem::path& path);

/// Paths of the binaries under test (compile definitions).
std::string NodeBinary();
std::string GuardBinary();
std::string KeepoutBinary();
std::string ConfigDir();
std::string RosPackageDir();

}  // namespace keepout::ros_node::testing
