#pragma once

// The console as a live front end drives it: inputs arriving on several threads, in plain types
// (no middleware), with the cameras, the stereo pairing and the frames that turn a robot's poses
// into the camera frame. keepout_node and `keepout replay` (ros/) convert ROS messages and call
// this; a ROS 2 node, a desktop window or a test harness does the same (docs/ros2.md).

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "keepout/camera/camera_model.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/console/console_session.h"
#include "keepout/console/pedal.h"
#include "keepout/constraint/placed_volume.h"
#include "keepout/haptics/latest_value_slot.h"
#include "keepout/haptics/samples.h"
#include "keepout/haptics/wrench_gate.h"
#include "keepout/stereo/stereo_depth.h"
#include "keepout/tracking/area_tracker.h"
#include "keepout/tracking/rigid_motion.h"

namespace keepout {

/// How the robot's poses reach the camera frame C.
struct ConsoleFrames {
  /// p_C = X_CP p_P: the tool arm's base frame P to the camera's optical frame. When the area
  /// follows the camera (ConsoleConfig::track_camera), P is the camera arm's tip E (a dVRK with
  /// its SUJ reports the PSM in the ECM's tip frame, which moves with the ECM), so the camera's
  /// pose in the ECM's base W is X_WC = X_WE X_CP⁻¹.
  Eigen::Isometry3d X_CP = Eigen::Isometry3d::Identity();
  /// v_M = R_MC v_C: camera frame to the master's base frame (the force's direction on it).
  Eigen::Matrix3d R_MC = Eigen::Matrix3d::Identity();
  /// Tool motion per master motion (the teleoperation's scale): the passivity port is the
  /// master's displacement in tool units.
  double motion_scale = 0.2;
  double master_max_age_s = 0.025;  ///< an older master pose is not used for passivity
};

/// What the warnings call each input (the node gives its topic names).
struct ConsoleSources {
  std::string tool = "tool pose", cloud = "cloud", camera = "camera", right_camera = "right camera",
              left_image = "left image", right_image = "right image",
              master_state = "master operating state", following = "teleoperation following",
              camera_pose = "camera pose";
};

/// A further master-tool pair (issue 20: the dVRK's second MTM with its PSM), beside the first
/// (LiveConsoleConfig::frames and sources). It shares the areas, the pedals, the cameras and the
/// teleoperation's pause with the first, and has its own tool, master, frames, gates and force.
struct ConsoleArm {
  /// p_C = X_CP p_P for this pair's PSM (its own registration), as ConsoleFrames::X_CP.
  Eigen::Isometry3d X_CP = Eigen::Isometry3d::Identity();
  /// v_M = R_MC v_C for this pair's MTM, as ConsoleFrames::R_MC.
  Eigen::Matrix3d R_MC = Eigen::Matrix3d::Identity();
  /// What the warnings and the state call this pair ("MTML + PSM2") and its inputs.
  std::string label = "pair 2";
  std::string tool = "second tool pose", master_state = "second master operating state",
              following = "second teleoperation following";
};

struct LiveConsoleConfig {
  ConsoleConfig console;
  ConsoleFrames frames;
  /// The pairs after the first (at most LiveConsole::kMaxArms − 1). Empty: one pair.
  std::vector<ConsoleArm> more_arms;
  std::string first_label = "pair 1";  ///< the first pair's name while there are several
  /// false: organised clouds arrive (OnCloud). true: rectified left and right images with their
  /// cameras (OnImage, OnCamera, OnRightCamera), matched by keepout's stereo pipeline only when
  /// a lasso closes.
  bool stereo_input = false;
  SgbmParams stereo;
  double pose_max_age_s = 0.025;  ///< the haptic watchdog's, to word a stale pose stream
  /// Pause the teleoperation while the master is the pointer (ConsoleOutputs::SetTeleop), so
  /// that drawing neither moves the tool nor closes its jaws; resumed afterwards only if it was
  /// enabled before.
  bool teleop_pause = true;
  /// Follow the tissue (issue 20): each area's texture is tracked (AreaTracker) in the left image
  /// of every new frame, and the area is rebuilt from that frame's cloud inside the tracked lasso
  /// and handed to the loop (ConsoleOutputs::Build with an AreaJob::refresh; the loop blends to
  /// it). The images come with the stereo pairs, or with the clouds (OnImage, left, latest with
  /// latest).
  bool follow_tissue = false;
  /// A followed area not found (TrackStatus) keeps its last volume for at most this long, and
  /// the state says so; then it is cleared and its force fades out over fade_out_s.
  double follow_hold_s = 0.5;
  double fade_out_s = 0.2;  ///< the haptic loop's ramp (HapticConfig::ramp_s)
  /// With clouds in (not stereo): each new frame first moves every followed area by the
  /// tissue's rigid motion in 3D, fitted to its tracked features lifted onto the drawn frame's
  /// cloud and this frame's (FitRigidMotion), and hands that to the loop at once (a PlacedVolume:
  /// no rebuild). The rebuild from the frame's cloud follows when the builder is free, and is
  /// itself placed by the motion since its frame. So the loop's volume keeps up with the frame
  /// rate however long a rebuild takes, and the rebuilds bring the non-rigid part (a bulge).
  bool follow_rigid = true;
  RigidFitConfig rigid;
  TrackerConfig tracker;
  ConsoleSources sources;
  /// @throws InputError naming the bad setting (follow_hold_s, tracker.window_px, ...).
  void Validate() const;
};

/// The pose fault in words for the console's reason line, e.g. "/PSM1/measured_cp: stale (no pose
/// for more than 25 ms)". Empty for PoseFault::kOk.
std::string DescribePoseFault(PoseFault fault, std::string_view source, double max_age_s);

/// Where a LiveConsole's decisions go: the live node (haptic loop, publishers, a build thread),
/// the offline replay (a controller stepped in bag time, builds inline), a window.
class ConsoleOutputs {
 public:
  virtual ~ConsoleOutputs() = default;
  /// The tool's latest sample, from the tool pose's thread: must be quick and lock-free.
  virtual void SetTool(const ToolSample& tool) noexcept = 0;
  /// The volume the haptic loop must hold from now on (null: zero force).
  virtual void SetVolume(std::shared_ptr<const SafetyVolume> volume) = 0;
  /// The camera's latest pose in the patient frame, from the camera pose's thread, when the
  /// area follows the camera (HapticLoop::SetCamera): must be quick and lock-free.
  virtual void SetCamera(const CameraSample& /*camera*/) noexcept {}
  /// state, reason or area changed (called with the console's lock held: do not call back).
  virtual void StateChanged(ConsoleState state, const std::string& reason,
                            const std::shared_ptr<const SafetyArea>& area) = 0;
  /// A lasso closed: build its area (then call LiveConsole::RunJob), here or on another thread.
  virtual void Build(AreaJob job) = 0;
  /// A bad input that was dropped, and why (rate-limit it).
  virtual void Warn(const std::string& what) = 0;
  /// Enable or disable the teleoperation (LiveConsoleConfig::teleop_pause): false when pointer
  /// mode starts with the teleoperation enabled, true when it ends. Called with the console's
  /// lock held. A front end without a teleoperation ignores it.
  virtual void SetTeleop(bool /*enable*/) {}
};

/// ConsoleSession for a live front end. Inputs carry their arrival time on the haptic loop's
/// clock.
///
/// Threads: OnToolPose and OnMasterPose may run on a fast thread concurrently with the others;
/// the tool path never takes the session's lock. OnForce runs on one thread (the publisher).
///
/// Several master-tool pairs (LiveConsoleConfig::more_arms; `arm` 0 is the first): each pair's
/// tool goes to the loop with its own index (ToolSample::arm), its master's port and frames; its
/// force is gated on its own master's state and teleoperation. A pair whose tool stream faults
/// has zero force alone; the state says which pair. Either master can draw: the pointer belongs
/// to one master at a time: each pointer mode starts with the first pair's. In pointer mode, with
/// no stroke open, a squeeze of the other master's gripper (closed, then opened) hands the pointer
/// to it, from where it is: the next close of that gripper draws.
class LiveConsole {
 public:
  static constexpr std::size_t kMaxArms = 2;  ///< the dVRK's two master-tool pairs

  /// @throws InputError for a bad configuration.
  LiveConsole(const LiveConsoleConfig& config, ConsoleOutputs* outputs);

  /// How many master-tool pairs there are (1 + more_arms).
  std::size_t arms() const { return arms_.size(); }
  /// Pair `arm`'s master position in its base frame (an arm there is not is ignored).
  void OnMasterPose(double t, const Eigen::Vector3d& p_M, std::size_t arm = 0);
  /// Pair `arm`'s gripper opening angle; a non-finite one is dropped with a warning.
  void OnGripper(double t, double angle_rad, std::size_t arm = 0);
  /// Which pair's master is the pointer now.
  std::size_t PointerArm() const;
  void OnPedal(double t, Pedal pedal, PedalEvent event);
  /// The tool tip in its arm's base frame: to the camera frame, with the master's port, to
  /// ConsoleOutputs::SetTool.
  /// @param q_PT the tool tip's orientation in P, if known: the jaw axis is its −z (from the tip
  ///        towards the wrist). A zero or non-unit quaternion (a publisher that leaves it unset)
  ///        gives no axis: the jaws then point at the camera centre.
  void OnToolPose(double t, const Eigen::Vector3d& p_P, const Eigen::Quaterniond* q_PT = nullptr,
                  std::size_t arm = 0) noexcept;
  /// The left camera: the one an organised cloud's pixels index (the rectified camera).
  void OnCamera(const CameraModel& camera);
  /// The right rectified camera; its projection's P[3] = −fx b carries the baseline.
  void OnRightCamera(const CameraModel& camera);
  /// A cloud in the camera frame (ignored with stereo input).
  void OnCloud(double t, PointCloud cloud);
  /// A rectified BGR image of the stereo pair, with its capture stamp: a left and a right image
  /// with the same stamp make the latest cloud, matched only when a lasso closes (ignored
  /// without stereo input).
  void OnImage(double t, const cv::Mat& image, double stamp_s, bool left);
  /// A warning for an input the front end could not convert (named by `source`).
  void Drop(const std::string& source, const std::string& why);

  /// Builds the job's area and arms it (or says why not); for a refresh, rebuilds the followed
  /// areas and hands them over. Any thread but the haptic loop's.
  void RunJob(const AreaJob& job);

  /// The haptic loop's latest output at time t for pair sample.arm: tells the session when the
  /// loop's verdict on that tool's pose stream changes, and returns the force in that master's
  /// base frame (N).
  Eigen::Vector3d OnForce(double t, const ForceSample& sample);

  /// The master arm's operating state (CRTK: "ENABLED", "DISABLED", "PAUSED", "FAULT") and
  /// whether it is homed: a force is sent to it only while it is ENABLED and homed. Until the
  /// first report it is taken as ready (the dVRK publishes it only when it changes).
  void OnMasterState(double t, std::string_view state, bool homed, std::size_t arm = 0);
  /// The camera arm's (ECM's) tip in its fixed base W. When the area follows the camera
  /// (ConsoleConfig::track_camera) it goes to the haptic loop (ConsoleOutputs::SetCamera)
  /// without taking the console's lock, and the session reads it at its next input; otherwise a
  /// camera that moves clears the area (ConsoleSession::OnCameraPose). A non-finite or non-unit
  /// orientation is ignored.
  void OnCameraPose(double t, const Eigen::Vector3d& p_WE, const Eigen::Quaterniond& q_WE);
  /// Whether the teleoperation is following (when the force goes through it): the force is sent
  /// only while it is. Until the first report it is taken as following.
  void OnTeleopFollowing(double t, bool following, std::size_t arm = 0);
  /// Whether the teleoperation is enabled (the dVRK's /console/teleop/enabled): pointer mode
  /// pauses it only if it last said true (LiveConsoleConfig::teleop_pause).
  void OnTeleopEnabled(double t, bool enabled);
  /// True while pointer mode holds the teleoperation paused.
  bool TeleopPaused() const;
  /// Pair `arm`'s master can take a force now (OnMasterState, OnTeleopFollowing). Lock-free.
  bool MasterReady(std::size_t arm = 0) const noexcept {
    return arm < arms_.size() && arms_[arm]->master_enabled.load(std::memory_order_relaxed) &&
           arms_[arm]->following.load(std::memory_order_relaxed);
  }

  /// What to send the master for one of the loop's outputs.
  struct MasterWrench {
    WrenchGate::Send send = WrenchGate::Send::kNothing;
    Eigen::Vector3d f_M{0, 0, 0};  ///< newtons, master base frame (zero for kZero, kNothing)
  };
  /// OnForce, then pair sample.arm's WrenchGate with its MasterReady(): the wrench goes out only
  /// while a force may be due and the master can take it, and each stretch ends with one zero.
  /// OnForce's thread.
  MasterWrench CommandMaster(double t, const ForceSample& sample);

  /// The force's direction on pair `arm`'s master: f_M = R_MC f_C.
  Eigen::Vector3d ToMaster(const Eigen::Vector3d& f_C, std::size_t arm = 0) const {
    return arms_[arm < arms_.size() ? arm : 0]->R_MC * f_C;
  }
  /// Pair `arm`'s last tool position in the camera frame (NaN before the first pose).
  Eigen::Vector3d ToolPosition(std::size_t arm = 0) const;
  std::optional<CameraModel> RightCamera() const;

  struct Snapshot {
    ConsoleState state = ConsoleState::kIdle;
    std::string reason;
    /// An area as the current camera sees it.
    struct ShownArea {
      std::shared_ptr<const SafetyArea> area;
      /// The area's camera A as the current camera sees it (X_CA = X_WC⁻¹ X_WA): it brings the
      /// area's points_C and lasso_C into the current camera's frame. Identity for an area
      /// that does not follow the camera.
      Eigen::Isometry3d X_CA = Eigen::Isometry3d::Identity();
    };
    /// Every area, oldest first (also while drawing: ConsoleSession::areas()).
    std::vector<ShownArea> areas;
    std::shared_ptr<const CloudFrame> cloud;
    bool pointing = false;
    std::size_t pointer_arm = 0;  ///< whose master is the pointer (several pairs)
    Eigen::Vector2d pointer_px{0, 0};
    std::vector<Eigen::Vector2d> stroke_px;
    /// For the overlay (ArOverlay::warning): the followed areas lost now, and for how long their
    /// volume holds ("" while all are found).
    std::string warning;
  };
  Snapshot Read() const;
  const LiveConsoleConfig& config() const { return config_; }

  /// How long a new frame takes to become the loop's volume while the tissue is followed: from
  /// the frame's arrival (OnCloud, or the pair's second image) to the hand-over of its last
  /// rebuilt area (ConsoleOutputs::SetVolume), over the last kLatencyWindow refreshes. It
  /// includes the tracking, the wait for the builder and the rebuild.
  struct Latency {
    std::size_t count = 0;  ///< hand-overs so far (all of them, not only the window's)
    double p50_s = 0, p95_s = 0, max_s = 0;  ///< over the window; 0 before the first
  };
  struct FollowLatency {
    Latency moved;    ///< the rigid motion's hand-over (LiveConsoleConfig::follow_rigid)
    Latency rebuilt;  ///< the rebuild's
    /// Frame arrival to its first hand-over, whichever came first: what the loop waits for.
    Latency live;
  };
  static constexpr std::size_t kLatencyWindow = 512;
  FollowLatency FollowLatencyStats() const;

 private:
  struct MasterPose {
    double t = 0;
    Vec3 p_M;
  };
  void AfterSessionCall(std::optional<AreaJob> job = std::nullopt);
  /// A new frame with its grey image: finds each followed area in it, asks for their refresh,
  /// and holds, then clears, those that are lost (follow_tissue). Not with mutex_ held.
  void Follow(const std::shared_ptr<const CloudFrame>& frame);
  /// Follow's work, with follow_mutex_ held throughout: the refreshes to ask for.
  std::vector<AreaRefresh> FindFollowed(const CloudFrame& frame);
  /// Starts following a new area drawn on `job`'s frame (follow_tissue). Not with mutex_ held.
  void StartFollowing(const AreaJob& job, const std::shared_ptr<const SafetyArea>& area);
  /// Rebuilds the followed areas of a refresh job and hands them to the session.
  void RefreshAreas(const AreaJob& job);
  /// Stereo input: pairs the image with the latest of the other eye; the frame made, or null
  /// (with mutex_ held).
  std::shared_ptr<const CloudFrame> PairImages(double t, const cv::Mat& image, double stamp_s,
                                               bool left,
                                               std::chrono::steady_clock::time_point arrived);
  /// Hands the session the camera's latest pose from camera_ (with mutex_ held).
  void SyncCamera();

  LiveConsoleConfig config_;
  ConsoleOutputs* outputs_;
  mutable std::mutex mutex_;  // the session, the cameras; never taken on the tool path
  ConsoleSession session_;
  std::optional<CameraModel> camera_, right_camera_;
  struct StereoImage {
    cv::Mat image;
    double stamp = -1;
  };
  StereoImage left_, right_;                   // stereo input: the latest of each
  std::shared_ptr<const StereoDepth> stereo_;  // for the current cameras
  std::uint64_t published_revision_ = 0;
  std::shared_ptr<const SafetyVolume> published_volume_;
  // An area lost for good fades out: the loop gets an EmptyVolume for fade_out_s, then null.
  bool fade_next_ = false;    // (mutex_) the next loss of the volume fades
  double fade_until_s_ = -1;  // (mutex_) while the EmptyVolume is out
  double now_s_ = 0;          // (mutex_) the latest frame's arrival

  // Tissue following. follow_mutex_ is taken by the frame's thread and the builder's, never on
  // the tool's path, and before mutex_ when both are held.
  struct Followed {
    std::uint64_t key = 0;
    std::shared_ptr<const SafetyArea> area;  // the area as last built
    std::unique_ptr<AreaTracker> tracker;
    double seen_s = 0;    // when it was last found
    bool lost = false;    // said so
    double built_s = 0;   // the frame it was last built from
    std::string refusal;  // why its last rebuild failed ("" after one that did not)
    // The rigid path (follow_rigid): the frame drawn on (with its cloud), the area as last
    // built, and the tissue's motion from the drawn frame to the built one and to the latest.
    std::shared_ptr<const CloudFrame> first;
    std::shared_ptr<const SafetyArea> built;
    std::optional<Eigen::Isometry3d> X_built, X_now;
    std::optional<Eigen::Isometry3d> X_WC_now;  // that frame's camera pose (track_camera)
    double moved_s = -1;      // the frame X_now was fitted in
    LinearVelocity velocity;  // the tissue's, from the last two fits (ṗ_d); zero without them
  };
  // The followed area `built` as it is now: its volume placed by X_now X_built⁻¹, its points
  // moved with it, its lasso the tracked one; `built` itself without both motions.
  static std::shared_ptr<const SafetyArea> Moved(const Followed& f, const Lasso& lasso);
  /// Fits the tissue's rigid motion from the drawn frame to `frame` for a found area and updates
  /// its X_now, moved_s and velocity; the motion, or none (follow_mutex_ held).
  std::optional<Eigen::Isometry3d> MoveRigidly(Followed& f, const CloudFrame& frame);
  struct LatencyRing;
  /// Times a hand-over from `frame`'s arrival into `ring`, and into live_latency_ if it is the
  /// frame's first (follow_mutex_ held).
  void TimeHandOver(const CloudFrame& frame, LatencyRing* ring);
  struct LatencyRing {
    std::vector<double> s;
    std::size_t count = 0;
    void Add(double seconds);
    Latency Stats() const;
  };
  mutable std::mutex follow_mutex_;
  std::vector<Followed> followed_;
  LatencyRing moved_latency_, rebuilt_latency_, live_latency_;  // (follow_mutex_)
  double live_frame_s_ = -1;  // (follow_mutex_) the latest frame whose first hand-over is timed
  std::uint64_t next_follow_key_ = 1;
  cv::Mat latest_grey_;         // (mutex_) cloud input: the latest left image, for the next cloud
  std::string follow_warning_;  // (mutex_) Snapshot::warning

  // One master-tool pair's state.
  struct Arm {
    Eigen::Isometry3d X_CP = Eigen::Isometry3d::Identity();
    Eigen::Matrix3d R_MC = Eigen::Matrix3d::Identity();
    std::string label, tool_source, master_state_source, following_source;
    LatestValueSlot<MasterPose> master;
    LatestValueSlot<ToolSample> tool;
    PoseFault fault = PoseFault::kOk;  // OnForce's thread only
    WrenchGate gate;                   // OnForce's thread only
    std::atomic<bool> master_enabled{true}, following{true};
    std::string master_state = "ENABLED";  // as reported (mutex_)
    bool master_homed = true;              // (mutex_)
    // The pointer (mutex_): the master's last position, the offset that makes the session's
    // one pointer continue from where another master left it, and a squeeze under way.
    std::optional<Eigen::Vector3d> last_p_M;
    Eigen::Vector3d pointer_offset{0, 0, 0};
    bool squeezed = false;
  };
  std::vector<std::unique_ptr<Arm>> arms_;  // fixed at construction
  std::size_t pointer_arm_ = 0;             // (mutex_)
  /// The session's tool fault from every pair's (OnForce's thread, then mutex_).
  std::optional<std::string> ToolFaultWords() const;
  LatestValueSlot<CameraSample> camera_pose_;  // X_WC, when the area follows the camera
  double synced_camera_s_ = 0;                 // the last one the session has (mutex_)

  void MasterChanged();                   // with mutex_ held
  std::optional<bool> teleop_enabled_;    // as last reported (mutex_)
  bool teleop_paused_ = false;            // by pointer mode (mutex_)
};

}  // namespace keepout
