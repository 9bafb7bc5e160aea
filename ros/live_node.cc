#include "ros/live_node.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "ros/ros_convert.h"
#include <geometry_msgs/Wrench.h>
#include <geometry_msgs/WrenchStamped.h>
#include <opencv2/imgproc.hpp>
#include <ros/network.h>
#include <ros/xmlrpc_manager.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Float64.h>
#include <std_msgs/String.h>
#include <visualization_msgs/Marker.h>

#include "keepout/common/error.h"
#include "keepout/constraint/union_volume.h"
#include "keepout/render/ar_overlay.h"
#include "keepout/sim/virtual_endoscope.h"
#include "keepout/study/trial_table.h"

namespace keepout::ros_node {
namespace {

// A subscription on `queue`, with TCP_NODELAY (a pose must not wait for Nagle's algorithm).
template <typename Msg, typename Callback>
ros::Subscriber SubscribeOn(ros::NodeHandle& nh, const std::string& topic,
                            ros::CallbackQueue* queue, Callback callback) {
  ros::SubscribeOptions ops = ros::SubscribeOptions::create<Msg>(
      topic, 10, boost::function<void(const boost::shared_ptr<const Msg>&)>(callback),
      ros::VoidPtr(), queue);
  ops.transport_hints = ros::TransportHints().tcpNoDelay();
  return nh.subscribe(ops);
}

// The task mode's virtual partial nephrectomy: the built-in scene or the configured meshes, seen
// by the built-in endoscope, and the trial on it.
std::unique_ptr<ConsoleTask> MakeConsoleTask(const NodeConfig& config) {
  const TaskSettings& s = config.task;
  std::shared_ptr<const NephrectomyTask> scene;
  if (s.kidney.empty()) {
    scene = std::make_shared<const NephrectomyTask>(MakeNephrectomyScene());
  } else {
    SceneMeshes files;
    files.kidney = s.kidney;
    files.tumour = s.tumour;
    files.arteries = s.arteries;
    files.scale = s.scale;
    scene = std::make_shared<const NephrectomyTask>(LoadNephrectomyScene(files));
  }
  ConsoleTaskConfig task;
  task.modality = s.modality;
  task.trial.time_limit_s = s.time_limit_s;
  task.trial.jaw_length_m = config.haptics.tool.jaw_length_m;
  task.trial.tool_radius_m = config.haptics.tool.radius_m;
  task.motion_scale = config.motion_scale;
  task.R_CM = config.R_MC.transpose();
  return std::make_unique<ConsoleTask>(std::move(scene), task);
}

}  // namespace

LiveNode::LiveNode(const NodeConfig& config)
    : config_(config), loop_(config.haptics, config.realtime, this, config.arms()) {
  sem_init(&tick_, 0, 0);
  const Topics& t = config_.topics;
  for (std::size_t arm = 0; arm < config_.arms(); ++arm) {
    const ArmPair pair = config_.PairAt(arm);
    // The guard's input, the MTM's, or the preview.
    const std::string wrench = config_.ArmWrenchTopic(arm);
    if (config_.node_wrench_stamped())
      wrench_pubs_.push_back(nh_.advertise<geometry_msgs::WrenchStamped>(wrench, 10));
    else
      wrench_pubs_.push_back(nh_.advertise<geometry_msgs::Wrench>(wrench, 10));
    // A dry run sends the MTMs nothing at all.
    orientation_pubs_.emplace_back();
    gravity_pubs_.emplace_back();
    if (!config_.dry_run && !pair.wrench_orientation_absolute.empty() &&
        pair.wrench_orientation_absolute != "none")
      orientation_pubs_.back() =
          nh_.advertise<std_msgs::Bool>(pair.wrench_orientation_absolute, 1, true);
    if (!config_.dry_run && pair.gravity_compensation != "none")
      gravity_pubs_.back() = nh_.advertise<std_msgs::Bool>(pair.gravity_compensation, 1, true);
  }
  if (config_.teleop_pause && t.teleop_enable != "none")
    teleop_pub_ = nh_.advertise<std_msgs::Bool>(t.teleop_enable, 2);
  state_pub_ = nh_.advertise<std_msgs::String>(t.state, 10, true);
  distance_pub_ = nh_.advertise<std_msgs::Float64>(t.distance, 10);
  // Two markers per area (its points, its outline), republished at marker_rate_hz; latched, a
  // late subscriber gets the last at once and the rest at the next round.
  marker_pub_ =
      nh_.advertise<visualization_msgs::Marker>(t.volume, 4 * UnionVolume::kMaxParts, true);
  const bool task = config_.task.nephrectomy;
  if (task) {
    task_ = MakeConsoleTask(config_);
    task_tool_pub_ = nh_.advertise<geometry_msgs::PoseStamped>(config_.task.tool_topic, 10);
    task_status_pub_ = nh_.advertise<std_msgs::String>("/keepout/task/status", 2, true);
  }
  if (task || !t.left_image.empty())
    overlay_left_pub_ = nh_.advertise<sensor_msgs::Image>(t.overlay_left, 2);
  if (task || !t.right_image.empty())
    overlay_right_pub_ = nh_.advertise<sensor_msgs::Image>(t.overlay_right, 2);
  core_ = std::make_unique<NodeCore>(config_, this);
}

LiveNode::~LiveNode() {
  Shutdown();
  sem_destroy(&tick_);
}

std::size_t LiveNode::ArmStream(Stream first_arms_stream, std::size_t arm) {
  if (arm == 0) return first_arms_stream;
  switch (first_arms_stream) {
    case kMtmPose:
      return kMtmPose2;
    case kPsmPose:
      return kPsmPose2;
    default:
      return kGripper2;
  }
}

template <typename Pose>
void LiveNode::SubscribePoses() {
  NodeCore* core = core_.get();
  InputWatch* watch = watch_.get();
  if (task_) {
    // The task mode: the master teleoperates the virtual tool, whose pose goes to the console as
    // the PSM's would (in the camera frame; its jaws towards the camera centre) and out on
    // trial.tool_topic, stamped with the master pose it follows.
    ConsoleTask* task = task_.get();
    ros::Publisher* tool_pub = &task_tool_pub_;
    subscribers_.push_back(
        SubscribeOn<Pose>(nh_, config_.topics.mtm_pose, &fast_queue_,
                          [core, watch, task, tool_pub](const boost::shared_ptr<const Pose>& m) {
                            const double t = HapticLoop::Now();
                            watch->Heard(kMtmPose, t);
                            const Eigen::Vector3d p_M = Position(*m);
                            core->OnMtmPose(t, p_M);
                            const Eigen::Vector3d tool = task->OnMasterPose(t, p_M);
                            core->OnPsmPose(t, tool);
                            geometry_msgs::PoseStamped pose;
                            pose.header.stamp = m->header.stamp;
                            pose.header.frame_id = "camera";
                            pose.pose.position.x = tool.x();
                            pose.pose.position.y = tool.y();
                            pose.pose.position.z = tool.z();
                            pose.pose.orientation.w = 1;
                            tool_pub->publish(pose);
                          }));
    return;
  }
  for (std::size_t arm = 0; arm < config_.arms(); ++arm) {
    const ArmPair pair = config_.PairAt(arm);
    const std::size_t mtm_stream = ArmStream(kMtmPose, arm), psm_stream = ArmStream(kPsmPose, arm);
    subscribers_.push_back(
        SubscribeOn<Pose>(nh_, pair.mtm_pose, &fast_queue_,
                          [core, watch, arm, mtm_stream](const boost::shared_ptr<const Pose>& m) {
                            const double t = HapticLoop::Now();
                            watch->Heard(mtm_stream, t);
                            core->OnMtmPose(t, Position(*m), arm);
                          }));
    subscribers_.push_back(
        SubscribeOn<Pose>(nh_, pair.psm_pose, &fast_queue_,
                          [core, watch, arm, psm_stream](const boost::shared_ptr<const Pose>& m) {
                            const double t = HapticLoop::Now();
                            watch->Heard(psm_stream, t);
                            const Eigen::Quaterniond q = Orientation(*m);
                            core->OnPsmPose(t, Position(*m), &q, arm);
                          }));
  }
  // The camera. Followed (frames.track_camera), its pose is part of the tool's: on the fast
  // queue, lock-free into the haptic loop, and watched like the PSM's. Otherwise a camera that
  // moves clears the area: on the global queue, since that check takes the console's lock and
  // the fast queue's one thread is the PSM pose's path into the loop.
  if (config_.topics.ecm_pose != "none") {
    const bool followed = config_.console.track_camera;
    subscribers_.push_back(SubscribeOn<Pose>(nh_, config_.topics.ecm_pose,
                                             followed ? &fast_queue_ : nullptr,
                                             [core, watch](const boost::shared_ptr<const Pose>& m) {
                                               const double t = HapticLoop::Now();
                                               watch->Heard(kEcmPose, t);
                                               core->OnEcmPose(t, Position(*m), Orientation(*m));
                                             }));
  }
}

void LiveNode::Start() {
  const Topics& t = config_.topics;
  NodeCore* core = core_.get();
  auto now = [] { return HapticLoop::Now(); };
  // The streams that must keep talking (the pedals and the arm's states speak only on change).
  std::vector<std::string> streams(kStreams);
  streams[kMtmPose] = t.mtm_pose;
  streams[kPsmPose] = t.psm_pose;
  streams[kGripper] = t.gripper;
  streams[kCameraInfo] = t.camera_info;
  streams[kCloud] = config_.stereo_input ? "" : t.cloud;
  streams[kLeftImage] = t.left_image;
  streams[kRightImage] = t.right_image;
  streams[kRightCameraInfo] = t.right_camera_info;
  streams[kEcmPose] = config_.console.track_camera ? t.ecm_pose : "";
  if (task_) {  // the virtual endoscope and tool stand in for these
    for (const Stream virtual_stream :
         {kPsmPose, kCameraInfo, kCloud, kLeftImage, kRightImage, kRightCameraInfo})
      streams[virtual_stream] = "";
  }
  if (!config_.more_arms.empty()) {
    streams[kMtmPose2] = config_.more_arms[0].mtm_pose;
    streams[kPsmPose2] = config_.more_arms[0].psm_pose;
    streams[kGripper2] = config_.more_arms[0].gripper;
  }
  watch_ = std::make_unique<InputWatch>(streams, kSilentAfterS, now());
  for (std::size_t i = 0; i < kStreams; ++i)
    if (streams[i].empty()) watch_->Heard(i, std::numeric_limits<double>::infinity());
  InputWatch* watch = watch_.get();
  // The fast queue: the arms and the pedals.
  if (config_.pose_is_transform)
    SubscribePoses<geometry_msgs::TransformStamped>();
  else
    SubscribePoses<geometry_msgs::PoseStamped>();
  for (std::size_t arm = 0; arm < config_.arms(); ++arm) {
    const ArmPair pair = config_.PairAt(arm);
    const std::size_t stream = ArmStream(kGripper, arm);
    subscribers_.push_back(SubscribeOn<sensor_msgs::JointState>(
        nh_, pair.gripper, &fast_queue_,
        [core, now, watch, arm, stream,
         task = task_.get()](const sensor_msgs::JointStateConstPtr& m) {
          watch->Heard(stream, now());
          core->OnGripper(now(), *m, arm);
          if (task) task->OnGripper(GripperAngle(*m));
        }));
    // The arm's readiness for a force (the wrench gate), on the fast queue too.
    if (pair.master_state != "none")
      subscribers_.push_back(
          SubscribeOn<CrtkOperatingState>(nh_, pair.master_state, &fast_queue_,
                                          [core, now, arm](const CrtkOperatingStateConstPtr& m) {
                                            core->OnMasterState(now(), *m, arm);
                                          }));
    if (pair.following != "none")
      subscribers_.push_back(SubscribeOn<std_msgs::Bool>(
          nh_, pair.following, &fast_queue_, [core, now, arm](const std_msgs::BoolConstPtr& m) {
            core->OnFollowing(now(), *m, arm);
          }));
  }
  ConsoleTask* task = task_.get();
  pedals_.emplace_back(t.clutch, SubscribeOn<sensor_msgs::Joy>(
                                     nh_, t.clutch, &fast_queue_,
                                     [core, now, task](const sensor_msgs::JoyConstPtr& m) {
                                       core->OnClutch(now(), *m);
                                       if (task)
                                         task->OnClutch(FromJoy(*m) == PedalEvent::kPressed);
                                     }));
  // An unconstrained trial has no safety area: its pointer pedal does nothing.
  const bool pointer_pedal = !task || task->modality() == Modality::kConstrained;
  pedals_.emplace_back(t.coag, SubscribeOn<sensor_msgs::Joy>(
                                   nh_, t.coag, &fast_queue_,
                                   [core, now, pointer_pedal](const sensor_msgs::JoyConstPtr& m) {
                                     if (pointer_pedal) core->OnCoag(now(), *m);
                                   }));
  pedals_.emplace_back(
      t.camera_pedal, SubscribeOn<sensor_msgs::Joy>(nh_, t.camera_pedal, &fast_queue_,
                                                    [core, now](const sensor_msgs::JoyConstPtr& m) {
                                                      core->OnCameraPedal(now(), *m);
                                                    }));
  started_s_ = now();
  if (config_.teleop_pause && t.teleop_enabled != "none")
    subscribers_.push_back(SubscribeOn<std_msgs::Bool>(
        nh_, t.teleop_enabled, &fast_queue_,
        [core, now](const std_msgs::BoolConstPtr& m) { core->OnTeleopEnabled(now(), *m); }));
  // The global queue: the camera, or the task's virtual endoscope at 30 Hz.
  if (task_)
    task_timer_ = nh_.createWallTimer(ros::WallDuration(1.0 / 30),
                                      [this](const ros::WallTimerEvent&) { TaskFrame(); });
  if (!task_)
    subscribers_.push_back(nh_.subscribe<sensor_msgs::CameraInfo>(
        t.camera_info, 2, [core, now, watch](const sensor_msgs::CameraInfoConstPtr& m) {
          watch->Heard(kCameraInfo, now());
          core->OnCameraInfo(now(), *m);
        }));
  if (!config_.stereo_input && !task_)
    subscribers_.push_back(nh_.subscribe<sensor_msgs::PointCloud2>(
        t.cloud, 2, [this, core, now, watch](const sensor_msgs::PointCloud2ConstPtr& m) {
          watch->Heard(kCloud, now());
          SetFrameId(m->header.frame_id);
          core->OnCloud(now(), *m);
        }));
  // Images: the stereo input (matched when a lasso closes) and the overlays.
  if (!t.left_image.empty() && !task_)
    subscribers_.push_back(nh_.subscribe<sensor_msgs::Image>(
        t.left_image, 2, [this, core, now, watch](const sensor_msgs::ImageConstPtr& m) {
          watch->Heard(kLeftImage, now());
          if (config_.stereo_input) SetFrameId(m->header.frame_id);
          core->OnImage(now(), *m, true);
          OnImage(*m, true);
        }));
  if (!t.right_image.empty() && !task_)
    subscribers_.push_back(nh_.subscribe<sensor_msgs::Image>(
        t.right_image, 2, [this, core, now, watch](const sensor_msgs::ImageConstPtr& m) {
          watch->Heard(kRightImage, now());
          core->OnImage(now(), *m, false);
          OnImage(*m, false);
        }));
  if (!t.right_camera_info.empty() && !task_)
    subscribers_.push_back(nh_.subscribe<sensor_msgs::CameraInfo>(
        t.right_camera_info, 2, [core, now, watch](const sensor_msgs::CameraInfoConstPtr& m) {
          watch->Heard(kRightCameraInfo, now());
          core->OnRightCameraInfo(now(), *m);
        }));
  marker_timer_ = nh_.createWallTimer(ros::WallDuration(1.0 / config_.marker_rate_hz),
                                      [this](const ros::WallTimerEvent&) { PublishMarker(); });
  silence_timer_ = nh_.createWallTimer(ros::WallDuration(0.5),
                                       [this](const ros::WallTimerEvent&) { CheckSilence(); });

  std_msgs::Bool on;
  on.data = true;
  // The wrench is in the MTM's base frame, not the handle's; in effort mode the arm carries its
  // own weight (both latched: a dVRK that starts later still gets them).
  for (const ros::Publisher& pub : orientation_pubs_)
    if (pub) pub.publish(on);
  for (const ros::Publisher& pub : gravity_pubs_)
    if (pub) pub.publish(on);
  builder_ = std::thread([this] { BuilderThread(); });
  publishing_ = true;
  publisher_ = std::thread([this] { PublisherThread(); });
  loop_.Start();
  fast_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &fast_queue_);
  slow_spinner_ = std::make_unique<ros::AsyncSpinner>(2);
  fast_spinner_->start();
  slow_spinner_->start();
  ROS_INFO_STREAM("keepout: " << DescribeNodeConfig(config_));
  // Publishers connect back to this address: if the other machine cannot reach it, topics are
  // listed but never arrive (set ROS_IP, or ROS_HOSTNAME, to an address it can reach).
  const char* ros_ip = std::getenv("ROS_IP");
  const char* ros_hostname = std::getenv("ROS_HOSTNAME");
  ROS_INFO_STREAM("keepout: advertised as "
                  << ros::XMLRPCManager::instance()->getServerURI() << " (host "
                  << ros::network::getHost() << "; ROS_IP " << (ros_ip ? ros_ip : "unset")
                  << ", ROS_HOSTNAME " << (ros_hostname ? ros_hostname : "unset") << "), master "
                  << ros::master::getURI());
}

void LiveNode::CheckSilence() {
  const double now = HapticLoop::Now();
  std::string silent = watch_->Describe(now);
  if (now - started_s_ >= kSilentAfterS) {
    std::string unpublished;
    for (const auto& [topic, subscriber] : pedals_)
      if (subscriber.getNumPublishers() == 0)
        unpublished += (unpublished.empty() ? "" : ", ") + topic;
    if (!unpublished.empty())
      silent += (silent.empty() ? "" : "; ") + std::string("no publisher for 2 s: ") + unpublished +
                " (a pedal: check the topic's name; dVRK 2.4 publishes raw pedals only with "
                "dvrk_system -K)";
  }
  std_msgs::String msg;
  {
    const std::lock_guard<std::mutex> lock(state_mutex_);
    if (silent == silent_text_) return;
    silent_text_ = silent;
    msg.data = StateText();
    state_pub_.publish(msg);
  }
  if (silent.empty())
    ROS_INFO("keepout: every input is talking again");
  else
    ROS_WARN_STREAM("keepout: " << silent);
}

void LiveNode::Shutdown() {
  if (!core_) return;
  if (fast_spinner_) fast_spinner_->stop();
  if (slow_spinner_) slow_spinner_->stop();
  marker_timer_.stop();
  silence_timer_.stop();
  task_timer_.stop();
  loop_.Stop();  // its last tick is zero force
  const LoopStats stats = loop_.Stats();
  ROS_INFO(
      "keepout: haptic loop: %llu ticks, %llu overruns, period p50 %.0f us p99 %.0f us max "
      "%.0f us, step p99 %.0f us, SCHED_FIFO %s",
      static_cast<unsigned long long>(stats.ticks), static_cast<unsigned long long>(stats.overruns),
      stats.period_p50_us, stats.period_p99_us, stats.period_max_us, stats.step_p99_us,
      stats.realtime_priority ? "granted" : "not granted (no rtprio)");
  ROS_INFO("keepout: wrench publisher SCHED_FIFO %s",
           publisher_realtime_.load() ? "granted" : "not granted");
  if (const LiveConsole::FollowLatency follow = core_->FollowLatency(); follow.live.count > 0) {
    ROS_INFO(
        "keepout: following the tissue: %zu frames moved an area, %zu rebuilt one; frame to live "
        "volume p50 %.1f ms p95 %.1f ms max %.1f ms, to its rebuild p95 %.1f ms (over the last "
        "%zu)",
        follow.moved.count, follow.rebuilt.count, 1e3 * follow.live.p50_s, 1e3 * follow.live.p95_s,
        1e3 * follow.live.max_s, 1e3 * follow.rebuilt.p95_s, LiveConsole::kLatencyWindow);
  }
  publishing_ = false;
  sem_post(&tick_);
  if (publisher_.joinable()) publisher_.join();
  {
    const std::lock_guard<std::mutex> lock(build_mutex_);
    building_ = false;
  }
  build_cv_.notify_all();
  if (builder_.joinable()) builder_.join();
  // The last word on the wire is a zero wrench; give the transport time to send it.
  for (std::size_t arm = 0; arm < wrench_pubs_.size(); ++arm)
    PublishWrench(Eigen::Vector3d::Zero(), arm);
  std_msgs::String state;
  state.data = "idle: keepout_node shut down, zero force sent";
  state_pub_.publish(state);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  subscribers_.clear();
  pedals_.clear();
  core_.reset();
}

void LiveNode::OnForce(const ForceSample& /*sample*/) noexcept { sem_post(&tick_); }

void LiveNode::PublisherThread() {
  // The wrench is the loop's last step: as urgent as the loop, one priority below it.
  if (config_.realtime) {
    sched_param param{};
    param.sched_priority = std::min(79, sched_get_priority_max(SCHED_FIFO));
    publisher_realtime_ = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) == 0;
  }
  double next_distance_s = 0;
  while (publishing_.load()) {
    timespec deadline;
    clock_gettime(CLOCK_REALTIME, &deadline);
    deadline.tv_nsec += 100'000'000;  // wake at least every 0.1 s to see the stop flag
    if (deadline.tv_nsec >= 1'000'000'000) {
      deadline.tv_nsec -= 1'000'000'000;
      ++deadline.tv_sec;
    }
    if (sem_timedwait(&tick_, &deadline) != 0) continue;
    while (sem_trywait(&tick_) == 0) {  // behind by several ticks: only the latest matters
    }
    // Each pair's latest: only while a force may be due and its arm can take it, and one zero
    // at the end: each servo_cf takes the MTM into effort mode (WrenchGate).
    double nearest_m = INFINITY, time_s = -INFINITY;
    for (std::size_t arm = 0; arm < loop_.arms(); ++arm) {
      ForceSample sample;
      if (!loop_.LatestForce(&sample, arm)) continue;
      if (task_ && arm == 0) task_->OnForce(sample.f_C.eigen(), sample.d_m);
      const LiveConsole::MasterWrench command = core_->CommandMaster(HapticLoop::Now(), sample);
      if (command.send != WrenchGate::Send::kNothing) PublishWrench(command.f_M, arm);
      nearest_m = std::min(nearest_m, sample.d_m);
      time_s = std::max(time_s, sample.time_s);
    }
    // The nearest tool's distance (one pair: its own).
    if (std::isfinite(time_s) && time_s >= next_distance_s) {
      next_distance_s = time_s + 1.0 / config_.distance_rate_hz;
      std_msgs::Float64 distance;
      distance.data = nearest_m;
      distance_pub_.publish(distance);
    }
  }
}

void LiveNode::PublishWrench(const Eigen::Vector3d& f_M, std::size_t arm) {
  if (arm >= wrench_pubs_.size()) return;
  geometry_msgs::Wrench wrench;
  wrench.force.x = f_M.x();
  wrench.force.y = f_M.y();
  wrench.force.z = f_M.z();
  if (config_.node_wrench_stamped()) {
    geometry_msgs::WrenchStamped stamped;
    stamped.header.stamp = ros::Time::now();
    stamped.header.frame_id = config_.PairAt(arm).mtm + "_base";
    stamped.wrench = wrench;
    wrench_pubs_[arm].publish(stamped);
  } else {
    wrench_pubs_[arm].publish(wrench);
  }
}

void LiveNode::SetVolume(std::shared_ptr<const SafetyVolume> volume) {
  loop_.SetVolume(std::move(volume));
}

void LiveNode::StateChanged(ConsoleState state, const std::string& reason,
                            const std::shared_ptr<const SafetyArea>& area) {
  if (task_) task_->OnConsoleState(HapticLoop::Now(), state, area.get());
  std_msgs::String msg;
  {
    const std::lock_guard<std::mutex> lock(state_mutex_);
    state_text_ = std::string(ConsoleStateName(state)) + ": " + reason;
    msg.data = StateText();
    state_pub_.publish(msg);
  }
  if (state == ConsoleState::kFault)
    ROS_WARN_STREAM("keepout: " << msg.data);
  else
    ROS_INFO_STREAM("keepout: " << msg.data);
}

std::string LiveNode::StateText() const {
  std::string text = state_text_;
  if (dropped_ != 0)
    text += " [dropped " + std::to_string(dropped_) + " bad message" + (dropped_ == 1 ? "" : "s") +
            "; last: " + last_drop_ + "]";
  if (!silent_text_.empty()) text += " [" + silent_text_ + "]";
  if (config_.dry_run)
    text +=
        " [dry run: the wrench goes to " + config_.topics.wrench_preview + ", the MTM gets none]";
  return text;
}

void LiveNode::Build(AreaJob job) {
  {
    const std::lock_guard<std::mutex> lock(build_mutex_);
    // A followed area's refresh (one a frame) never displaces a new area waiting to be built:
    // the next frame brings another.
    if (!job.refresh.empty() && build_job_ && build_job_->refresh.empty()) return;
    build_job_ = std::move(job);
  }
  build_cv_.notify_one();
}

void LiveNode::BuilderThread() {
  while (true) {
    std::optional<AreaJob> job;
    {
      std::unique_lock<std::mutex> lock(build_mutex_);
      build_cv_.wait(lock, [this] { return build_job_.has_value() || !building_; });
      if (!building_) return;
      job.swap(build_job_);
    }
    core_->RunJob(*job);
  }
}

void LiveNode::Warn(const std::string& what) {
  ROS_WARN_STREAM_THROTTLE(2.0, "keepout: " << what);
  // The count goes out with the state at most once a second (a bad stream at 30 Hz must not
  // flood /keepout/state), and with every state change.
  const std::lock_guard<std::mutex> lock(state_mutex_);
  ++dropped_;
  last_drop_ = what;
  const double now = ros::WallTime::now().toSec();
  if (now - last_drop_published_ < 1.0) return;
  last_drop_published_ = now;
  std_msgs::String msg;
  msg.data = StateText();
  state_pub_.publish(msg);
}

void LiveNode::SetTeleop(bool enable) {
  if (!teleop_pub_) return;
  std_msgs::Bool msg;
  msg.data = enable;
  teleop_pub_.publish(msg);
  ROS_INFO_STREAM("keepout: " << (enable ? "resumed" : "paused") << " the teleoperation ("
                              << config_.topics.teleop_enable << " " << (enable ? "true" : "false")
                              << ")" << (enable ? "" : ": the master is the pointer"));
}

void LiveNode::PublishMarker() {
  const NodeCore::Snapshot snap = core_->Read();
  std::string frame_id;
  {
    const std::lock_guard<std::mutex> lock(frame_mutex_);
    frame_id = frame_id_;
  }
  // One marker per area (ids 0, 1, ...): its selected points coloured by the tool's distance,
  // and its outline on the tissue. Markers of areas no longer there are deleted.
  std::vector<Eigen::Vector3d> tools;
  for (std::size_t arm = 0; arm < core_->arms(); ++arm) tools.push_back(core_->ToolPosition(arm));
  const ros::Time now = ros::Time::now();
  auto colour_at = [&](const Eigen::Vector3d& p) {
    double d = NAN;  // the nearest tool's distance; before the first tool pose: green
    for (const Eigen::Vector3d& tool : tools) {
      const double to = (p - tool).norm();
      if (std::isfinite(to) && !(d <= to)) d = to;
    }
    const cv::Vec3b bgr = ProximityColour(d / config_.overlay_full_scale_m);
    std_msgs::ColorRGBA colour;
    colour.r = static_cast<float>(bgr[2] / 255.0);
    colour.g = static_cast<float>(bgr[1] / 255.0);
    colour.b = static_cast<float>(bgr[0] / 255.0);
    colour.a = 0.8f;
    return colour;
  };
  auto to_point = [](const Eigen::Vector3d& p) {
    geometry_msgs::Point point;
    point.x = p.x();
    point.y = p.y();
    point.z = p.z();
    return point;
  };
  const int shown = static_cast<int>(snap.areas.size());
  for (int id = 0; id < std::max(shown, markers_shown_); ++id) {
    for (const bool outline : {false, true}) {
      visualization_msgs::Marker marker;
      marker.header.frame_id = frame_id;
      marker.header.stamp = now;
      marker.ns = outline ? "keepout_safety_area_outline" : "keepout_safety_area";
      marker.id = id;
      if (id >= shown) {
        marker.action = visualization_msgs::Marker::DELETE;
        marker_pub_.publish(marker);
        continue;
      }
      const auto& [area, X_CA] = snap.areas[static_cast<std::size_t>(id)];
      marker.type =
          outline ? visualization_msgs::Marker::LINE_STRIP : visualization_msgs::Marker::POINTS;
      marker.action = visualization_msgs::Marker::ADD;
      marker.pose.orientation.w = 1;
      marker.scale.x = marker.scale.y = outline ? 0.0005 : 0.001;
      marker.color.r = marker.color.g = 0.9f;  // the outline: yellow, as in the overlay
      marker.color.a = 1;
      const std::vector<Eigen::Vector3d>& points = outline ? area->lasso_C : area->points_C;
      marker.points.reserve(points.size() + 1);
      for (const Eigen::Vector3d& p_A : points) {
        const Eigen::Vector3d p = X_CA * p_A;  // in the current camera's frame
        marker.points.push_back(to_point(p));
        if (!outline) marker.colors.push_back(colour_at(p));
      }
      if (outline && !marker.points.empty()) marker.points.push_back(marker.points.front());
      marker_pub_.publish(marker);
    }
  }
  markers_shown_ = shown;
}

void LiveNode::SetFrameId(const std::string& frame_id) {
  if (frame_id.empty()) return;
  const std::lock_guard<std::mutex> lock(frame_mutex_);
  frame_id_ = frame_id;
}

void LiveNode::OnImage(const sensor_msgs::Image& msg, bool left) {
  const ros::Publisher& pub = left ? overlay_left_pub_ : overlay_right_pub_;
  if (!pub || pub.getNumSubscribers() == 0) return;  // nobody is looking: draw nothing
  try {
    PublishOverlay(FromImage(msg), msg.header, left);
  } catch (const InputError& e) {
    Warn(std::string(left ? "left" : "right") + " overlay: " + e.what());
  }
}

void LiveNode::PublishOverlay(const cv::Mat& bgr, const std_msgs::Header& header, bool left) {
  const ros::Publisher& pub = left ? overlay_left_pub_ : overlay_right_pub_;
  {
    const NodeCore::Snapshot snap = core_->Read();
    cv::Mat out = bgr;
    if (snap.cloud) {
      CameraModel eye = snap.cloud->camera;
      Eigen::Vector3d T = Eigen::Vector3d::Zero();
      if (!left) {
        const std::optional<CameraModel> right = core_->RightCamera();
        if (!right) throw InputError("no right camera_info yet for the right overlay");
        eye = *right;
        const auto P = right->ProjectionOrDefault();
        T = {P(0, 3) / P(0, 0), P(1, 3) / P(1, 1), 0};
      }
      ArOverlay overlay;
      overlay.full_scale_m = config_.overlay_full_scale_m;
      for (const auto& [area, X_CA] : snap.areas) {
        // Drawn in the camera frame A of its cloud; shown where the camera is now.
        for (const Eigen::Vector3d& p : area->points_C) overlay.region_C.push_back(X_CA * p);
        std::vector<Eigen::Vector3d>& outline = overlay.outlines_C.emplace_back();
        for (const Eigen::Vector3d& p : area->lasso_C) outline.push_back(X_CA * p);
      }
      if (snap.pointing) {
        overlay.stroke_C = LiftOntoCloud(snap.cloud->cloud, snap.cloud->camera, snap.stroke_px);
        const auto pointer =
            LiftOntoCloud(snap.cloud->cloud, snap.cloud->camera, {snap.pointer_px});
        overlay.has_pointer = !pointer.empty();
        if (overlay.has_pointer) overlay.pointer_C = pointer[0];
      }
      const Eigen::Vector3d tool = core_->ToolPosition();
      overlay.has_tool = std::isfinite(tool.sum());
      if (overlay.has_tool) overlay.tool_C = tool;
      for (std::size_t arm = 1; arm < core_->arms(); ++arm)
        if (const Eigen::Vector3d more = core_->ToolPosition(arm); more.allFinite())
          overlay.more_tools_C.push_back(more);
      overlay.proximity_m = INFINITY;  // the nearest tool's
      for (std::size_t arm = 0; arm < loop_.arms(); ++arm) {
        ForceSample latest;
        if (loop_.LatestForce(&latest, arm))
          overlay.proximity_m = std::min(overlay.proximity_m, latest.d_m);
      }
      overlay.warning = snap.warning;
      if (task_) task_->Decorate(&overlay);
      out = RenderArOverlay(bgr, eye, overlay, Eigen::Matrix3d::Identity(), T);
    }
    sensor_msgs::Image image;
    image.header = header;
    image.height = static_cast<std::uint32_t>(out.rows);
    image.width = static_cast<std::uint32_t>(out.cols);
    image.encoding = "bgr8";
    image.step = static_cast<std::uint32_t>(out.cols * 3);
    image.data.assign(out.data, out.data + out.total() * 3);
    pub.publish(image);
  }
}

void LiveNode::TaskFrame() {
  // The global queue has two threads: a frame still drawing (a loaded machine) skips this one.
  const std::unique_lock<std::mutex> frame(task_frame_mutex_, std::try_to_lock);
  if (!frame.owns_lock()) return;
  const double t = HapticLoop::Now();
  if (!task_cameras_sent_) {
    core_->OnSceneCameras(task_->left_camera(), task_->right_camera());
    task_cameras_sent_ = true;
  }
  core_->OnSceneCloud(t, task_->cloud());
  // Both eyes, only while someone looks (the console's two video feeds, or an image_view).
  std_msgs::Header header;
  header.stamp = ros::Time::now();
  for (const bool left : {true, false}) {
    const ros::Publisher& pub = left ? overlay_left_pub_ : overlay_right_pub_;
    if (pub.getNumSubscribers() == 0) continue;
    header.frame_id = left ? "camera" : "camera_right";
    try {
      PublishOverlay(task_->image(left), header, left);
    } catch (const InputError& e) {
      Warn(std::string(left ? "left" : "right") + " overlay: " + e.what());
    }
  }
  if (std::optional<TrialResult> result = task_->TakeFinished(t, 0, config_.task.repetition))
    WriteTaskRow(*result);
  // The status when its words change, at most twice a second (the clock's tenths change it on
  // every frame), and at once when the trial ends.
  const std::string status = task_->Status(t) + task_done_;
  if (status != task_status_ && (t - task_status_s_ >= 0.5 || !task_done_.empty())) {
    // The log gets each new phase ("task (constrained): draw the safety area...", "...: cutting").
    auto phase = [](const std::string& text) {
      const std::size_t words = text.find("): ");
      return words == std::string::npos ? text
                                        : text.substr(0, text.find_first_of(":;,", words + 3));
    };
    if (phase(status) != phase(task_status_)) ROS_INFO_STREAM("keepout: " << status);
    task_status_ = status;
    task_status_s_ = t;
    std_msgs::String msg;
    msg.data = status;
    task_status_pub_.publish(msg);
  }
}

void LiveNode::WriteTaskRow(const TrialResult& result) {
  if (config_.task.training) {
    task_done_ = "; a training trial: no row";
    ROS_INFO("keepout: training trial done (%s): no row written",
             result.completed ? "completed" : "the time limit");
    return;
  }
  TrialRow row;
  row.modality = result.modality;
  row.participant = config_.task.participant;
  row.repetition = config_.task.repetition;
  row.source = "person";
  row.order = config_.task.order;
  row.collisions = result.collisions;
  row.collision_time_s = result.collision_time_s;
  row.healthy_removed_pct = result.healthy_removed_pct;
  row.task_time_s = result.task_time_s;
  row.completed = result.completed;
  try {
    AppendTrialsCsv(config_.task.record, row);
    task_done_ = "; the row is appended to " + config_.task.record;
    ROS_INFO(
        "keepout: trial done (%s, participant %s, repetition %d): collisions %d (%.2f s), "
        "healthy tissue removed %.1f %%, task time %.1f s%s; appended to %s",
        ModalityName(row.modality), row.participant.c_str(), row.repetition, row.collisions,
        row.collision_time_s, row.healthy_removed_pct, row.task_time_s,
        row.completed ? "" : " (not completed: the time limit)", config_.task.record.c_str());
  } catch (const std::exception& e) {
    ROS_ERROR_STREAM("keepout: the trial's row could not be written to " << config_.task.record
                                                                         << ": " << e.what());
    Warn(std::string("trial.record: ") + e.what());
    task_done_ = "; the row could NOT be written to " + config_.task.record + ": " + e.what();
  }
}

}  // namespace keepout::ros_node
