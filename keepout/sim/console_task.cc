#include "keepout/sim/console_task.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {

void ConsoleTaskConfig::Validate() const {
  trial.Validate();
  RequireAbove("motion_scale", motion_scale, 0);
  RequireAtLeast("start_motion_m", start_motion_m, 0);
  if (!R_CM.allFinite() || !(R_CM * R_CM.transpose()).isIdentity(1e-6) ||
      std::abs(R_CM.determinant() - 1) > 1e-6)
    throw InputError("R_CM: must be a rotation");
}

ConsoleTask::ConsoleTask(std::shared_ptr<const NephrectomyTask> task,
                         const ConsoleTaskConfig& config)
    : task_((task ? void() : throw InputError("ConsoleTask: no scene"), std::move(task))),
      config_((config.Validate(), config)),
      scorer_(*task_, config.modality, config.trial) {
  const StereoRig& rig = task_->rig();
  right_camera_ = rig.right;
  Eigen::Matrix<double, 3, 4> P = Eigen::Matrix<double, 3, 4>::Zero();
  P.leftCols<3>() = rig.right.K();
  P.col(3) = rig.right.K() * rig.T;
  right_camera_.projection = P;
  // The tool starts where the simulated surgeon's does: above the site, 2 mm off the tissue.
  tool_C_ = anchor_tool_C_ = task_->scene().site_C - 0.002 * task_->scene().normal_C;
}

Eigen::Vector3d ConsoleTask::OnMasterPose(double t, const Eigen::Vector3d& p_M) {
  const std::lock_guard<std::mutex> lock(mutex_);
  t_ = std::max(t_, t);
  const bool finite = p_M.allFinite();
  if (finite && !have_master_) {
    have_master_ = true;
    first_M_ = p_M;
  }
  // The teleoperation: from where the master and the tool were when it last engaged.
  const bool engaged = finite && !clutch_ && !pointing_;
  if (engaged && !engaged_) {
    anchor_M_ = p_M;
    anchor_tool_C_ = tool_C_;
  }
  engaged_ = engaged;
  if (engaged) tool_C_ = anchor_tool_C_ + config_.motion_scale * (config_.R_CM * (p_M - anchor_M_));
  if (config_.modality == Modality::kUnconstrained && finite && !scorer_.running() &&
      (p_M - first_M_).norm() >= config_.start_motion_m)
    scorer_.Start(t_);
  scorer_.Update(t_, tool_C_, gripper_closed_ && !pointing_, f_C_, d_m_);
  return tool_C_;
}

void ConsoleTask::OnGripper(double angle_rad) {
  const std::lock_guard<std::mutex> lock(mutex_);
  gripper_closed_ = std::isfinite(angle_rad) && angle_rad < PointerConfig{}.close_below_rad;
}

void ConsoleTask::OnClutch(bool pressed) {
  const std::lock_guard<std::mutex> lock(mutex_);
  clutch_ = pressed;
}

void ConsoleTask::OnConsoleState(double t, ConsoleState state, const SafetyArea* area) {
  const std::lock_guard<std::mutex> lock(mutex_);
  t_ = std::max(t_, t);
  pointing_ = state == ConsoleState::kDrawing;
  if (config_.modality == Modality::kConstrained && state == ConsoleState::kArmed && area &&
      !scorer_.running() && !scorer_.finished()) {
    scorer_.recording().selected = area->selected;
    scorer_.SetDrawing(t_, area->selected.size());
    scorer_.Start(t_);
  }
}

void ConsoleTask::OnForce(const Eigen::Vector3d& f_C, double d_m) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (f_C.allFinite()) f_C_ = f_C;
  d_m_ = d_m;
}

Eigen::Vector3d ConsoleTask::tool_C() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return tool_C_;
}

void ConsoleTask::Decorate(ArOverlay* overlay) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  overlay->cut_C = scorer_.recording().cut_C;
  overlay->cut_breaks = scorer_.recording().cut_breaks;
  overlay->tool_in_contact = scorer_.cutting();
  overlay->shaft_direction_C = NephrectomyTask::JawAxis(tool_C_);
}

std::optional<TrialResult> ConsoleTask::TakeFinished(double t, int participant, int repetition) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!scorer_.finished() || taken_) return std::nullopt;
  taken_ = true;
  return scorer_.Result(std::max(t_, t), participant, repetition);
}

TrialResult ConsoleTask::Result(double t, int participant, int repetition) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return scorer_.Result(std::max(t_, t), participant, repetition);
}

std::string ConsoleTask::Status(double t) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const double now = std::max(t_, t);
  char line[256];
  const char* modality = ModalityName(config_.modality);
  if (scorer_.finished()) {
    std::snprintf(line, sizeof line,
                  "task (%s): %s: collisions %d (%.2f s), healthy tissue removed %.1f %%, task "
                  "time %.1f s",
                  modality, scorer_.completed() ? "done, the tumour is cut out" : "time is up",
                  scorer_.collisions(now), scorer_.collision_time_s(now),
                  scorer_.healthy_removed_pct(), scorer_.task_time_s(now));
  } else if (scorer_.running()) {
    std::snprintf(line, sizeof line,
                  "task (%s): cutting round the tumour: %.0f %% round, %.1f s, collisions %d",
                  modality, 100 * scorer_.coverage(), scorer_.task_time_s(now),
                  scorer_.collisions(now));
  } else if (config_.modality == Modality::kConstrained) {
    std::snprintf(line, sizeof line,
                  "task (%s): draw the safety area round the arteries first (the pointer pedal, "
                  "the gripper closed to draw); the clock starts when it is armed",
                  modality);
  } else {
    std::snprintf(line, sizeof line,
                  "task (%s): no safety area; the clock starts when the master moves", modality);
  }
  return line;
}

Eigen::Vector3d TumourCutPoint(const NephrectomyTask& task, double theta, double margin_m,
                               double press_m) {
  constexpr double kPi = 3.14159265358979323846;
  int k = static_cast<int>(std::lround(theta * 180 / kPi)) % 360;
  if (k < 0) k += 360;
  const SiteMap& map = task.map();
  const double passage = map.passage[static_cast<std::size_t>(k)];
  const double margin = std::isfinite(passage) ? std::min(margin_m, 0.5 * passage) : margin_m;
  const double r = map.tumour_radius[static_cast<std::size_t>(k)] + margin;
  const Eigen::Vector3d on_plane = task.scene().FromPlane(
      map.tumour_centre + r * Eigen::Vector2d(std::cos(theta), std::sin(theta)));
  const Eigen::Vector2d px = task.rig().left.Project(on_plane);
  const PointCloud& cloud = task.left().cloud;
  const long u = std::lround(px.x()), v = std::lround(px.y());
  if (u < 0 || v < 0 || u >= static_cast<long>(cloud.width) || v >= static_cast<long>(cloud.height))
    throw InputError("TumourCutPoint: the cut leaves the image");
  const Eigen::Vector3d surface =
      cloud.points[static_cast<std::size_t>(v) * cloud.width + static_cast<std::size_t>(u)]
          .cast<double>();
  if (!surface.allFinite()) throw InputError("TumourCutPoint: no surface under the cut");
  return surface + press_m * surface.normalized();
}

double TumourCutHealthyRemovedPct(const NephrectomyTask& task, double margin_m, double press_m) {
  constexpr double kPi = 3.14159265358979323846;
  double area = 0;
  for (int k = 0; k < 360; ++k) {
    const Eigen::Vector2d uv =
        task.scene().ToPlane(TumourCutPoint(task, k * kPi / 180, margin_m, press_m));
    area += 0.5 * (uv - task.map().tumour_centre).squaredNorm() * kPi / 180;
  }
  return (area - task.map().tumour_area_m2) / task.map().tumour_area_m2 * 100;
}

Eigen::Vector3d ArteryPointNearTumour(const NephrectomyTask& task, double press_m) {
  const EndoscopeImage& left = task.left();
  const Eigen::Vector2d centre =
      task.rig().left.Project(task.scene().FromPlane(task.map().tumour_centre));
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d point{0, 0, 0};
  for (int v = 0; v < left.object.rows; ++v) {
    for (int u = 0; u < left.object.cols; ++u) {
      if (left.object.at<std::uint8_t>(v, u) != static_cast<std::uint8_t>(SceneObject::kArtery))
        continue;
      const double d = (Eigen::Vector2d(u, v) - centre).norm();
      const Eigen::Vector3d p =
          left.cloud
              .points[static_cast<std::size_t>(v) * left.cloud.width + static_cast<std::size_t>(u)]
              .cast<double>();
      if (d < best && p.allFinite()) {
        best = d;
        point = p + press_m * p.normalized();
      }
    }
  }
  if (!std::isfinite(best)) throw InputError("ArteryPointNearTumour: no artery in view");
  return point;
}

}  // namespace keepout
