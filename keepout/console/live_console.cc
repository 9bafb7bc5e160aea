#include "keepout/console/live_console.h"

#include <cmath>
#include <new>
#include <sstream>

#include "keepout/common/error.h"

namespace keepout {

std::string DescribePoseFault(PoseFault fault, std::string_view source, double max_age_s) {
  if (fault == PoseFault::kOk) return {};
  std::ostringstream words;
  words << source << ": ";
  switch (fault) {
    case PoseFault::kStale:
      words << "stale (no pose for more than " << std::lround(max_age_s * 1000) << " ms)";
      break;
    case PoseFault::kRearming:
      words << "pose stream re-arming";
      break;
    case PoseFault::kCameraStale:
      words << "no fresh camera pose (none for more than " << std::lround(max_age_s * 1000)
            << " ms), so the tool cannot be placed on the area that follows the camera (a camera "
               "without an ECM: set frames.track_camera: false)";
      break;
    default:
      words << PoseFaultName(fault);
      break;
  }
  return words.str();
}

LiveConsole::LiveConsole(const LiveConsoleConfig& config, ConsoleOutputs* outputs)
    : config_(config), outputs_(outputs), session_(config.console) {
  if (config_.stereo_input) config_.stereo.Validate("stereo");
  const std::lock_guard<std::mutex> lock(mutex_);
  AfterSessionCall();
}

void LiveConsole::AfterSessionCall(std::optional<AreaJob> job) {
  // Pointer mode (and the build after it) holds the teleoperation paused: the master is the
  // pointer, and closing its gripper to draw must not close the tool's jaws.
  const bool drawing = session_.drawing();
  if (drawing && !teleop_paused_ && config_.teleop_pause && teleop_enabled_.value_or(false)) {
    teleop_paused_ = true;
    outputs_->SetTeleop(false);
  } else if (!drawing && teleop_paused_) {
    teleop_paused_ = false;
    outputs_->SetTeleop(true);
  }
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

void LiveConsole::SyncCamera() {
  CameraSample c;
  if (!config_.console.track_camera || !camera_pose_.Read(&c) || c.stamp_s == synced_camera_s_)
    return;
  synced_camera_s_ = c.stamp_s;
  session_.OnCameraPose(c.stamp_s, c.X_WC());
}

void LiveConsole::OnMasterPose(double t, const Eigen::Vector3d& p_M) {
  master_.Write({t, p_M});
  const std::lock_guard<std::mutex> lock(mutex_);
  SyncCamera();
  auto job = session_.OnMaster(t, p_M);
  AfterSessionCall(std::move(job));
}

void LiveConsole::OnGripper(double /*t*/, double angle_rad) {
  if (!std::isfinite(angle_rad)) {
    outputs_->Warn("gripper message without a finite position[0]: ignored");
    return;
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  session_.OnGripper(angle_rad);
}

void LiveConsole::OnPedal(double t, Pedal pedal, PedalEvent event) {
  const std::lock_guard<std::mutex> lock(mutex_);
  SyncCamera();
  session_.OnPedal(pedal, event, t);
  AfterSessionCall();
}

void LiveConsole::OnToolPose(double t, const Eigen::Vector3d& p_P,
                             const Eigen::Quaterniond* q_PT) noexcept {
  const ConsoleFrames& frames = config_.frames;
  ToolSample tool;
  tool.stamp_s = t;
  tool.p_CT = Eigen::Vector3d(frames.X_CP * p_P);
  if (q_PT && q_PT->coeffs().allFinite() && std::abs(q_PT->norm() - 1.0) < 1e-2) {
    tool.has_axis = true;
    tool.axis_C =
        Eigen::Vector3d(frames.X_CP.linear() * (q_PT->normalized() * Eigen::Vector3d(0, 0, -1)));
  }
  MasterPose master;
  if (master_.Read(&master) && t - master.t <= frames.master_max_age_s &&
      master.p_M.eigen().allFinite()) {
    tool.has_master = true;
    tool.p_CM =
        Eigen::Vector3d(frames.motion_scale * (frames.R_MC.transpose() * master.p_M.eigen()));
  }
  tool_.Write(tool);
  outputs_->SetTool(tool);
}

Eigen::Vector3d LiveConsole::ToolPosition() const {
  ToolSample tool;
  if (!tool_.Read(&tool)) return Eigen::Vector3d::Constant(NAN);
  return tool.p_CT.eigen();
}

void LiveConsole::OnCamera(const CameraModel& camera) {
  const std::lock_guard<std::mutex> lock(mutex_);
  camera_ = camera;
}

void LiveConsole::OnRightCamera(const CameraModel& camera) {
  const std::lock_guard<std::mutex> lock(mutex_);
  right_camera_ = camera;
}

std::optional<CameraModel> LiveConsole::RightCamera() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return right_camera_;
}

void LiveConsole::Drop(const std::string& source, const std::string& why) {
  outputs_->Warn(source + ": " + why + ": dropped");
}

void LiveConsole::OnImage(double t, const cv::Mat& image, double stamp_s, bool left) {
  if (!config_.stereo_input) return;
  const ConsoleSources& sources = config_.sources;
  const std::lock_guard<std::mutex> lock(mutex_);
  (left ? left_ : right_) = {image, stamp_s};
  if (left_.stamp != right_.stamp || left_.image.empty() || right_.image.empty()) return;
  if (!camera_ || !right_camera_) {
    outputs_->Warn("stereo input: waiting for both camera_info topics (" + sources.camera + ", " +
                   sources.right_camera + ")");
    return;
  }
  if (!stereo_ || stereo_->rectified_left().width != camera_->width ||
      stereo_->rectified_left().fx != camera_->fx) {
    // The rectified right camera's projection is [fx 0 cx −fx b; ...]: the baseline is in it.
    const auto P = right_camera_->ProjectionOrDefault();
    const double baseline = -P(0, 3) / P(0, 0);
    try {
      stereo_ = std::make_shared<const StereoDepth>(StereoRig::Rectified(*camera_, baseline),
                                                    config_.stereo, /*rectified=*/true);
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
  SyncCamera();
  session_.OnCloud(std::move(frame));
}

void LiveConsole::OnCloud(double t, PointCloud cloud) {
  if (config_.stereo_input) return;
  std::optional<CameraModel> camera;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    camera = camera_;
  }
  if (!camera) {
    outputs_->Warn(config_.sources.cloud + ": no camera_info on " + config_.sources.camera +
                   " yet: the cloud is dropped");
    return;
  }
  auto frame = std::make_shared<CloudFrame>();
  frame->cloud = std::move(cloud);
  frame->camera = *camera;
  frame->time_s = t;
  const std::lock_guard<std::mutex> lock(mutex_);
  SyncCamera();
  session_.OnCloud(std::move(frame));
}

void LiveConsole::RunJob(const AreaJob& job) {
  AreaOutcome outcome;
  try {
    outcome = BuildSafetyArea(job, config_.console.build_threads, config_.console.solid);
  } catch (const std::bad_alloc&) {
    outcome.refusal = "out of memory while building the safety area";
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  session_.OnAreaOutcome(job.id, std::move(outcome));
  AfterSessionCall();
}

Eigen::Vector3d LiveConsole::OnForce(double /*t*/, const ForceSample& sample) {
  // The verdict is compared every tick; its words are written, and the lock taken, only when
  // it changes.
  if (sample.fault != last_fault_) {
    last_fault_ = sample.fault;
    std::optional<std::string> why;
    if (sample.fault == PoseFault::kCameraStale) {
      why = DescribePoseFault(sample.fault, config_.sources.camera_pose,
                              config_.console.max_camera_pose_age_s);
    } else if (sample.faulted()) {
      why = DescribePoseFault(sample.fault, config_.sources.tool, config_.pose_max_age_s);
    }
    const std::lock_guard<std::mutex> lock(mutex_);
    session_.SetToolFault(why);
    AfterSessionCall();
  }
  return ToMaster(sample.f_C.eigen());
}

LiveConsole::MasterWrench LiveConsole::CommandMaster(double t, const ForceSample& sample) {
  MasterWrench out;
  const Eigen::Vector3d f_M = OnForce(t, sample);
  out.send = gate_.Decide(sample, MasterReady());
  if (out.send == WrenchGate::Send::kForce) out.f_M = f_M;
  return out;
}

void LiveConsole::OnCameraPose(double t, const Eigen::Vector3d& p_WE,
                               const Eigen::Quaterniond& q_WE) {
  if (!p_WE.allFinite() || !q_WE.coeffs().allFinite() || std::abs(q_WE.norm() - 1.0) > 1e-2) return;
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.linear() = q_WE.normalized().toRotationMatrix();
  X_WE.translation() = p_WE;
  if (config_.console.track_camera) {
    const CameraSample c = CameraSample::At(t, X_WE * config_.frames.X_CP.inverse());
    camera_pose_.Write(c);
    outputs_->SetCamera(c);
    return;  // the session reads it at its next input (SyncCamera): no lock on this path
  }
  // Not followed: any fixed base serves to tell that the camera moved.
  const std::lock_guard<std::mutex> lock(mutex_);
  session_.OnCameraPose(t, X_WE);
  AfterSessionCall();
}

void LiveConsole::OnMasterState(double /*t*/, std::string_view state, bool homed) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (state == master_state_ && homed == master_homed_) return;
  master_state_ = std::string(state);
  master_homed_ = homed;
  master_enabled_.store(state == "ENABLED" && homed, std::memory_order_relaxed);
  MasterChanged();
}

void LiveConsole::OnTeleopFollowing(double /*t*/, bool following) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (following == following_.load(std::memory_order_relaxed)) return;
  following_.store(following, std::memory_order_relaxed);
  MasterChanged();
}

void LiveConsole::OnTeleopEnabled(double /*t*/, bool enabled) {
  const std::lock_guard<std::mutex> lock(mutex_);
  // Only recorded: a teleoperation that someone enables again during pointer mode is not
  // fought over (the console may use the same pedal).
  teleop_enabled_ = enabled;
}

bool LiveConsole::TeleopPaused() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return teleop_paused_;
}

void LiveConsole::MasterChanged() {
  std::optional<std::string> why;
  if (!master_enabled_.load(std::memory_order_relaxed)) {
    why =
        config_.sources.master_state + ": " + master_state_ + (master_homed_ ? "" : ", not homed");
  } else if (!following_.load(std::memory_order_relaxed)) {
    why = config_.sources.following + ": not following";
  }
  session_.SetMasterFault(why);
  AfterSessionCall();
}

LiveConsole::Snapshot LiveConsole::Read() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  Snapshot s;
  s.state = session_.state();
  s.reason = session_.reason();
  s.cloud = session_.cloud();
  CameraSample c;
  const bool camera = camera_pose_.Read(&c);
  for (const auto& area : session_.areas()) {
    Snapshot::ShownArea& shown = s.areas.emplace_back();
    shown.area = area;
    if (area->X_WA && camera) shown.X_CA = c.X_WC().inverse() * *area->X_WA;
  }
  if (const LassoPointer* pointer = session_.pointer()) {
    s.pointing = true;
    s.pointer_px = pointer->pixel();
    s.stroke_px = pointer->stroke();
  }
  return s;
}

}  // namespace keepout
