#pragma once

#include <semaphore.h>

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "ros/node_config.h"
#include "ros/node_core.h"
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>

#include "keepout/console/input_watch.h"
#include "keepout/haptics/haptic_loop.h"
#include "keepout/sim/console_task.h"

namespace keepout::ros_node {

/// keepout_node's ROS side: subscriptions, publishers and threads around NodeCore.
///
/// - The MTM and PSM poses, the gripper and the pedals arrive on their own callback queue and
///   thread, so that a cloud being converted never delays the tool's pose. With both arms
///   (NodeConfig::more_arms) each pair's poses, gripper and gates are subscribed, each pair's
///   force is computed in the one loop and published on its own wrench topic.
/// - Clouds, camera_info, images (the overlay) and the RViz marker timer run on the global queue.
/// - The haptic loop (keepout/haptics) ticks at the configured rate; each tick wakes the wrench
///   publisher thread through a semaphore (no lock, no allocation on the loop), which sends the
///   wrench only while a force may be due and the arm can take it (LiveConsole::CommandMaster):
///   an idle node leaves the MTM alone.
/// - A lasso's area is built on a worker thread.
class LiveNode final : public NodeOutputs, private ForceSink {
 public:
  explicit LiveNode(const NodeConfig& config);
  ~LiveNode() override;

  void Start();
  /// Zero force: stops the loop, publishes a zero wrench last, and lets it reach the wire.
  void Shutdown();

  // NodeOutputs
  void SetTool(const ToolSample& tool) noexcept override { loop_.SetTool(tool); }
  void SetVolume(std::shared_ptr<const SafetyVolume> volume) override;
  void SetCamera(const CameraSample& camera) noexcept override { loop_.SetCamera(camera); }
  void StateChanged(ConsoleState state, const std::string& reason,
                    const std::shared_ptr<const SafetyArea>& area) override;
  void Build(AreaJob job) override;
  void Warn(const std::string& what) override;
  /// Publishes the teleoperation's enable (std_msgs/Bool on topics.teleop_enable).
  void SetTeleop(bool enable) override;

 private:
  // ForceSink: each tick wakes the publisher (sem_post is async-signal-safe and lock-free).
  void OnForce(const ForceSample& sample) noexcept override;
  void PublisherThread();
  void BuilderThread();
  void PublishWrench(const Eigen::Vector3d& f_M, std::size_t arm);
  void PublishMarker();
  /// Names the input streams silent for kSilentAfterS on /keepout/state and in the log (a wrong
  /// topic, a PoseStamped/TransformStamped mix-up, a ROS_IP the publisher cannot reach).
  void CheckSilence();
  enum Stream : std::size_t {
    kMtmPose,
    kPsmPose,
    kGripper,
    kCameraInfo,
    kCloud,
    kLeftImage,
    kRightImage,
    kRightCameraInfo,
    kEcmPose,   // watched only when the area follows the camera
    kMtmPose2,  // the second pair's (NodeConfig::more_arms), watched only when there is one
    kPsmPose2,
    kGripper2,
    kStreams
  };
  static constexpr double kSilentAfterS = 2.0;
  void OnImage(const sensor_msgs::Image& msg, bool left);
  /// Draws the overlay on one eye's image (BGR) and publishes it with `header`.
  void PublishOverlay(const cv::Mat& bgr, const std_msgs::Header& header, bool left);
  /// The task mode's 30 Hz frame (config_.task): the virtual endoscope's cloud to the console,
  /// both eyes' overlays, the trial's status, and its row once it finishes.
  void TaskFrame();
  void WriteTaskRow(const TrialResult& result);
  void SetFrameId(const std::string& frame_id);
  /// The MTM and PSM pose subscriptions of every pair, on the fast queue (PoseStamped or
  /// TransformStamped).
  template <typename Pose>
  void SubscribePoses();
  /// The stream index of pair `arm`'s MTM pose, PSM pose, gripper.
  static std::size_t ArmStream(Stream first_arms_stream, std::size_t arm);

  NodeConfig config_;
  ros::NodeHandle nh_;
  ros::CallbackQueue fast_queue_;
  std::unique_ptr<ros::AsyncSpinner> fast_spinner_, slow_spinner_;
  // One per master-tool pair (the orientation and gravity ones may be empty publishers).
  std::vector<ros::Publisher> wrench_pubs_, orientation_pubs_, gravity_pubs_;
  ros::Publisher state_pub_, distance_pub_, marker_pub_;
  ros::Publisher overlay_left_pub_, overlay_right_pub_, teleop_pub_;
  std::vector<ros::Subscriber> subscribers_;
  ros::WallTimer marker_timer_, silence_timer_;
  // The pedals speak only when pressed, so silence says nothing; a pedal topic that nobody
  // publishes after kSilentAfterS (a misspelt name, or dVRK 2.4 without -K) is named instead.
  std::vector<std::pair<std::string, ros::Subscriber>> pedals_;
  double started_s_ = 0;
  std::unique_ptr<InputWatch> watch_;

  HapticLoop loop_;
  std::unique_ptr<NodeCore> core_;

  // The task mode (config_.task.nephrectomy): the virtual scene and tool, and the trial.
  std::unique_ptr<ConsoleTask> task_;
  ros::Publisher task_tool_pub_, task_status_pub_;
  ros::WallTimer task_timer_;
  std::mutex task_frame_mutex_;     // one TaskFrame at a time (held by it: the task timer)
  bool task_cameras_sent_ = false;  // (task timer)
  std::string task_status_;         // (task timer) the last published
  double task_status_s_ = -1e9;     // (task timer) when
  std::string task_done_;           // (task timer) where the row went, once written

  sem_t tick_;  // posted by the loop (sem_post: lock-free, async-signal-safe)
  std::atomic<bool> publishing_{false}, publisher_realtime_{false};
  std::thread publisher_;

  // /keepout/state: the console's state and reason, then how many bad messages were dropped
  // since the start and the last reason (a researcher sees a broken stream there, not only in a
  // throttled log line).
  std::string StateText() const;  // with state_mutex_ held
  std::mutex state_mutex_;
  std::string state_text_ = "idle: starting";
  std::size_t dropped_ = 0;
  std::string last_drop_;
  double last_drop_published_ = -1e9;  // wall time
  std::string silent_text_;            // InputWatch::Describe, "" while all talk

  std::mutex build_mutex_;
  std::condition_variable build_cv_;
  std::optional<AreaJob> build_job_;
  bool building_ = true;
  std::thread builder_;

  std::mutex frame_mutex_;  // the camera frame's id, for the marker
  std::string frame_id_ = "camera";
  int markers_shown_ = 0;  // areas whose markers are up
};

}  // namespace keepout::ros_node
