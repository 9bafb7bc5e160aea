#include "ros/node_core.h"

#include <cmath>
#include <sstream>

#include "ros/ros_convert.h"

#include "keepout/common/error.h"

namespace keepout::ros_node {

NodeCore::NodeCore(const NodeConfig& config, NodeOutputs* outputs)
    : config_(config), outputs_(outputs), session_(config.console) {
  config_.Validate();
  const std::lock_guard<std::mutex> lock(mutex_);
  AfterSessionCall();
}

void NodeCore::AfterSessionCall(std::optional<AreaJob> job) {
  if (session_.revision() != published_revision_) {
    published_revision_ = session_.revision();
    auto volume = session_.volume();
    if (volume != published_volume_) {
      published_volume_ = volume;
      outputs_->SetVolume(std::move(volume));
    }
    outputs_->StateChanged(session_.state(), session_.reason(), session_.area());
  }
  if (job) outputs_->Build(std::move(*job));
}

void NodeCore::OnMtmPose(double t, const Eigen::Vector3d& p_M) {
  master_.Write({t, p_M.x(), p_M.y(), p_M.z()});
  const std::lock_guard<std::mutex> lock(mutex_);
  auto job = session_.OnMaster(t, p_M);
  AfterSessionCall(std::move(job));
}

void NodeCore::OnGripper(double /*t*/, const sensor_msgs::JointState& msg) {
  const double angle = GripperAngle(msg);
  if (!std::isfinite(angle)) {
    outputs_->Warn("gripper message without a finite position[0]: ignored");
    return;
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  session_.OnGripper(angle);
}

void NodeCore::OnPedal(double t, const sensor_msgs::Joy& msg, keepout::Pedal pedal) {
  const std::lock_guard<std::mutex> lock(mutex_);
  session_.OnPedal(pedal, FromJoy(msg), t);
  AfterSessionCall();
}

void NodeCore::OnClutch(double t, const sensor_msgs::Joy& msg) {
  OnPedal(t, msg, keepout::Pedal::kClutch);
}
void NodeCore::OnCoag(double t, const sensor_msgs::Joy& msg) {
  OnPedal(t, msg, keepout::Pedal::kPointer);
}
void NodeCore::OnCameraPedal(double t, const sensor_msgs::Joy& msg) {
  OnPedal(t, msg, keepout::Pedal::kCamera);
}

void NodeCore::OnPsmPose(double t, const Eigen::Vector3d& p_P,
                         const Eigen::Quaterniond* q_PT) noexcept {
  const Eigen::Vector3d p_C = config_.X_CP * p_P;
  ToolSample tool;
  tool.stamp_s = t;
  tool.x = p_C.x();
  tool.y = p_C.y();
  tool.z = p_C.z();
  if (q_PT && q_PT->coeffs().allFinite() && std::abs(q_PT->norm() - 1.0) < 1e-2) {
    const Eigen::Vector3d axis_C =
        config_.X_CP.linear() * (q_PT->normalized() * Eigen::Vector3d(0, 0, -1));
    tool.has_axis = true;
    tool.ax = axis_C.x();
    tool.ay = axis_C.y();
    tool.az = axis_C.z();
  }
  MasterPose master;
  if (master_.Read(&master) && t - master.t <= config_.master_max_age_s &&
      std::isfinite(master.x + master.y + master.z)) {
    const Eigen::Vector3d m_C =
        config_.motion_scale *
        (config_.R_MC.transpose() * Eigen::Vector3d(master.x, master.y, master.z));
    tool.has_master = true;
    tool.mx = m_C.x();
    tool.my = m_C.y();
    tool.mz = m_C.z();
  }
  last_psm_t_.store(t, std::memory_order_relaxed);
  psm_finite_.store(std::isfinite(p_C.x() + p_C.y() + p_C.z()), std::memory_order_relaxed);
  tool_.Write(tool);
  outputs_->SetTool(tool);
}

Eigen::Vector3d NodeCore::ToolPosition() const {
  ToolSample tool;
  if (!tool_.Read(&tool)) return Eigen::Vector3d::Constant(NAN);
  return tool.p_C();
}

void NodeCore::StoreCamera(const sensor_msgs::CameraInfo& msg, const std::string& topic,
                           std::optional<CameraModel>* camera) {
  try {
    CameraModel converted = FromCameraInfo(msg);
    const std::lock_guard<std::mutex> lock(mutex_);
    *camera = std::move(converted);
  } catch (const InputError& e) {
    outputs_->Warn(topic + ": " + e.what() + ": dropped");
  }
}

void NodeCore::OnCameraInfo(double /*t*/, const sensor_msgs::CameraInfo& msg) {
  StoreCamera(msg, config_.topics.camera_info, &camera_);
}

void NodeCore::OnRightCameraInfo(double /*t*/, const sensor_msgs::CameraInfo& msg) {
  StoreCamera(msg, config_.topics.right_camera_info, &right_camera_);
}

std::optional<CameraModel> NodeCore::RightCamera() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return right_camera_;
}

void NodeCore::OnImage(double t, const sensor_msgs::Image& msg, bool left) {
  if (!config_.stereo_input) return;
  cv::Mat image;
  try {
    image = FromImage(msg);
  } catch (const InputError& e) {
    outputs_->Warn((left ? config_.topics.left_image : config_.topics.right_image) + ": " +
                   e.what() + ": dropped");
    return;
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  (left ? left_ : right_) = {image, msg.header.stamp.toSec()};
  if (left_.stamp != right_.stamp || left_.image.empty() || right_.image.empty()) return;
  if (!camera_ || !right_camera_) {
    outputs_->Warn("stereo input: waiting for both camera_info topics (" +
                   config_.topics.camera_info + ", " + config_.topics.right_camera_info + ")");
    return;
  }
  if (!stereo_ || stereo_->rectified_left().width != camera_->width ||
      stereo_->rectified_left().fx != camera_->fx) {
    const auto P = right_camera_->ProjectionOrDefault();
    const double baseline = -P(0, 3) / P(0, 0);
    SgbmParams sgbm;
    sgbm.num_disparities = config_.stereo_num_disparities;
    sgbm.block_size = config_.stereo_block_size;
    try {
      stereo_ = std::make_shared<const StereoDepth>(StereoRig::Rectified(*camera_, baseline), sgbm,
                                                    /*rectified=*/true);
    } catch (const InputError& e) {
      outputs_->Warn(std::string("stereo input: ") + e.what() +
                     " (the right camera_info's P must carry the baseline, P[3] = -fx b)");
      return;
    }
  }
  auto frame = std::make_shared<CloudFrame>();
  frame->camera = *camera_;
  frame->time_s = t;
  frame->deferred = [stereo = stereo_, l = left_.image, r = right_.image] {
    return stereo->Compute(l, r).cloud;
  };
  session_.OnCloud(std::move(frame));
}

void NodeCore::OnCloud(double t, const sensor_msgs::PointCloud2& msg) {
  if (config_.stereo_input) return;
  std::optional<CameraModel> camera;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    camera = camera_;
  }
  if (!camera) {
    outputs_->Warn(config_.topics.cloud + ": no camera_info on " + config_.topics.camera_info +
                   " yet: the cloud is dropped");
    return;
  }
  auto frame = std::make_shared<CloudFrame>();
  try {
    frame->cloud = FromPointCloud2(msg);
  } catch (const InputError& e) {
    outputs_->Warn(config_.topics.cloud + ": " + e.what() + ": dropped");
    return;
  }
  frame->camera = *camera;
  frame->time_s = t;
  const std::lock_guard<std::mutex> lock(mutex_);
  session_.OnCloud(std::move(frame));
}

void NodeCore::RunJob(const AreaJob& job) {
  std::shared_ptr<const SafetyArea> area;
  std::string failure;
  try {
    area = std::make_shared<SafetyArea>(
        BuildSafetyArea(job, config_.console.build_threads, config_.console.solid));
  } catch (const InputError& e) {
    failure = e.what();
  } catch (const std::bad_alloc&) {
    failure = "out of memory while building the safety area";
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  if (area)
    session_.OnAreaBuilt(job.id, std::move(area));
  else
    session_.OnAreaFailed(job.id, failure);
  AfterSessionCall();
}

Eigen::Vector3d NodeCore::OnForce(double t, const ForceSample& sample) {
  // The verdict is compared every tick; its words are written, and the lock taken, only when
  // it changes.
  ToolFault fault = ToolFault::kNone;
  if (sample.fault) {
    const double last = last_psm_t_.load(std::memory_order_relaxed);
    if (last == 0)
      fault = ToolFault::kNoPose;
    else if (!psm_finite_.load(std::memory_order_relaxed))
      fault = ToolFault::kNonFinite;
    else if (t - last > config_.haptics.watchdog.max_age_s)
      fault = ToolFault::kStale;
    else
      fault = ToolFault::kRearming;
  }
  if (fault != last_fault_) {
    last_fault_ = fault;
    std::optional<std::string> why;
    if (fault != ToolFault::kNone) {
      std::ostringstream words;
      words << config_.topics.psm_pose;
      switch (fault) {
        case ToolFault::kNoPose:
          words << ": no pose yet";
          break;
        case ToolFault::kNonFinite:
          words << ": non-finite pose";
          break;
        case ToolFault::kStale:
          words << ": stale (no pose for more than "
                << std::lround(config_.haptics.watchdog.max_age_s * 1000) << " ms)";
          break;
        default:
          words << ": pose stream re-arming";
          break;
      }
      why = words.str();
    }
    const std::lock_guard<std::mutex> lock(mutex_);
    session_.SetToolFault(why);
    AfterSessionCall();
  }
  return ToMaster({sample.fx, sample.fy, sample.fz});
}

NodeCore::Snapshot NodeCore::Read() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  Snapshot s;
  s.state = session_.state();
  s.reason = session_.reason();
  s.area = session_.area();
  s.cloud = session_.cloud();
  if (const LassoPointer* pointer = session_.pointer()) {
    s.pointing = true;
    s.pointer_px = pointer->pixel();
    s.stroke_px = pointer->stroke();
  }
  return s;
}

}  // namespace keepout::ros_node
