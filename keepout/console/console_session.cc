#include "keepout/console/console_session.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <utility>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/constraint/placed_volume.h"
#include "keepout/constraint/union_volume.h"
#include "keepout/selection/pnpoly.h"
#include "keepout/selection/select_points.h"

namespace keepout {

const char* ConsoleStateName(ConsoleState state) {
  switch (state) {
    case ConsoleState::kIdle:
      return "idle";
    case ConsoleState::kDrawing:
      return "drawing";
    case ConsoleState::kArmed:
      return "armed";
    case ConsoleState::kFault:
      return "fault";
  }
  return "unknown";
}

void ConsoleConfig::Validate(std::string_view where) const {
  const std::string at(where);
  pointer.Validate(where);
  Require(double_tap_s > 0 && double_tap_s <= 2, at + ".double_tap_s", "in (0, 2] s", double_tap_s);
  Require(long_press_s > 0 && long_press_s <= 10, at + ".long_press_s", "in (0, 10] s",
          long_press_s);
  RequireWithin(at + ".max_areas", max_areas, 1, static_cast<int>(UnionVolume::kMaxParts));
  RequireAbove(at + ".max_cloud_age_s", max_cloud_age_s, 0);
  RequireAbove(at + ".camera_motion_m", camera_motion_m, 0);
  RequireAbove(at + ".camera_motion_deg", camera_motion_rad * 180 / std::numbers::pi, 0);
  RequireAbove(at + ".max_camera_pose_age_s", max_camera_pose_age_s, 0);
  RequireWithin(at + ".build_threads", build_threads, 1, 64);
  solid.Validate();
}

std::vector<Eigen::Vector3d> LiftOntoCloud(const PointCloud& cloud, const CameraModel& camera,
                                           const std::vector<Eigen::Vector2d>& pixels) {
  // The fallback depth: the median of up to ~4096 valid points spread over the cloud.
  std::vector<double> z;
  const std::size_t stride = std::max<std::size_t>(1, cloud.size() / 4096);
  for (std::size_t i = 0; i < cloud.size(); i += stride)
    if (IsValidCameraPoint(cloud.points[i])) z.push_back(cloud.points[i].z());
  double fallback_z = NAN;
  if (!z.empty()) {
    std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
    fallback_z = z[z.size() / 2];
  }
  std::vector<Eigen::Vector3d> lifted;
  lifted.reserve(pixels.size());
  for (const Eigen::Vector2d& px : pixels) {
    const long u = std::lround(px.x()), v = std::lround(px.y());
    if (cloud.organized() && u >= 0 && v >= 0 && static_cast<std::size_t>(u) < cloud.width &&
        static_cast<std::size_t>(v) < cloud.height) {
      const Eigen::Vector3f& p =
          cloud.points[static_cast<std::size_t>(v) * cloud.width + static_cast<std::size_t>(u)];
      if (IsValidCameraPoint(p)) {
        lifted.push_back(p.cast<double>());
        continue;
      }
    }
    if (!std::isfinite(fallback_z)) continue;
    if (const auto ray = camera.Unproject(px)) lifted.push_back(*ray * fallback_z);
  }
  return lifted;
}

AreaOutcome BuildSafetyArea(const AreaJob& job, int threads, const KeepOutSolidParams& solid) {
  if (!job.frame) return {nullptr, "no point cloud has arrived yet: check the cloud topic"};
  PointCloud computed;
  const bool deferred = job.frame->cloud.empty() && job.frame->deferred;
  if (deferred) computed = job.frame->deferred();
  const PointCloud& cloud = deferred ? computed : job.frame->cloud;
  const SelectionResult selection =
      SelectPoints(cloud, job.frame->camera, job.lasso, {.threads = threads});
  if (selection.outcome != SelectionOutcome::kSelected) return {nullptr, selection.Describe()};

  auto built = std::make_shared<SafetyArea>();
  SafetyArea& area = *built;
  const bool same_grid = cloud.organized() &&
                         cloud.width == static_cast<std::size_t>(job.frame->camera.width) &&
                         cloud.height == static_cast<std::size_t>(job.frame->camera.height);
  TriangleMesh solid_mesh;
  try {
    solid_mesh = same_grid
                     ? KeepOutSolidMesh(cloud, job.frame->camera, selection.indices, solid)
                     : KeepOutSolidMeshFromPoints(ExtractPoints(cloud, selection.indices).points,
                                                  job.frame->camera, solid);
  } catch (const InputError& e) {
    return {nullptr, e.what()};  // the selected points make no solid (too few, degenerate)
  }
  area.triangles = solid_mesh.triangles.size();
  area.selected = selection.indices;
  area.volume = MakeKeepOutSolid(solid_mesh);
  area.points_C.reserve(selection.indices.size());
  for (const std::uint32_t i : selection.indices)
    area.points_C.push_back(cloud.points[i].cast<double>());

  area.lasso_px = job.lasso.vertices();
  area.lasso_C = LiftOntoCloud(cloud, job.frame->camera, job.lasso.vertices());
  if (job.X_WC) {  // the area follows the camera: the volume lives in the patient frame
    area.X_WA = *job.X_WC;
    area.volume = std::make_shared<const PlacedVolume>(area.volume, *area.X_WA);
  }
  std::ostringstream summary;
  summary << selection.indices.size() << " of " << selection.valid
          << " valid points selected; keep-out solid of " << area.triangles << " triangles, "
          << solid.thickness_m * 1000 << " mm deep";
  if (solid.pixel_step > 1) summary << " (every " << solid.pixel_step << " pixels)";
  if (area.X_WA) summary << "; follows the camera";
  area.summary = summary.str();
  return {std::move(built), {}};
}

ConsoleSession::ConsoleSession(const ConsoleConfig& config) : config_(config) {
  config_.Validate();
}

ConsoleState ConsoleSession::state() const {
  if (drawing()) return ConsoleState::kDrawing;
  if (areas_.empty()) return ConsoleState::kIdle;
  return tool_fault_ || master_fault_ ? ConsoleState::kFault : ConsoleState::kArmed;
}

std::optional<std::string> ConsoleSession::ForceOffReason() const {
  if (tool_fault_) return *tool_fault_ + ": zero force until the pose stream is back";
  if (master_fault_) return *master_fault_ + ": no force is sent until the master can take it";
  return std::nullopt;
}

void ConsoleSession::Changed(std::string reason) {
  reason_ = std::move(reason);
  ++revision_;
}

void ConsoleSession::LeavePointerMode(std::string reason) {
  pointer_.reset();
  pending_job_ = 0;
  if (areas_.size() == 1) reason += "; the previous safety area stays armed";
  if (areas_.size() > 1)
    reason += "; the " + std::to_string(areas_.size()) + " safety areas stay armed";
  Changed(std::move(reason));
}

void ConsoleSession::OnPedal(Pedal pedal, PedalEvent event, double t) {
  const bool held = event == PedalEvent::kPressed;
  switch (pedal) {
    case Pedal::kClutch:
      OnClutch(held);
      return;
    case Pedal::kPointer:
    case Pedal::kCamera: {
      const auto press = pedal == Pedal::kPointer ? &ConsoleSession::OnPointerPedal
                                                  : &ConsoleSession::OnCameraPedal;
      if (event == PedalEvent::kTapped) {
        (this->*press)(true, t);
        (this->*press)(false, t);
      } else {
        (this->*press)(held, t);
      }
      return;
    }
  }
}

void ConsoleSession::OnPointerPedal(bool pressed, double /*t*/) {
  const bool press = pressed && !pointer_pedal_;
  pointer_pedal_ = pressed;
  if (!press) return;
  if (pointer_ || pending_job_ != 0) {
    LeavePointerMode("pointer mode cancelled");
    return;
  }
  if (!cloud_) {  // the pointer maps onto the image: without a camera there is no image yet
    LeavePointerMode(
        "pointer mode needs the camera: no point cloud has arrived yet (check the cloud or "
        "stereo topics)");
    return;
  }
  PointerConfig pointer = config_.pointer;
  pointer.image_width = cloud_->camera.width;
  pointer.image_height = cloud_->camera.height;
  pointer_.emplace(pointer);
  stroke_camera_pose_.reset();
  Changed("pointer mode: close the gripper to draw, open it to close the area");
}

void ConsoleSession::Clear(std::string reason) {
  pointer_.reset();
  pending_job_ = 0;
  areas_.clear();
  AreasChanged();
  area_camera_pose_.reset();
  Changed(std::move(reason));
}

void ConsoleSession::ClearArea(std::size_t i, std::string reason) {
  areas_.erase(areas_.begin() + static_cast<std::ptrdiff_t>(i));
  AreasChanged();
  if (areas_.empty()) {
    area_camera_pose_.reset();
    reason += pointer_ ? "; no safety area is left"
                       : "; no safety area is left: press the pointer pedal to draw one";
  } else {
    reason += "; armed: " + AreasText();
  }
  Changed(std::move(reason));
}

bool ConsoleSession::ReplaceArea(const SafetyArea* old, std::shared_ptr<const SafetyArea> area) {
  if (!area || drawing()) return false;
  for (auto& a : areas_) {
    if (a.get() != old) continue;
    a = std::move(area);
    AreasChanged();
    return true;
  }
  return false;
}

std::size_t ConsoleSession::AreaNumber(const SafetyArea* area) const {
  for (std::size_t i = 0; i < areas_.size(); ++i)
    if (areas_[i].get() == area) return i + 1;
  return 0;
}

void ConsoleSession::DropArea(const SafetyArea* area, std::string reason) {
  if (const std::size_t k = AreaNumber(area)) ClearArea(k - 1, std::move(reason));
}

void ConsoleSession::Note(const std::string& note) {
  if (areas_.empty() || drawing()) return;
  std::string reason = note + "; armed: " + AreasText();
  if (const auto why = ForceOffReason()) reason += ", but " + *why;
  Changed(std::move(reason));
}

void ConsoleSession::AreasChanged() {
  if (areas_.empty()) {
    volume_.reset();
  } else if (areas_.size() == 1) {
    volume_ = areas_.front()->volume;  // one area is its own volume, exactly as it was built
  } else {
    std::vector<std::shared_ptr<const SafetyVolume>> parts;
    for (const auto& area : areas_) parts.push_back(area->volume);
    volume_ = std::make_shared<const UnionVolume>(std::move(parts));
  }
}

std::string ConsoleSession::AreasText() const {
  if (areas_.size() == 1) return areas_.front()->summary;
  std::string text = std::to_string(areas_.size()) + " safety areas:";
  for (std::size_t i = 0; i < areas_.size(); ++i)
    text += " [" + std::to_string(i + 1) + "] " + areas_[i]->summary;
  return text;
}

std::optional<std::size_t> ConsoleSession::PointedArea(double t) const {
  if (!pointer_ || !cloud_) return std::nullopt;
  const Eigen::Vector2d px = pointer_->pixel();
  const auto camera = config_.track_camera ? FreshCameraPose(t) : std::nullopt;
  for (std::size_t k = areas_.size(); k-- > 0;) {  // the newest first, where outlines overlap
    const SafetyArea& area = *areas_[k];
    std::vector<Eigen::Vector2d> outline = area.lasso_px;
    if (area.X_WA && camera) {  // where the current camera sees the outline on the tissue
      const Eigen::Isometry3d X_CA = camera->inverse() * *area.X_WA;
      outline.clear();
      for (const Eigen::Vector3d& p_A : area.lasso_C) {
        const Eigen::Vector3d p_C = X_CA * p_A;
        if (p_C.z() > 0) outline.push_back(cloud_->camera.Project(p_C));
      }
    }
    if (outline.size() >= 3 && PnpolyContains(outline.data(), outline.size(), px.x(), px.y()))
      return k;
  }
  return std::nullopt;
}

void ConsoleSession::OnCloud(std::shared_ptr<const CloudFrame> frame) {
  if (!frame) return;
  cloud_ = std::move(frame);
  cloud_camera_pose_.reset();
  if (config_.track_camera) cloud_camera_pose_ = FreshCameraPose(cloud_->time_s);
}

void ConsoleSession::OnCameraPedal(bool pressed, double t) {
  const bool press = pressed && !camera_pedal_;
  const bool release = !pressed && camera_pedal_;
  camera_pedal_ = pressed;
  if (release) {
    // Held long with the camera still: a command, not a camera move.
    const bool still =
        !camera_press_pose_ || !camera_pose_ || !Moved(*camera_press_pose_, *camera_pose_);
    if (t - camera_press_s_ >= config_.long_press_s && still && !areas_.empty()) {
      last_camera_press_s_ = -1e300;
      std::ostringstream why;
      why.precision(1);
      why << std::fixed << "all safety areas cleared (camera pedal held " << t - camera_press_s_
          << " s)";
      Clear(why.str());
    }
    return;
  }
  if (!press) return;
  camera_press_s_ = t;
  camera_press_pose_ = camera_pose_;
  // A press moves the camera. An area that cannot follow it (not followed, or no fresh pose
  // to follow it with) no longer lies on the anatomy.
  const bool lost = config_.track_camera ? !FreshCameraPose(t) : config_.camera_pedal_clears;
  if (lost && (!areas_.empty() || pending_job_ != 0 || pointer_)) {
    last_camera_press_s_ = -1e300;
    Clear(config_.track_camera
              ? "safety area cleared: the camera pedal moves the camera, and no fresh camera pose "
                "(the ECM's measured_cp) arrives to follow it; draw it again once the camera's "
                "pose is back"
              : "safety area cleared: the camera pedal moves the camera, and the area was drawn "
                "for where it was; draw it again once the camera is still");
    return;
  }
  if (t - last_camera_press_s_ <= config_.double_tap_s) {
    last_camera_press_s_ = -1e300;
    if (const auto pointed = PointedArea(t)) {
      ClearArea(*pointed, "safety area " + std::to_string(*pointed + 1) +
                              " cleared (camera pedal double tap, pointing inside it)");
    } else if (areas_.size() > 1 && pending_job_ == 0) {
      ClearArea(areas_.size() - 1, "safety area " + std::to_string(areas_.size()) +
                                       " cleared (camera pedal double tap: the newest)");
    } else {
      Clear("safety area cleared (camera pedal double tap)");
    }
    return;
  }
  last_camera_press_s_ = t;
}

std::optional<std::string> ConsoleSession::Moved(const Eigen::Isometry3d& from,
                                                 const Eigen::Isometry3d& to) const {
  const Eigen::Isometry3d moved = from.inverse() * to;
  const double metres = moved.translation().norm();
  const double radians = Eigen::AngleAxisd(moved.linear()).angle();
  if (metres <= config_.camera_motion_m && radians <= config_.camera_motion_rad)
    return std::nullopt;
  std::ostringstream words;
  words.precision(2);
  words << std::fixed << metres * 1e3 << " mm and " << radians * 180 / std::numbers::pi << " deg";
  return words.str();
}

std::optional<Eigen::Isometry3d> ConsoleSession::FreshCameraPose(double t) const {
  if (!camera_pose_ || !(std::abs(t - camera_pose_s_) <= config_.max_camera_pose_age_s)) {
    return std::nullopt;
  }
  return camera_pose_;
}

void ConsoleSession::OnCameraPose(double t, const Eigen::Isometry3d& X_WC) {
  if (!X_WC.matrix().allFinite()) return;
  camera_pose_ = X_WC;
  camera_pose_s_ = t;
  if (config_.track_camera) return;  // the area follows: the haptic loop places the tool
  if (areas_.empty() && pending_job_ == 0) return;
  if (!area_camera_pose_) {  // the first pose since the first lasso closed is the reference
    area_camera_pose_ = X_WC;
    return;
  }
  const auto moved = Moved(*area_camera_pose_, X_WC);
  if (!moved) return;
  Clear("safety area cleared: the camera moved " + *moved +
        " since the area was drawn, so it no longer lies on the anatomy; draw it again");
}

std::optional<AreaJob> ConsoleSession::OnMaster(double t, const Eigen::Vector3d& p_M) {
  if (!pointer_) return std::nullopt;
  const PointerUpdate update = pointer_->Update({t, p_M, gripper_rad_, clutch_});
  switch (update.event) {
    case PointerEvent::kStrokeStarted:
      stroke_camera_pose_ = camera_pose_;
      Changed("drawing the safety area");
      return std::nullopt;
    case PointerEvent::kLassoRejected:
      LeavePointerMode("the lasso was rejected: " + update.reason);
      return std::nullopt;
    case PointerEvent::kLassoClosed: {
      pointer_.reset();  // pointer mode needs cloud_, which is never reset to null
      if (t - cloud_->time_s > config_.max_cloud_age_s) {
        std::ostringstream why;
        why << "the lasso closed but the latest point cloud is " << t - cloud_->time_s
            << " s old (limit " << config_.max_cloud_age_s << " s): is the stereo camera running?";
        LeavePointerMode(why.str());
        return std::nullopt;
      }
      if (config_.track_camera) {
        // The area is placed by the camera's pose with its cloud; the lasso's pixels were drawn
        // on the images since the stroke started. All three must be one camera pose.
        const auto now = FreshCameraPose(t);
        if (!now || !cloud_camera_pose_) {
          LeavePointerMode(
              "the lasso closed but no fresh camera pose (the ECM's measured_cp) came with the "
              "cloud, so the area could not follow the camera: check the ECM's pose topic");
          return std::nullopt;
        }
        auto moved = Moved(*cloud_camera_pose_, *now);
        if (!moved && stroke_camera_pose_) moved = Moved(*stroke_camera_pose_, *now);
        if (moved) {
          LeavePointerMode("the lasso was refused: the camera moved " + *moved +
                           " while it was drawn; hold the camera still and draw again");
          return std::nullopt;
        }
      }
      if (config_.max_areas > 1 && areas_.size() >= static_cast<std::size_t>(config_.max_areas)) {
        LeavePointerMode("the lasso was refused: " + std::to_string(areas_.size()) +
                         " safety areas are armed, the most there may be (pointer.max_areas); "
                         "double-tap the camera pedal while pointing inside one to clear it");
        return std::nullopt;
      }
      pending_job_ = next_job_++;
      // Where the camera was when the first area was drawn (nullopt: the next pose); every
      // area of a camera that is not followed is drawn from there.
      if (areas_.empty() || config_.max_areas == 1) area_camera_pose_ = camera_pose_;
      Changed("building the safety area");
      return AreaJob{pending_job_, *update.lasso, cloud_, cloud_camera_pose_, {}};
    }
    case PointerEvent::kNone:
    case PointerEvent::kSampleIgnored:
      break;
  }
  return std::nullopt;
}

void ConsoleSession::OnAreaBuilt(std::uint64_t job_id, std::shared_ptr<const SafetyArea> area) {
  if (job_id != pending_job_ || !area) return;
  pending_job_ = 0;
  if (config_.max_areas == 1) areas_.clear();
  areas_.push_back(std::move(area));
  AreasChanged();
  const std::string which =
      areas_.size() == 1 ? "safety area" : "safety area " + std::to_string(areas_.size());
  if (const auto why = ForceOffReason())
    Changed(which + " built (" + AreasText() + "), but " + *why);
  else
    Changed(which + " armed: " + AreasText());
}

void ConsoleSession::OnAreaFailed(std::uint64_t job_id, const std::string& reason) {
  if (job_id != pending_job_) return;
  LeavePointerMode("no safety area could be built: " + reason);
}

void ConsoleSession::OnAreaOutcome(std::uint64_t job_id, AreaOutcome outcome) {
  if (outcome.area) {
    OnAreaBuilt(job_id, std::move(outcome.area));
  } else {
    OnAreaFailed(job_id, outcome.refusal);
  }
}

void ConsoleSession::SetFault(std::optional<std::string>* slot,
                              const std::optional<std::string>& reason, const char* cleared) {
  if (reason == *slot) return;
  const bool mattered = !areas_.empty() && !drawing();
  *slot = reason;
  if (!mattered) return;
  if (const auto why = ForceOffReason())
    Changed(*why);
  else
    Changed(std::string(cleared) + ": " + AreasText());  // the state names what is armed
}

void ConsoleSession::SetToolFault(const std::optional<std::string>& reason) {
  SetFault(&tool_fault_, reason, "pose stream back: safety area armed");
}

void ConsoleSession::SetMasterFault(const std::optional<std::string>& reason) {
  SetFault(&master_fault_, reason, "master ready: safety area armed");
}

}  // namespace keepout
