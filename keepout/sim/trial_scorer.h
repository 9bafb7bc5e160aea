#pragma once

#include <limits>

#include <Eigen/Core>

#include "keepout/common/modality.h"
#include "keepout/sim/nephrectomy_trial.h"
#include "keepout/sim/trial_metrics.h"

namespace keepout {

/// The study's metrics of one trial done by a person, from the tool's tip as it moves (thesis
/// §4.2): collisions with the arteries (CollisionCounter), the cut around the tumour
/// (CutTracker) and the healthy tissue it removes, and whether the task is done. A person's trial
/// at a desk (DeskTrial) and at a dVRK console (keepout_node's task mode) are both scored here,
/// with the simulated surgeon's metric code. Still tissue. Not thread-safe.
class TrialScorer {
 public:
  /// `task` must outlive the scorer. @throws InputError for a bad configuration.
  TrialScorer(const NephrectomyTask& task, Modality modality, const TrialConfig& config);

  /// The task's clock starts at time t (constrained: once the area is armed).
  void Start(double t);
  bool running() const { return running_; }
  /// One step at time t (non-decreasing): the tool's tip in the camera frame, whether the
  /// gripper is closed for cutting (closed, and the master is not the pointer), and the force on
  /// the tool then with the jaws' distance to the safety volume (+inf: none). Before Start only
  /// the tool's clearance is kept; once finished, nothing changes.
  void Update(double t, const Eigen::Vector3d& tool_C, bool gripper_closed,
              const Eigen::Vector3d& f_C = Eigen::Vector3d::Zero(),
              double volume_distance_m = std::numeric_limits<double>::infinity());
  /// The cut encloses the tumour (completed) or the clock passed the time limit.
  bool finished() const { return finished_; }
  bool completed() const { return completed_; }
  /// The task's clock at time t (0 before Start; it stops when the trial finishes).
  double task_time_s(double t) const;

  /// The trial's row at time t (complete once finished): task_time_s is the clock's, or the
  /// time limit when the task did not complete. The drawing's fields are the caller's
  /// (SetDrawing).
  TrialResult Result(double t, int participant, int repetition) const;
  /// Constrained: how long drawing the area took and how many points its volume has.
  void SetDrawing(double drawing_time_s, std::size_t volume_points);

  // What the panel and the overlay show.
  int collisions(double t) const;
  double collision_time_s(double t) const;
  double coverage() const;  ///< the share of directions round the tumour cut so far, [0, 1]
  double healthy_removed_pct() const { return cut_.healthy_removed_pct(); }
  double clearance_m() const { return clearance_m_; }  ///< the jaws to the nearest artery
  bool cutting() const { return cutting_; }
  bool colliding() const { return colliding_; }
  /// The samples every config.trajectory_period_s while the clock runs, and the cut line.
  const TrialRecording& recording() const { return rec_; }
  TrialRecording& recording() { return rec_; }

 private:
  CollisionCounter Closed(double t) const;
  const NephrectomyTask& task_;
  TrialConfig config_;
  CutTracker cut_;
  CollisionCounter collisions_;
  TrialResult result_;
  TrialRecording rec_;
  bool running_ = false, finished_ = false, completed_ = false;
  double start_s_ = 0, end_s_ = 0;
  double next_sample_ = 0;
  double clearance_m_ = 0;
  bool cutting_ = false, colliding_ = false, was_cutting_ = false;
};

}  // namespace keepout
