#include "ros/replay.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <vector>

#include "ros/node_core.h"
#include "ros/ros_convert.h"
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"

namespace keepout::ros_node {
namespace {

// NodeOutputs for the replay: the tool and the volume are read back by the tick loop, builds
// run inline once the message that closed the lasso has been handled.
class ReplayOutputs final : public NodeOutputs {
 public:
  void SetTool(const ToolSample& tool) noexcept override { tool_ = tool; }
  void SetCamera(const CameraSample& camera) noexcept override { camera_ = camera; }
  void SetVolume(std::shared_ptr<const SafetyVolume> volume) override {
    volume_ = std::move(volume);
    if (volume_) ++armed_;
  }
  void StateChanged(ConsoleState state, const std::string& /*reason*/,
                    const std::shared_ptr<const SafetyArea>& /*area*/) override {
    state_ = state;
  }
  void Build(AreaJob job) override { jobs_.push_back(std::move(job)); }
  void Warn(const std::string& what) override {
    if (warnings_.size() < 20) warnings_.push_back(what);
  }

  ToolSample tool_;
  CameraSample camera_;
  std::shared_ptr<const SafetyVolume> volume_;
  ConsoleState state_ = ConsoleState::kIdle;
  std::vector<AreaJob> jobs_;
  std::vector<std::string> warnings_;
  std::size_t armed_ = 0;
};

// A message and when the session saw it: an arm message (poses, gripper, pedals) at its header
// stamp, moved onto the recorder's clock by the smallest receipt - stamp over the arm messages
// (the two machines' clocks need not agree; the smallest delay is the transport's, and any more
// is the recorder falling behind, which must not change the replayed forces); anything without a
// stamp, clouds and camera_infos at their receipt (bag) times.
struct Schedule {
  std::vector<rosbag::MessageInstance> messages;  // in the bag's order
  std::vector<double> t;                          // when the session saw each
  std::vector<std::size_t> order;                 // indices by t (the bag's order for ties)
};

// The arm message's header stamp (s), or NaN if it has none (zero) or is not an arm message.
double ArmStamp(const rosbag::MessageInstance& m, const Topics& t) {
  const std::string& topic = m.getTopic();
  ros::Time stamp;
  if (topic == t.psm_pose || topic == t.mtm_pose || topic == t.ecm_pose) {
    if (const auto pose = m.instantiate<geometry_msgs::PoseStamped>())
      stamp = pose->header.stamp;
    else if (const auto tf = m.instantiate<geometry_msgs::TransformStamped>())
      stamp = tf->header.stamp;
  } else if (topic == t.gripper) {
    if (const auto js = m.instantiate<sensor_msgs::JointState>()) stamp = js->header.stamp;
  } else if (topic == t.clutch || topic == t.coag || topic == t.camera_pedal) {
    if (const auto joy = m.instantiate<sensor_msgs::Joy>()) stamp = joy->header.stamp;
  }
  return stamp.isZero() ? std::numeric_limits<double>::quiet_NaN() : stamp.toSec();
}

Schedule MakeSchedule(rosbag::View& view, const Topics& t, const std::string& bag_path,
                      ReplaySummary* summary) {
  Schedule schedule;
  std::vector<double> stamps;
  double offset = std::numeric_limits<double>::infinity();
  for (const rosbag::MessageInstance& m : view) {
    double stamp;
    try {
      stamp = ArmStamp(m, t);
    } catch (const rosbag::BagException& e) {
      throw InputError(bag_path + ": a " + m.getTopic() + " message cannot be read (" + e.what() +
                       ")");
    }
    const double receipt = m.getTime().toSec();
    if (std::isfinite(stamp)) offset = std::min(offset, receipt - stamp);
    stamps.push_back(stamp);
    schedule.t.push_back(receipt);
    schedule.messages.push_back(m);
  }
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    if (!std::isfinite(stamps[i])) continue;
    const double lag = schedule.t[i] - stamps[i] - offset;
    schedule.t[i] = stamps[i] + offset;
    summary->max_recorder_lag_s = std::max(summary->max_recorder_lag_s, lag);
    if (lag > kLateRecordS) ++summary->late_messages;
  }
  schedule.order.resize(stamps.size());
  for (std::size_t i = 0; i < stamps.size(); ++i) schedule.order[i] = i;
  std::stable_sort(schedule.order.begin(), schedule.order.end(),
                   [&](std::size_t a, std::size_t b) { return schedule.t[a] < schedule.t[b]; });
  return schedule;
}

}  // namespace

ReplaySummary ReplayBag(const ReplayOptions& options, const std::function<void(double)>& progress) {
  NodeConfig config =
      options.config_path.empty() ? DefaultNodeConfig() : LoadNodeConfig(options.config_path);
  ReplaySummary pairs;
  pairs.pair = config.first_label();
  pairs.pairs_skipped = config.more_arms.size();
  config.more_arms.clear();  // one pair: the first
  // The session's config must name its frames, as the node's did; without one the replay takes
  // the defaults, identity X_CP included (a bag of camera-frame poses).
  if (!options.config_path.empty()) config.RequireFrames();
  const Topics& t = config.topics;
  rosbag::Bag bag;
  try {
    bag.open(options.bag_path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw InputError(options.bag_path + ": cannot read the bag (" + e.what() + ")");
  }
  std::vector<std::string> topics = {t.mtm_pose, t.psm_pose,     t.gripper, t.clutch,
                                     t.coag,     t.camera_pedal, t.cloud,   t.camera_info};
  if (t.ecm_pose != "none") topics.push_back(t.ecm_pose);
  rosbag::View view(bag, rosbag::TopicQuery(topics));
  if (view.size() == 0)
    throw InputError(options.bag_path + ": none of the configured input topics is in the bag (" +
                     t.psm_pose + ", " + t.mtm_pose +
                     ", ...): was it recorded with another "
                     "profile or arm? pass the session's --config");
  bool has_psm = false, has_ecm = false;
  for (const rosbag::ConnectionInfo* c : view.getConnections()) {
    has_psm |= c->topic == t.psm_pose;
    has_ecm |= c->topic == t.ecm_pose;
  }
  if (!has_psm)
    throw InputError(options.bag_path + ": no " + t.psm_pose +
                     " messages: nothing to compute a "
                     "force from");
  if (config.console.track_camera && !has_ecm)
    throw InputError(options.bag_path + ": no " + t.ecm_pose +
                     " messages, but the config follows the camera (frames.track_camera): the "
                     "tool's poses are in the moving camera's frame and cannot be placed without "
                     "it. Record " +
                     t.ecm_pose + " too, or replay with frames.track_camera: false");

  ReplaySummary summary = pairs;
  const Schedule schedule = MakeSchedule(view, t, options.bag_path, &summary);
  ReplayOutputs outputs;
  NodeCore core(config, &outputs);
  HapticController controller(config.haptics);
  const double t0 = schedule.t[schedule.order.front()];
  // The session's clock starts at 1 s (0 means "no pose yet" to the watchdog).
  auto clock = [&](double time) { return 1.0 + (time - t0); };
  const double period = 1.0 / config.haptics.rate_hz;
  const double total_s = schedule.t[schedule.order.back()] - t0;

  std::ostringstream csv;
  csv << std::fixed << std::setprecision(6);  // microseconds, micronewtons, micrometres
  csv << "t_s,state,fx_N,fy_N,fz_N,d_m,scale,fault\n";
  double next_tick = 1.0;
  auto tick_until = [&](double until) {
    for (; next_tick <= until; next_tick += period) {
      const HapticOutput out =
          controller.Step(next_tick, outputs.tool_, outputs.volume_.get(), &outputs.camera_);
      const ForceSample sample{next_tick, out.f_C, out.d_m, out.scale, out.fault, out.engaged};
      const Eigen::Vector3d f_M = core.OnForce(next_tick, sample);
      summary.peak_force_N = std::max(summary.peak_force_N, f_M.norm());
      csv << next_tick - 1.0 + t0 << ',' << ConsoleStateName(outputs.state_) << ',' << f_M.x()
          << ',' << f_M.y() << ',' << f_M.z() << ',' << out.d_m << ',' << out.scale << ','
          << (out.faulted() ? 1 : 0) << '\n';
      ++summary.ticks;
    }
  };

  double last_report = 0;
  for (const std::size_t i : schedule.order) {
    const rosbag::MessageInstance& m = schedule.messages[i];
    const double now = clock(schedule.t[i]);
    tick_until(now);
    const std::string& topic = m.getTopic();
    try {
      if (topic == t.psm_pose || topic == t.mtm_pose || topic == t.ecm_pose) {
        Eigen::Vector3d p;
        Eigen::Quaterniond q;
        if (const auto pose = m.instantiate<geometry_msgs::PoseStamped>()) {
          p = Position(*pose);
          q = Orientation(*pose);
        } else if (const auto tf = m.instantiate<geometry_msgs::TransformStamped>()) {
          p = Position(*tf);
          q = Orientation(*tf);
        } else
          throw InputError(topic + " holds " + m.getDataType() +
                           ", not PoseStamped or TransformStamped");
        if (topic == t.psm_pose)
          core.OnPsmPose(now, p, &q);
        else if (topic == t.mtm_pose)
          core.OnMtmPose(now, p);
        else
          core.OnEcmPose(now, p, q);
      } else if (topic == t.gripper) {
        if (const auto js = m.instantiate<sensor_msgs::JointState>()) core.OnGripper(now, *js);
      } else if (topic == t.clutch || topic == t.coag || topic == t.camera_pedal) {
        if (const auto joy = m.instantiate<sensor_msgs::Joy>()) {
          if (topic == t.clutch) core.OnClutch(now, *joy);
          if (topic == t.coag) core.OnCoag(now, *joy);
          if (topic == t.camera_pedal) core.OnCameraPedal(now, *joy);
        }
      } else if (topic == t.cloud) {
        if (const auto cloud = m.instantiate<sensor_msgs::PointCloud2>()) core.OnCloud(now, *cloud);
      } else if (topic == t.camera_info) {
        if (const auto info = m.instantiate<sensor_msgs::CameraInfo>())
          core.OnCameraInfo(now, *info);
      } else if (topic == t.right_camera_info) {
        if (const auto info = m.instantiate<sensor_msgs::CameraInfo>())
          core.OnRightCameraInfo(now, *info);
      } else if (topic == t.left_image || topic == t.right_image) {
        if (const auto image = m.instantiate<sensor_msgs::Image>())
          core.OnImage(now, *image, topic == t.left_image);
      }
    } catch (const rosbag::BagException& e) {
      throw InputError(options.bag_path + ": a " + topic + " message cannot be read (" + e.what() +
                       ")");
    }
    std::vector<AreaJob> jobs;
    jobs.swap(outputs.jobs_);
    for (const AreaJob& job : jobs) core.RunJob(job);
    ++summary.messages;
    if (progress && total_s > 0 && now - 1.0 - last_report >= 0.05 * total_s) {
      last_report = now - 1.0;
      progress(last_report / total_s);
    }
  }
  summary.duration_s = total_s;
  summary.areas_armed = outputs.armed_;
  WriteFileAtomically(options.out_csv, csv.str());
  if (progress) progress(1.0);
  return summary;
}

}  // namespace keepout::ros_node
