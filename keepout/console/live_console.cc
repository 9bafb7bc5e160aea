#include "keepout/console/live_console.h"

#include <algorithm>
#include <cmath>
#include <new>
#include <sstream>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/constraint/placed_volume.h"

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

void LiveConsoleConfig::Validate() const {
  if (stereo_input) stereo.Validate("stereo");
  RequireWithin("tracker.hold_s", follow_hold_s, 0.0, 10.0);
  RequireWithin("fade_out_s", fade_out_s, 0.0, 10.0);
  tracker.Validate();
  RequireWithin("tracker.rigid_inlier_m", rigid.inlier_m, 1e-6, 0.1);
  RequireWithin("tracker.rigid_min_inliers", rigid.min_inliers, 3, 100000);
  RequireWithin("tracker.rigid_iterations", rigid.ransac_iterations, 1, 100000);
  Require(more_arms.size() + 1 <= LiveConsole::kMaxArms, "arms",
          "at most " + std::to_string(LiveConsole::kMaxArms) + " master-tool pairs",
          std::to_string(more_arms.size() + 1));
  for (const ConsoleArm& arm : more_arms) {
    Require(arm.X_CP.matrix().allFinite() && arm.R_MC.allFinite(), arm.label + ": frames", "finite",
            "not finite");
    // With the area following the camera, every PSM's poses come in the camera arm's tip frame:
    // one X_CP for all, which also places the camera.
    Require(!console.track_camera || arm.X_CP.isApprox(frames.X_CP, 1e-9), arm.label + ": frames",
            "the first pair's X_CP while the area follows the camera (every PSM in the ECM "
            "tip's frame)",
            "another");
  }
}

LiveConsole::LiveConsole(const LiveConsoleConfig& config, ConsoleOutputs* outputs)
    : config_(config), outputs_(outputs), session_(config.console) {
  config_.Validate();
  // The first pair in the same shape as the others: frames and sources are its.
  std::vector<ConsoleArm> pairs{{config_.frames.X_CP, config_.frames.R_MC, config_.first_label,
                                 config_.sources.tool, config_.sources.master_state,
                                 config_.sources.following}};
  pairs.insert(pairs.end(), config_.more_arms.begin(), config_.more_arms.end());
  for (const ConsoleArm& more : pairs) {
    auto& arm = *arms_.emplace_back(std::make_unique<Arm>());
    arm.X_CP = more.X_CP;
    arm.R_MC = more.R_MC;
    arm.label = more.label;
    arm.tool_source = more.tool;
    arm.master_state_source = more.master_state;
    arm.following_source = more.following;
  }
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
  auto volume = session_.volume();
  if (!volume && fade_until_s_ >= 0) {
    // A followed area lost for good fades out: the loop blends to an empty volume's zero force
    // for fade_out_s before it is released.
    if (now_s_ < fade_until_s_)
      volume = published_volume_;
    else
      fade_until_s_ = -1;
  } else if (!volume && published_volume_ && fade_next_ && config_.fade_out_s > 0) {
    volume = std::make_shared<const EmptyVolume>();
    fade_until_s_ = now_s_ + config_.fade_out_s;
  } else {
    fade_until_s_ = -1;
  }
  fade_next_ = false;
  // A followed area's refresh changes the volume alone: the state is republished only when it
  // changes.
  if (volume != published_volume_) {
    published_volume_ = volume;
    outputs_->SetVolume(std::move(volume));
  }
  if (session_.revision() != published_revision_) {
    published_revision_ = session_.revision();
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

void LiveConsole::OnMasterPose(double t, const Eigen::Vector3d& p_M, std::size_t arm) {
  if (arm >= arms_.size()) return;
  Arm& a = *arms_[arm];
  a.master.Write({t, p_M});
  const std::lock_guard<std::mutex> lock(mutex_);
  if (p_M.allFinite()) a.last_p_M = p_M;
  if (arm != pointer_arm_) return;  // the other master is not the pointer
  SyncCamera();
  // The session's pointer moves like a mouse from the pointer master's displacements; the
  // offset carries it on from where the last master left it.
  auto job = session_.OnMaster(t, p_M + a.pointer_offset);
  AfterSessionCall(std::move(job));
}

void LiveConsole::OnGripper(double /*t*/, double angle_rad, std::size_t arm) {
  if (arm >= arms_.size()) return;
  if (!std::isfinite(angle_rad)) {
    outputs_->Warn((arms_.size() > 1 ? arms_[arm]->label + ": " : std::string()) +
                   "gripper message without a finite position[0]: ignored");
    return;
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  if (arm == pointer_arm_) {
    session_.OnGripper(angle_rad);
    return;
  }
  // Another master's gripper: squeezed and released in pointer mode, with no stroke open, it
  // takes the pointer (its jaws are still while the teleoperation is paused for pointer mode).
  Arm& a = *arms_[arm];
  const PointerConfig& pc = config_.console.pointer;
  const LassoPointer* pointer = session_.pointer();
  if (!pointer || pointer->drawing()) {
    a.squeezed = false;
    return;
  }
  if (angle_rad < pc.close_below_rad) {
    a.squeezed = true;
  } else if (a.squeezed && angle_rad > pc.open_above_rad) {
    a.squeezed = false;
    Arm& from = *arms_[pointer_arm_];
    if (a.last_p_M && from.last_p_M)
      a.pointer_offset = (*from.last_p_M + from.pointer_offset) - *a.last_p_M;
    pointer_arm_ = arm;
    session_.OnGripper(angle_rad);
  }
}

std::size_t LiveConsole::PointerArm() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return pointer_arm_;
}

void LiveConsole::OnPedal(double t, Pedal pedal, PedalEvent event) {
  const std::lock_guard<std::mutex> lock(mutex_);
  SyncCamera();
  const bool pointing = session_.pointer() != nullptr;
  session_.OnPedal(pedal, event, t);
  if (!pointing && session_.pointer() != nullptr) {
    // Pointer mode starts with the first pair's master as the pointer, placed by its hand.
    pointer_arm_ = 0;
    for (const auto& arm : arms_) {
      arm->pointer_offset.setZero();
      arm->squeezed = false;
    }
  }
  AfterSessionCall();
}

void LiveConsole::OnToolPose(double t, const Eigen::Vector3d& p_P, const Eigen::Quaterniond* q_PT,
                             std::size_t arm) noexcept {
  if (arm >= arms_.size()) return;
  Arm& a = *arms_[arm];
  const ConsoleFrames& frames = config_.frames;
  ToolSample tool;
  tool.stamp_s = t;
  tool.arm = static_cast<std::uint8_t>(arm);
  tool.p_CT = Eigen::Vector3d(a.X_CP * p_P);
  if (q_PT && q_PT->coeffs().allFinite() && std::abs(q_PT->norm() - 1.0) < 1e-2) {
    tool.has_axis = true;
    tool.axis_C =
        Eigen::Vector3d(a.X_CP.linear() * (q_PT->normalized() * Eigen::Vector3d(0, 0, -1)));
  }
  MasterPose master;
  if (a.master.Read(&master) && t - master.t <= frames.master_max_age_s &&
      master.p_M.eigen().allFinite()) {
    tool.has_master = true;
    tool.p_CM = Eigen::Vector3d(frames.motion_scale * (a.R_MC.transpose() * master.p_M.eigen()));
  }
  a.tool.Write(tool);
  outputs_->SetTool(tool);
}

Eigen::Vector3d LiveConsole::ToolPosition(std::size_t arm) const {
  ToolSample tool;
  if (arm >= arms_.size() || !arms_[arm]->tool.Read(&tool)) return Eigen::Vector3d::Constant(NAN);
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
  const auto arrived = std::chrono::steady_clock::now();
  if (!config_.stereo_input) {
    // Clouds come from elsewhere: the left image is only what the followed areas are found in.
    if (!config_.follow_tissue || !left) return;
    cv::Mat grey = AreaTracker::Grey(image).clone();  // the front end may reuse its buffer
    const std::lock_guard<std::mutex> lock(mutex_);
    latest_grey_ = std::move(grey);
    return;
  }
  std::shared_ptr<const CloudFrame> made;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    made = PairImages(t, image, stamp_s, left, arrived);
  }
  if (made) Follow(made);
}

std::shared_ptr<const CloudFrame> LiveConsole::PairImages(
    double t, const cv::Mat& image, double stamp_s, bool left,
    std::chrono::steady_clock::time_point arrived) {
  const ConsoleSources& sources = config_.sources;
  (left ? left_ : right_) = {image, stamp_s};
  if (left_.stamp != right_.stamp || left_.image.empty() || right_.image.empty()) return nullptr;
  if (!camera_ || !right_camera_) {
    outputs_->Warn("stereo input: waiting for both camera_info topics (" + sources.camera + ", " +
                   sources.right_camera + ")");
    return nullptr;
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
      return nullptr;
    }
  }
  auto frame = std::make_shared<CloudFrame>();
  frame->camera = *camera_;
  frame->time_s = t;
  frame->arrived = arrived;
  frame->deferred = [stereo = stereo_, l = left_.image, r = right_.image] {
    return stereo->Compute(l, r).cloud;
  };
  if (config_.follow_tissue) frame->grey = AreaTracker::Grey(left_.image).clone();
  SyncCamera();
  if (config_.console.track_camera) frame->X_WC = session_.FreshCameraPose(t);
  session_.OnCloud(frame);
  return frame;
}

void LiveConsole::OnCloud(double t, PointCloud cloud) {
  if (config_.stereo_input) return;
  const auto arrived = std::chrono::steady_clock::now();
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
  frame->arrived = arrived;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (config_.follow_tissue) frame->grey = latest_grey_;
    SyncCamera();
    if (config_.console.track_camera) frame->X_WC = session_.FreshCameraPose(t);
    session_.OnCloud(frame);
  }
  if (!frame->grey.empty()) Follow(frame);
}

void LiveConsole::RunJob(const AreaJob& job) {
  if (!job.refresh.empty()) {
    RefreshAreas(job);
    return;
  }
  AreaOutcome outcome;
  try {
    outcome = BuildSafetyArea(job, config_.console.build_threads, config_.console.solid);
  } catch (const std::bad_alloc&) {
    outcome.refusal = "out of memory while building the safety area";
  }
  const std::shared_ptr<const SafetyArea> area = outcome.area;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    session_.OnAreaOutcome(job.id, std::move(outcome));
    AfterSessionCall();
  }
  if (area && config_.follow_tissue) StartFollowing(job, area);
}

void LiveConsole::StartFollowing(const AreaJob& job,
                                 const std::shared_ptr<const SafetyArea>& area) {
  std::string refusal;
  if (!job.frame || job.frame->grey.empty()) {
    refusal = "no image came with its cloud (" + config_.sources.left_image + ")";
  } else {
    const std::lock_guard<std::mutex> follow(follow_mutex_);
    try {
      Followed f;
      f.key = next_follow_key_++;
      f.area = area;
      f.tracker = std::make_unique<AreaTracker>(job.frame->grey, job.lasso, config_.tracker);
      f.seen_s = f.built_s = job.frame->time_s;
      f.built = area;
      if (config_.follow_rigid && job.frame->cloud.organized()) {
        f.first = job.frame;  // the drawn frame is the rigid motion's reference
        f.X_built = f.X_now = Eigen::Isometry3d::Identity();
        f.X_WC_now = job.X_WC;
        f.moved_s = job.frame->time_s;
      }
      followed_.push_back(std::move(f));
      return;
    } catch (const InputError& e) {
      refusal = e.what();
    } catch (const std::bad_alloc&) {
      refusal = "out of memory";
    }
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  if (const std::size_t k = session_.AreaNumber(area.get())) {
    session_.Note("safety area " + std::to_string(k) +
                  " stays where it was drawn (not followed: " + refusal + ")");
    AfterSessionCall();
  }
}

void LiveConsole::RefreshAreas(const AreaJob& job) {
  // One cloud for every followed area (a deferred one is matched once).
  auto frame = std::make_shared<CloudFrame>(*job.frame);
  try {
    if (frame->deferred) {
      frame->cloud = frame->deferred();
      frame->deferred = nullptr;
    }
  } catch (const std::exception& e) {
    outputs_->Warn(std::string("following the tissue: this frame's cloud failed: ") + e.what());
    return;
  }
  bool handed_over = false;
  for (const AreaRefresh& r : job.refresh) {
    const AreaJob one{0, r.lasso, frame, job.X_WC, {}};
    AreaOutcome outcome;
    try {
      outcome = BuildSafetyArea(one, config_.console.build_threads, config_.console.solid);
    } catch (const std::bad_alloc&) {
      outcome.refusal = "out of memory";
    }
    const std::lock_guard<std::mutex> follow(follow_mutex_);
    for (Followed& f : followed_) {
      if (f.key != r.key) continue;
      if (!outcome) {
        // The area keeps its last volume, for at most the hold (Follow).
        f.refusal = outcome.refusal;
        continue;
      }
      f.built_s = frame->time_s;
      f.refusal.clear();
      f.built = outcome.area;
      f.X_built = r.X_first;
      // The latest motion is placed on it; one fitted before this frame would take it back in
      // time, and without the motion at its frame there is nothing to place it by.
      if (!f.X_built || f.moved_s < frame->time_s) {
        f.X_now = f.X_built;
        f.X_WC_now = frame->X_WC;
        f.moved_s = frame->time_s;
      }
      const std::shared_ptr<const SafetyArea> shown = Moved(f, f.tracker->lasso());
      const std::lock_guard<std::mutex> lock(mutex_);
      if (session_.ReplaceArea(f.area.get(), shown)) {
        f.area = shown;
        handed_over = true;
      }
      AfterSessionCall();
    }
  }
  if (!handed_over) return;
  const std::lock_guard<std::mutex> follow(follow_mutex_);
  TimeHandOver(*frame, &rebuilt_latency_);
}

void LiveConsole::TimeHandOver(const CloudFrame& frame, LatencyRing* ring) {
  if (frame.arrived == std::chrono::steady_clock::time_point{}) return;
  const double latency =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - frame.arrived).count();
  ring->Add(latency);
  if (frame.time_s > live_frame_s_) {  // the frame's first hand-over
    live_frame_s_ = frame.time_s;
    live_latency_.Add(latency);
  }
}

std::optional<Eigen::Isometry3d> LiveConsole::MoveRigidly(Followed& f, const CloudFrame& frame) {
  std::optional<Eigen::Isometry3d> X;
  if (f.first && frame.cloud.organized()) {
    const RigidFit fit = FitRigidMotion(f.first->cloud, frame.cloud, f.tracker->first_points(),
                                        f.tracker->last_points(), config_.rigid);
    if (fit.ok) X = fit.X;
  }
  // The tissue's velocity, from this fit and the last one when they are a few frames apart
  // (not across a pause such as the drawing, or a stretch the fit failed).
  constexpr double kMaxVelocityGap = 0.2;
  const double gap = frame.time_s - f.moved_s;
  // The fits are in each frame's camera frame; with the camera followed, the tissue's motion
  // between them in W is X_WC' X' X⁻¹ X_WC⁻¹ (the identity camera otherwise).
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  f.velocity = X && f.X_now && gap > 0 && gap <= kMaxVelocityGap
                   ? LinearVelocity::Of(frame.X_WC.value_or(I) * *X * f.X_now->inverse() *
                                            f.X_WC_now.value_or(I).inverse(),
                                        gap)
                   : LinearVelocity{};
  if (X) {
    f.X_now = X;
    f.X_WC_now = frame.X_WC;
    f.moved_s = frame.time_s;
  }
  return X;
}

std::shared_ptr<const SafetyArea> LiveConsole::Moved(const Followed& f, const Lasso& lasso) {
  if (!f.built || !f.X_built || !f.X_now) return f.built;
  // The fits map the drawn frame's camera coordinates into the built frame's (X_built) and the
  // latest frame's (X_now): M moves the built area's camera coordinates onto the tissue now.
  const Eigen::Isometry3d M = *f.X_now * f.X_built->inverse();
  auto moved = std::make_shared<SafetyArea>(*f.built);
  try {
    if (f.built->X_WA) {
      // Following the camera too: the built volume is in W (placed by its frame's camera,
      // X_WA); the tissue's motion in W is X_WC,now M X_WA⁻¹, and the moved area's points are
      // in the latest frame's camera, which becomes its X_WA.
      if (!f.X_WC_now) return f.built;  // no camera pose with the latest fit: as built
      const Eigen::Isometry3d M_W = *f.X_WC_now * M * f.built->X_WA->inverse();
      moved->volume = std::make_shared<const PlacedVolume>(f.built->volume, M_W, f.velocity);
      moved->X_WA = f.X_WC_now;
    } else {
      moved->volume = std::make_shared<const PlacedVolume>(f.built->volume, M, f.velocity);
    }
  } catch (const InputError&) {
    return f.built;  // not a rigid motion (FitRigidMotion gives one): the area as built
  }
  for (Eigen::Vector3d& p : moved->points_C) p = M * p;
  for (Eigen::Vector3d& p : moved->lasso_C) p = M * p;
  moved->lasso_px = lasso.vertices();
  return moved;
}

void LiveConsole::LatencyRing::Add(double seconds) {
  if (s.size() < kLatencyWindow) {
    s.push_back(seconds);
  } else {
    s[count % kLatencyWindow] = seconds;
  }
  ++count;
}

LiveConsole::Latency LiveConsole::LatencyRing::Stats() const {
  Latency out;
  out.count = count;
  if (s.empty()) return out;
  std::vector<double> sorted = s;
  std::sort(sorted.begin(), sorted.end());
  auto at = [&](double q) {
    return sorted[std::min(sorted.size() - 1,
                           static_cast<std::size_t>(q * static_cast<double>(sorted.size())))];
  };
  out.p50_s = at(0.5);
  out.p95_s = at(0.95);
  out.max_s = sorted.back();
  return out;
}

LiveConsole::FollowLatency LiveConsole::FollowLatencyStats() const {
  const std::lock_guard<std::mutex> follow(follow_mutex_);
  return {moved_latency_.Stats(), rebuilt_latency_.Stats(), live_latency_.Stats()};
}

void LiveConsole::Follow(const std::shared_ptr<const CloudFrame>& frame) {
  // Following the camera too, a frame without a fresh camera pose cannot be placed in W: it is
  // skipped (the areas hold; the loop gives no force without a fresh camera pose anyway).
  if (config_.console.track_camera && !frame->X_WC) return;
  std::vector<AreaRefresh> refresh = FindFollowed(*frame);
  if (refresh.empty()) return;
  // The job's own lasso is unused (a refresh carries one per area). Following the camera, the
  // rebuilt areas are placed by the frame's camera pose.
  AreaJob job{0, refresh.front().lasso, frame, frame->X_WC, std::move(refresh)};
  outputs_->Build(std::move(job));
}

std::vector<AreaRefresh> LiveConsole::FindFollowed(const CloudFrame& frame) {
  const double t = frame.time_s;
  // Held throughout, so that the builder (RefreshAreas) cannot swap an area between the
  // session's list read here and its use below. The trackers run without the console's lock.
  const std::lock_guard<std::mutex> follow(follow_mutex_);
  std::vector<const SafetyArea*> areas;
  bool drawing = false;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    now_s_ = std::max(now_s_, t);
    for (const auto& a : session_.areas()) areas.push_back(a.get());
    drawing = session_.drawing();
  }
  std::vector<AreaRefresh> refresh;
  struct Lost {
    const SafetyArea* area;
    std::string why;
    bool drop;
    bool unbuilt;  // found, but not rebuilt for the hold
  };
  std::vector<Lost> lost;
  std::vector<const SafetyArea*> found;
  struct LostNow {
    const SafetyArea* area;
    double seen_s;
  };
  std::vector<LostNow> lost_now;  // every area not found in this frame and still held
  struct MovedArea {
    Followed* f;
    std::shared_ptr<const SafetyArea> shown;
  };
  std::vector<MovedArea> moved;  // found, and moved by the tissue's rigid motion
  // Areas cleared meanwhile (a pedal, a new area replacing it) are no longer followed.
  std::erase_if(followed_, [&](const Followed& f) {
    return std::find(areas.begin(), areas.end(), f.area.get()) == areas.end();
  });
  for (Followed& f : followed_) {
    const TrackStatus& s = f.tracker->Update(frame.grey);
    if (s.tracked) {
      f.seen_s = t;
      if (f.lost) found.push_back(f.area.get());
      f.lost = false;
      // Found, but its rebuilds keep failing (no valid depth there now): the volume the loop
      // holds is as old as its last build, and is trusted no longer than a lost one.
      if (!f.refusal.empty() && t - f.built_s > config_.follow_hold_s) {
        lost.push_back({f.area.get(), f.refusal, true, true});
        continue;
      }
      if (drawing) continue;
      const std::optional<Eigen::Isometry3d> X = MoveRigidly(f, frame);
      if (X) moved.push_back({&f, Moved(f, f.tracker->lasso())});
      refresh.push_back({f.key, f.tracker->lasso(), X});
      continue;
    }
    const bool drop = t - f.seen_s > config_.follow_hold_s;
    if (drop || !f.lost) lost.push_back({f.area.get(), s.reason, drop, false});
    if (!drop) lost_now.push_back({f.area.get(), f.seen_s});
    f.lost = true;
  }
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    std::ostringstream hold;
    hold << config_.follow_hold_s;
    for (const Lost& l : lost) {
      const std::size_t k = session_.AreaNumber(l.area);
      if (k == 0) continue;
      const std::string which = "safety area " + std::to_string(k);
      if (l.drop) {
        fade_next_ = true;
        session_.DropArea(l.area, which + (l.unbuilt ? " not rebuilt" : " lost") +
                                      " for more than " + hold.str() + " s (" + l.why +
                                      "): cleared, its force fades out; draw it again");
      } else {
        session_.Note(which + " lost (" + l.why + "): its last volume holds for at most " +
                      hold.str() + " s");
      }
    }
    // The overlay's warning: every area lost now (the hold counts from when it was last found).
    follow_warning_.clear();
    for (const LostNow& f : lost_now) {
      const std::size_t k = session_.AreaNumber(f.area);
      if (k == 0) continue;
      std::ostringstream w;
      w.precision(1);
      w << std::fixed << (follow_warning_.empty() ? "" : "; ") << "safety area " << k
        << " lost: its volume holds " << std::max(0.0, config_.follow_hold_s - (t - f.seen_s))
        << " s more";
      follow_warning_ += w.str();
    }
    for (const SafetyArea* a : found) {
      if (const std::size_t k = session_.AreaNumber(a))
        session_.Note("safety area " + std::to_string(k) + " found again");
    }
    bool handed_over = false;
    for (const MovedArea& m : moved) {
      if (session_.ReplaceArea(m.f->area.get(), m.shown)) {
        m.f->area = m.shown;
        handed_over = true;
      }
    }
    AfterSessionCall();
    if (handed_over) TimeHandOver(frame, &moved_latency_);
  }
  return refresh;
}

std::optional<std::string> LiveConsole::ToolFaultWords() const {
  std::string words;
  std::size_t faulted = 0;
  for (const auto& arm : arms_) {
    if (arm->fault == PoseFault::kOk) continue;
    ++faulted;
    const std::string why =
        arm->fault == PoseFault::kCameraStale
            ? DescribePoseFault(arm->fault, config_.sources.camera_pose,
                                config_.console.max_camera_pose_age_s)
            : DescribePoseFault(arm->fault, arm->tool_source, config_.pose_max_age_s);
    if (!words.empty()) words += "; ";
    words += arms_.size() > 1 ? arm->label + " has zero force: " + why : why;
  }
  if (faulted == 0) return std::nullopt;
  if (faulted < arms_.size()) words += " (the other pair's force goes on)";
  return words;
}

Eigen::Vector3d LiveConsole::OnForce(double /*t*/, const ForceSample& sample) {
  if (sample.arm >= arms_.size()) return Eigen::Vector3d::Zero();
  Arm& arm = *arms_[sample.arm];
  // The verdict is compared every tick; its words are written, and the lock taken, only when
  // it changes.
  if (sample.fault != arm.fault) {
    arm.fault = sample.fault;
    const std::optional<std::string> why = ToolFaultWords();
    const std::lock_guard<std::mutex> lock(mutex_);
    session_.SetToolFault(why);
    AfterSessionCall();
  }
  return arm.R_MC * sample.f_C.eigen();
}

LiveConsole::MasterWrench LiveConsole::CommandMaster(double t, const ForceSample& sample) {
  MasterWrench out;
  if (sample.arm >= arms_.size()) return out;
  const Eigen::Vector3d f_M = OnForce(t, sample);
  out.send = arms_[sample.arm]->gate.Decide(sample, MasterReady(sample.arm));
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

void LiveConsole::OnMasterState(double /*t*/, std::string_view state, bool homed, std::size_t arm) {
  if (arm >= arms_.size()) return;
  Arm& a = *arms_[arm];
  const std::lock_guard<std::mutex> lock(mutex_);
  if (state == a.master_state && homed == a.master_homed) return;
  a.master_state = std::string(state);
  a.master_homed = homed;
  a.master_enabled.store(state == "ENABLED" && homed, std::memory_order_relaxed);
  MasterChanged();
}

void LiveConsole::OnTeleopFollowing(double /*t*/, bool following, std::size_t arm) {
  if (arm >= arms_.size()) return;
  Arm& a = *arms_[arm];
  const std::lock_guard<std::mutex> lock(mutex_);
  if (following == a.following.load(std::memory_order_relaxed)) return;
  a.following.store(following, std::memory_order_relaxed);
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
  std::string words;
  std::size_t unready = 0;
  for (const auto& arm : arms_) {
    std::string why;
    if (!arm->master_enabled.load(std::memory_order_relaxed)) {
      why = arm->master_state_source + ": " + arm->master_state +
            (arm->master_homed ? "" : ", not homed");
    } else if (!arm->following.load(std::memory_order_relaxed)) {
      why = arm->following_source + ": not following";
    } else {
      continue;
    }
    ++unready;
    if (!words.empty()) words += "; ";
    words += arms_.size() > 1 ? arm->label + " gets no force: " + why : why;
  }
  if (unready > 0 && unready < arms_.size()) words += " (the other pair's force goes on)";
  session_.SetMasterFault(unready == 0 ? std::nullopt : std::optional<std::string>(words));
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
    s.pointer_arm = pointer_arm_;
    s.pointer_px = pointer->pixel();
    s.stroke_px = pointer->stroke();
  }
  s.warning = follow_warning_;
  return s;
}

}  // namespace keepout
