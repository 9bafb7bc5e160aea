#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "ros/node_config.h"
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/Joy.h>
#include <sensor_msgs/PointCloud2.h>

#include "keepout/console/console_session.h"
#include "keepout/haptics/haptic_loop.h"
#include "keepout/haptics/latest_value_slot.h"
#include "keepout/stereo/stereo_depth.h"

namespace keepout::ros_node {

/// Where NodeCore's decisions go: the live node (haptic loop, publishers, a build thread) or the
/// offline replay (a HapticController stepped in bag time, builds inline).
class NodeOutputs {
 public:
  virtual ~NodeOutputs() = default;
  /// The tool's latest sample, from the PSM pose callback: must be quick and lock-free.
  virtual void SetTool(const ToolSample& tool) noexcept = 0;
  /// The volume the haptic loop must hold from now on (null: zero force).
  virtual void SetVolume(std::shared_ptr<const SafetyVolume> volume) = 0;
  /// state, reason or area changed (called with NodeCore's session lock held: do not call back).
  virtual void StateChanged(ConsoleState state, const std::string& reason,
                            const std::shared_ptr<const SafetyArea>& area) = 0;
  /// A lasso closed: build its area (then call NodeCore::RunJob), here or on another thread.
  virtual void Build(AreaJob job) = 0;
  /// A bad message that was dropped, and why (rate-limit it).
  virtual void Warn(const std::string& what) = 0;
};

/// The node's logic, shared by keepout_node and `keepout replay`: messages in (with their arrival
/// time on the haptic loop's clock), console session, frames, tool samples and forces out. It
/// holds no ROS handles, so a recorded bag runs through exactly this code.
///
/// Threads: OnPsmPose and OnMtmPose may run on a fast thread concurrently with the others; the
/// tool path never takes the session's lock. OnForce runs on one thread (the publisher).
class NodeCore {
 public:
  NodeCore(const NodeConfig& config, NodeOutputs* outputs);

  void OnMtmPose(double t, const Eigen::Vector3d& p_M);
  void OnGripper(double t, const sensor_msgs::JointState& msg);
  void OnClutch(double t, const sensor_msgs::Joy& msg);
  void OnCoag(double t, const sensor_msgs::Joy& msg);
  void OnCameraPedal(double t, const sensor_msgs::Joy& msg);
  /// The PSM tip in its base frame: to the camera frame, with the master's port, to SetTool.
  /// @param q_PT the tool tip's orientation in P, if the message has one: the jaw axis is its
  ///        −z (from the tip towards the wrist). A zero or non-unit quaternion (a publisher that
  ///        leaves it unset) gives no axis: the jaws then point at the camera centre.
  void OnPsmPose(double t, const Eigen::Vector3d& p_P,
                 const Eigen::Quaterniond* q_PT = nullptr) noexcept;
  void OnCameraInfo(double t, const sensor_msgs::CameraInfo& msg);
  void OnRightCameraInfo(double t, const sensor_msgs::CameraInfo& msg);
  void OnCloud(double t, const sensor_msgs::PointCloud2& msg);
  /// A rectified image. With stereo input, a left and a right image with the same stamp make the
  /// latest "cloud": the pair, matched by keepout's stereo pipeline only when a lasso closes.
  void OnImage(double t, const sensor_msgs::Image& msg, bool left);
  /// The right camera (rectified; its P carries the baseline), once its camera_info arrived.
  std::optional<CameraModel> RightCamera() const;

  /// Builds the job's area and arms it (or says why not). Any thread but the loop's.
  void RunJob(const AreaJob& job);

  /// The haptic loop's latest output at time t: reports the tool's faults to the session and
  /// returns the force in the MTM's base frame (N).
  Eigen::Vector3d OnForce(double t, const ForceSample& sample);

  /// The force's direction on the master: f_M = R_MC f_C.
  Eigen::Vector3d ToMaster(const Eigen::Vector3d& f_C) const { return config_.R_MC * f_C; }
  /// The last tool position in the camera frame (NaN before the first pose).
  Eigen::Vector3d ToolPosition() const;

  struct Snapshot {
    ConsoleState state = ConsoleState::kIdle;
    std::string reason;
    std::shared_ptr<const SafetyArea> area;
    std::shared_ptr<const CloudFrame> cloud;
    bool pointing = false;
    Eigen::Vector2d pointer_px{0, 0};
    std::vector<Eigen::Vector2d> stroke_px;
  };
  Snapshot Read() const;
  const NodeConfig& config() const { return config_; }

 private:
  struct MasterPose {
    double t = 0;
    double x = 0, y = 0, z = 0;
  };
  void OnPedal(double t, const sensor_msgs::Joy& msg, keepout::Pedal pedal);
  void AfterSessionCall(std::optional<AreaJob> job = std::nullopt);
  /// camera_info to *camera (under the lock), or a warning naming the topic.
  void StoreCamera(const sensor_msgs::CameraInfo& msg, const std::string& topic,
                   std::optional<CameraModel>* camera);

  NodeConfig config_;
  NodeOutputs* outputs_;
  mutable std::mutex mutex_;  // the session, the camera; never taken on the tool path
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

  LatestValueSlot<MasterPose> master_;
  LatestValueSlot<ToolSample> tool_;
  std::atomic<double> last_psm_t_{0};
  std::atomic<bool> psm_finite_{true};
  enum class ToolFault { kNone, kNoPose, kNonFinite, kStale, kRearming };
  ToolFault last_fault_ = ToolFault::kNone;  // OnForce's thread only
};

}  // namespace keepout::ros_node
