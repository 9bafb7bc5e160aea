#include "keepout/sim/trial_scorer.h"

#include <algorithm>

namespace keepout {

TrialScorer::TrialScorer(const NephrectomyTask& task, Modality modality, const TrialConfig& config)
    : task_(task),
      config_((config.Validate(), config)),
      cut_(task.map().tumour_centre, task.map().tumour_area_m2, &task.map().tumour_radius),
      collisions_(config.collision_debounce_s) {
  result_.modality = modality;
}

void TrialScorer::Start(double t) {
  if (running_ || finished_) return;
  running_ = true;
  start_s_ = t;
}

double TrialScorer::task_time_s(double t) const {
  if (!running_ && !finished_) return 0.0;
  return (finished_ ? end_s_ : t) - start_s_;
}

void TrialScorer::SetDrawing(double drawing_time_s, std::size_t volume_points) {
  result_.drawing_time_s = drawing_time_s;
  result_.volume_points = volume_points;
}

void TrialScorer::Update(double t, const Eigen::Vector3d& tool_C, bool gripper_closed,
                         const Eigen::Vector3d& f_C, double volume_distance_m) {
  if (finished_) return;
  clearance_m_ = task_.ArteryClearance(tool_C, config_);
  colliding_ = clearance_m_ < 0;
  cutting_ = gripper_closed && task_.KidneyDistance(tool_C) <= config_.contact_tolerance_m;
  if (!running_) return;
  const double task_t = t - start_s_;
  collisions_.Update(task_t, colliding_);
  result_.max_penetration_m = std::max(result_.max_penetration_m, -clearance_m_);
  result_.peak_force_N = std::max(result_.peak_force_N, f_C.norm());
  if (cutting_ && !was_cutting_ && !rec_.cut_C.empty())
    rec_.cut_breaks.push_back(rec_.cut_C.size());
  if (cutting_) rec_.cut_C.push_back(tool_C);
  was_cutting_ = cutting_;
  cut_.Update(task_.scene().ToPlane(tool_C), cutting_);
  if (cutting_ && task_.TumourDistance(tool_C) < 0) result_.cut_tumour = true;
  if (task_t >= next_sample_) {
    rec_.samples.push_back(TrialSample{task_t, tool_C, f_C, tool_C, clearance_m_, volume_distance_m,
                                       cutting_, colliding_});
    next_sample_ += config_.trajectory_period_s;
  }
  if (cut_.encloses() || task_t >= config_.time_limit_s) {
    completed_ = cut_.encloses();
    finished_ = true;
    running_ = false;
    end_s_ = t;
  }
}

CollisionCounter TrialScorer::Closed(double t) const {
  CollisionCounter collisions = collisions_;
  collisions.Finish(task_time_s(t));
  return collisions;
}

int TrialScorer::collisions(double t) const { return Closed(t).collisions(); }
double TrialScorer::collision_time_s(double t) const { return Closed(t).total_time_s(); }
double TrialScorer::coverage() const {
  return static_cast<double>(cut_.covered_bins()) / CutTracker::kBins;
}

TrialResult TrialScorer::Result(double t, int participant, int repetition) const {
  TrialResult result = result_;
  result.participant = participant;
  result.repetition = repetition;
  const CollisionCounter collisions = Closed(t);
  result.collisions = collisions.collisions();
  result.collision_time_s = collisions.total_time_s();
  result.healthy_removed_pct = cut_.healthy_removed_pct();
  result.completed = completed_;
  result.task_time_s = completed_ ? task_time_s(t) : config_.time_limit_s;
  return result;
}

}  // namespace keepout
