#include "keepout/sim/desk_trial.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

HapticConfig DeskHaptics(const TrialConfig& config) {
  HapticConfig haptics = config.haptics;
  haptics.tool.jaw_length_m = config.jaw_length_m;
  haptics.tool.radius_m = config.tool_radius_m;
  return haptics;
}

ConsoleConfig DeskConsole(const NephrectomyTask& task, const TrialConfig& config) {
  ConsoleConfig console;
  console.pointer.workspace = MasterWorkspace::RightMtm();
  console.pointer.image_width = task.rig().left.width;
  console.pointer.image_height = task.rig().left.height;
  console.build_threads = 1;
  console.solid.thickness_m = config.haptics.law.thickness_m;
  console.solid.pixel_step = config.pixel_step;
  return console;
}

// The visible surface's point at a pixel of the left image (the endoscope's exact depth), or
// none where the pixel shows no surface.
std::optional<Eigen::Vector3d> SurfaceAt(const NephrectomyTask& task, const Eigen::Vector2d& px) {
  const PointCloud& cloud = task.left().cloud;
  const int u = static_cast<int>(std::lround(px.x()));
  const int v = static_cast<int>(std::lround(px.y()));
  if (u < 0 || v < 0 || u >= static_cast<int>(cloud.width) || v >= static_cast<int>(cloud.height)) {
    return std::nullopt;
  }
  const Eigen::Vector3f p =
      cloud.points[static_cast<std::size_t>(v) * cloud.width + static_cast<std::size_t>(u)];
  if (!p.allFinite()) return std::nullopt;
  return p.cast<double>();
}

}  // namespace

void DeskConfig::Validate() const {
  RequireAbove("desk.hover_m", hover_m, 0);
  RequireAtLeast("desk.press_m", press_m, 0);
  RequireAtLeast("desk.notch_m", notch_m, 0);
  RequireAbove("desk.max_press_m", max_press_m, 0);
  RequireAtLeast("desk.hand_lag_s", hand_lag_s, 0);
}

Eigen::Vector3d DeskTrial::MasterForPixel(const PointerConfig& pointer,
                                          const Eigen::Vector2d& pixel) {
  // NormalisedToPixel inverted, then MasterWorkspace::Normalise inverted.
  double nx = 2.0 * pixel.x() / (pointer.image_width - 1) - 1.0;
  double ny = 2.0 * pixel.y() / (pointer.image_height - 1) - 1.0;
  if (pointer.x_left) nx = -nx;
  if (pointer.y_up) ny = -ny;
  const MasterWorkspace& w = pointer.workspace;
  return {w.x_min_m + 0.5 * (nx + 1.0) * (w.x_max_m - w.x_min_m),
          w.y_min_m + 0.5 * (ny + 1.0) * (w.y_max_m - w.y_min_m), 0.0};
}

DeskTrial::DeskTrial(const NephrectomyTask& task, Modality modality, const TrialConfig& config,
                     const DeskConfig& desk)
    : task_(task),
      modality_(modality),
      config_(config),
      desk_(desk),
      console_config_(DeskConsole(task, config)),
      hand_(config.surgeon, task.scene().site_C - desk.hover_m * task.scene().normal_C),
      controller_(DeskHaptics(config)),
      scorer_(task, modality, config) {
  desk_.Validate();
  if (config_.motion.moving()) {
    throw InputError("the desk trial takes still tissue only (no --breathing or --bulge)");
  }
  aim_C_ = aim_smooth_C_ = aim_prev_C_ = teleop_tool_C_ = tool_C_ = hand_.tool_C();
  last_range_m_ = aim_C_.norm();
  if (modality == Modality::kConstrained) {
    session_ = std::make_unique<ConsoleSession>(console_config_);
    auto frame = std::make_shared<CloudFrame>();
    frame->camera = task_.rig().left;
    const PointCloud* cloud = &task_.area_cloud();
    frame->deferred = [cloud] { return *cloud; };
    frame_ = std::move(frame);
  } else {
    scorer_.Start(t_);
  }
}

void DeskTrial::Press(DeskKey key) { keys_.push_back(key); }

void DeskTrial::Aim(const DeskControls& controls) {
  const Eigen::Vector2d cursor =
      controls.cursor_px.allFinite() ? controls.cursor_px : last_cursor_px_;
  if (!have_cursor_) {
    last_cursor_px_ = cursor;
    have_cursor_ = true;
  }
  // The clutch parts the hand from the tool: the cursor moves on, the tool holds, and the two
  // stay that far apart afterwards (as a master repositioned with the clutch). In pointer mode
  // the tool holds too, but the cursor was the pointer: after it the tool goes back under the
  // cursor (through the hand's lag, lifted), as a mouse user expects.
  if (controls.clutch) tool_offset_px_ += cursor - last_cursor_px_;
  last_cursor_px_ = cursor;
  if (controls.clutch || (session_ && session_->drawing())) return;  // the master holds
  const CameraModel& camera = task_.rig().left;
  const Eigen::Vector2d px = (cursor - tool_offset_px_)
                                 .cwiseMax(Eigen::Vector2d::Zero())
                                 .cwiseMin(Eigen::Vector2d(camera.width - 1, camera.height - 1));
  Eigen::Vector3d surface;
  if (const std::optional<Eigen::Vector3d> seen = SurfaceAt(task_, px)) {
    surface = *seen;
    last_range_m_ = surface.norm();
  } else {
    // No surface under the cursor: the hand keeps the depth it had.
    const std::optional<Eigen::Vector3d> ray = camera.Unproject(px);
    if (!ray) return;
    surface = last_range_m_ * ray->normalized();
  }
  const Eigen::Vector3d along = surface.normalized();  // into the scene
  const double depth = controls.button
                           ? std::clamp(desk_.press_m + desk_.notch_m * controls.wheel_notches,
                                        -desk_.hover_m, desk_.max_press_m)
                           : -desk_.hover_m;
  aim_C_ = surface + depth * along;
}

void DeskTrial::Tick(const DeskControls& controls) {
  if (scorer_.finished()) return;
  t_ += config_.tick_s;
  const Eigen::Vector2d cursor =
      controls.cursor_px.allFinite() ? controls.cursor_px : last_cursor_px_;
  Console(MasterForPixel(console_config_.pointer, cursor), controls.button ? 0.0 : 1.0,
          controls.clutch);

  // The hand aims, through its lag; the loop's tick; the master moves.
  const double dt = config_.tick_s;
  Aim(controls);
  const double a = desk_.hand_lag_s > 0 ? 1.0 - std::exp(-dt / desk_.hand_lag_s) : 1.0;
  aim_smooth_C_ += a * (aim_C_ - aim_smooth_C_);
  const Eigen::Vector3d aim_velocity = (aim_smooth_C_ - aim_prev_C_) / dt;
  aim_prev_C_ = aim_smooth_C_;
  const Eigen::Vector3d tool = hand_.tool_C();
  Loop(tool, Eigen::Vector3d(config_.surgeon.motion_scale * hand_.master()));
  hand_.Step(aim_smooth_C_, aim_velocity, out_.f_C, dt);
  Scene(tool, controls.button);
}

void DeskTrial::TickMaster(const MasterSample& master) {
  if (scorer_.finished()) return;
  t_ += config_.tick_s;
  const bool finite = master.p_M.allFinite() && std::isfinite(master.gripper_rad);
  Console(finite ? master.p_M : last_p_M_, finite ? master.gripper_rad : 1.0, master.clutch);
  // The teleoperation (dVRK-style): the tool moves by the master's motion, scaled and rotated
  // into the camera frame, from where both were when it last engaged. The clutch and pointer
  // mode disengage it: the tool holds, and it engages again from there.
  const bool engaged = finite && !master.clutch && !(session_ && session_->drawing());
  if (engaged && !engaged_) {
    anchor_M_ = master.p_M;
    anchor_tool_C_ = teleop_tool_C_;
  }
  engaged_ = engaged;
  if (engaged) {
    teleop_tool_C_ =
        anchor_tool_C_ + config_.surgeon.motion_scale * (desk_.R_CM * (master.p_M - anchor_M_));
  }
  if (finite) last_p_M_ = master.p_M;
  const Eigen::Vector3d tool = teleop_tool_C_;
  // The master's port in the tool's units, for the passivity observer (ToolSample::p_CM).
  Loop(tool, Eigen::Vector3d(config_.surgeon.motion_scale * (desk_.R_CM * last_p_M_)));
  Scene(tool, finite && master.gripper_rad < console_config_.pointer.close_below_rad);
}

void DeskTrial::Console(const Eigen::Vector3d& p_M, double gripper_rad, bool clutch) {
  // The console: pointer mode, the lasso, the area.
  if (session_) {
    for (; next_frame_ <= t_; next_frame_ += 1.0 / 30) {  // the endoscope at 30 Hz
      auto frame = std::make_shared<CloudFrame>(*frame_);
      frame->time_s = t_;
      frame_ = frame;
      session_->OnCloud(std::move(frame));
    }
    for (const DeskKey key : keys_) {
      if (key == DeskKey::kPointer) session_->OnPedal(Pedal::kPointer, PedalEvent::kTapped, t_);
      if (key == DeskKey::kClear) {
        const std::vector<std::shared_ptr<const SafetyArea>> areas = session_->areas();
        for (const auto& area : areas) session_->DropArea(area.get(), "cleared (C)");
      }
    }
    session_->OnClutch(clutch);
    session_->OnGripper(gripper_rad);
    if (std::optional<AreaJob> job = session_->OnMaster(t_, p_M)) {
      AreaOutcome outcome =
          BuildSafetyArea(*job, console_config_.build_threads, console_config_.solid);
      scorer_.recording().lasso = job->lasso;
      session_->OnAreaOutcome(job->id, std::move(outcome));
    }
    volume_ = session_->volume();
    if (!scorer_.running() && !scorer_.finished() && session_->state() == ConsoleState::kArmed) {
      const std::shared_ptr<const SafetyArea> area = session_->area();
      scorer_.recording().selected = area->selected;
      scorer_.SetDrawing(t_, area->selected.size());
      scorer_.Start(t_);
    }
  } else if (std::find(keys_.begin(), keys_.end(), DeskKey::kPointer) != keys_.end()) {
    note_ = "an unconstrained trial has no safety area: P does nothing";
  }
  keys_.clear();
}

void DeskTrial::Loop(const Eigen::Vector3d& tool, const Eigen::Vector3d& port_C) {
  const double stamp = 1.0 + t_;
  const ToolSample pose{.stamp_s = stamp,
                        .p_CT = tool,
                        .has_master = true,
                        .p_CM = port_C,
                        .has_axis = true,
                        .axis_C = NephrectomyTask::JawAxis(tool)};
  out_ = controller_.Step(stamp, pose, volume_.get());
  if (!config_.force) out_.f_C.setZero();
}

void DeskTrial::Scene(const Eigen::Vector3d& tool, bool gripper_closed) {
  tool_C_ = tool;
  scorer_.Update(t_, tool, gripper_closed && !(session_ && session_->drawing()), out_.f_C,
                 out_.d_m);
}

TrialResult DeskTrial::Result(int participant, int repetition) const {
  return scorer_.Result(t_, participant, repetition);
}

ConsoleState DeskTrial::state() const { return session_ ? session_->state() : ConsoleState::kIdle; }

std::string DeskTrial::reason() const {
  if (session_) return session_->reason();
  return note_.empty() ? "unconstrained: no safety area" : note_;
}

std::string DeskTrial::hint() const {
  if (scorer_.finished()) {
    return scorer_.completed() ? "done: the tumour is cut out (R: again, Esc: quit)"
                               : "time is up (R: again, Esc: quit)";
  } else if (!scorer_.running()) {
    return session_ && session_->drawing()
               ? "hold the left button to draw around the arteries, release to close it (P: leave)"
               : "draw the safety area first: press P";
  } else {
    return "hold the left button on the kidney to cut around the tumour";
  }
}

DeskView DeskTrial::View() const {
  DeskView view;
  view.time_s = t_;
  view.task_running = scorer_.running();
  view.task_time_s = scorer_.task_time_s(t_);
  view.finished = scorer_.finished();
  view.force_C = out_.f_C;
  view.force_N = out_.f_C.norm();
  view.distance_m = volume_ ? out_.d_m : kInf;
  view.artery_clearance_m = scorer_.clearance_m();
  view.collisions = scorer_.collisions(t_);
  view.collision_time_s = scorer_.collision_time_s(t_);
  view.coverage = scorer_.coverage();
  view.healthy_removed_pct = scorer_.healthy_removed_pct();
  view.cutting = scorer_.cutting();
  view.colliding = scorer_.colliding();

  ArOverlay& o = view.overlay;
  o.has_tool = true;
  o.tool_C = tool_C_;
  o.shaft_direction_C = NephrectomyTask::JawAxis(o.tool_C);
  o.tool_in_contact = scorer_.cutting();
  o.cut_C = scorer_.recording().cut_C;
  o.cut_breaks = scorer_.recording().cut_breaks;
  o.proximity_m = view.distance_m;
  view.state = state();
  view.reason = reason();
  if (session_) {
    for (const auto& area : session_->areas()) {
      o.region_C.insert(o.region_C.end(), area->points_C.begin(), area->points_C.end());
      o.outlines_C.push_back(area->lasso_C);
    }
    if (const LassoPointer* pointer = session_->pointer()) {
      const PointCloud& cloud = task_.left().cloud;
      o.has_pointer = true;
      const std::vector<Eigen::Vector3d> lifted =
          LiftOntoCloud(cloud, task_.rig().left, {pointer->pixel()});
      if (!lifted.empty()) o.pointer_C = lifted.front();
      if (!pointer->stroke().empty()) {
        o.stroke_C = LiftOntoCloud(cloud, task_.rig().left, pointer->stroke());
      }
    }
  }
  view.hint = hint();
  return view;
}

}  // namespace keepout
