#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "keepout/common/modality.h"
#include "keepout/console/console_session.h"
#include "keepout/render/ar_overlay.h"
#include "keepout/sim/nephrectomy_trial.h"
#include "keepout/sim/trial_scorer.h"

namespace keepout {

/// How a console task is set up (keepout_node's `task:` and `trial:` settings).
struct ConsoleTaskConfig {
  Modality modality = Modality::kConstrained;
  /// The trial's metrics and limits. Its jaw_length_m and tool_radius_m should be the haptic
  /// loop's tool, so that a collision is what the constraint keeps out.
  TrialConfig trial;
  /// The teleoperation: tool motion = motion_scale · R_CM · master motion (dVRK-style; the MTM's
  /// HRSV frame to the camera's, as DeskConfig::R_CM).
  double motion_scale = 0.2;
  Eigen::Matrix3d R_CM = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  /// Unconstrained: the clock starts once the master has moved this far from its first pose (the
  /// person took hold of it). Constrained: it starts when the area is armed.
  double start_motion_m = 0.005;
  /// @throws InputError naming the bad setting.
  void Validate() const;
};

/// The virtual partial nephrectomy at a real console: the thesis's set-up (§4.1, Fig. 4.4), where
/// the dVRK's master drives a virtual tool in a virtual scene. It is keepout_node's task mode,
/// ROS-free: the virtual endoscope stands in for the camera (its cloud and both eyes' images),
/// the virtual PSM for the real one, teleoperated by the master dVRK-style (motion scale, the
/// clutch, pointer mode holding it), and each trial is scored with the study's metrics
/// (TrialScorer). The node feeds its LiveConsole from here as it would from a real camera and
/// PSM, so the haptic loop, the gates and zero-on-stop are the real ones.
///
/// Threads: every method may run on any thread; one mutex, never taken on the haptic loop.
class ConsoleTask {
 public:
  /// @throws InputError for a bad configuration.
  ConsoleTask(std::shared_ptr<const NephrectomyTask> task, const ConsoleTaskConfig& config);

  const NephrectomyTask& task() const { return *task_; }
  Modality modality() const { return config_.modality; }
  /// The virtual endoscope's left and right cameras (rectified), the organised cloud the area is
  /// selected from, and the eyes' images (BGR).
  const CameraModel& left_camera() const { return task_->rig().left; }
  /// The right one's projection carries the baseline (P[3] = fx T.x), as its camera_info would.
  const CameraModel& right_camera() const { return right_camera_; }
  const PointCloud& cloud() const { return task_->area_cloud(); }
  const cv::Mat& image(bool left) const {
    return left ? task_->left().colour : task_->right().colour;
  }

  /// A master pose (its base frame, m) at time t: moves the virtual tool and returns its tip in
  /// the camera frame. The first finite pose engages the teleoperation; the clutch and pointer
  /// mode disengage it (the tool holds) and it engages again from where the master is then. A
  /// non-finite pose holds the tool.
  Eigen::Vector3d OnMasterPose(double t, const Eigen::Vector3d& p_M);
  /// The gripper's opening angle (closed below the pointer's threshold: the tool cuts).
  void OnGripper(double angle_rad);
  void OnClutch(bool pressed);
  /// The console's state: pointer mode holds the tool; the first area armed starts a
  /// constrained trial's clock.
  void OnConsoleState(double t, ConsoleState state, const SafetyArea* area);
  /// The haptic loop's latest force on the tool (camera frame) and the jaws' distance to the
  /// volume: the row's peak force.
  void OnForce(const Eigen::Vector3d& f_C, double d_m);

  /// The tool's tip now (camera frame).
  Eigen::Vector3d tool_C() const;
  /// Adds what the trial shows to an overlay: the cut so far, the tool green while it cuts.
  void Decorate(ArOverlay* overlay) const;
  /// The finished trial's row, once: nullopt before it finishes and after it was taken.
  std::optional<TrialResult> TakeFinished(double t, int participant, int repetition);
  /// One line for the console's state: what to do next, the clock and the metrics so far.
  std::string Status(double t) const;
  /// The trial so far (the same as the row once finished).
  TrialResult Result(double t, int participant, int repetition) const;

 private:
  std::shared_ptr<const NephrectomyTask> task_;
  ConsoleTaskConfig config_;
  CameraModel right_camera_;
  mutable std::mutex mutex_;
  TrialScorer scorer_;
  double t_ = 0;
  bool have_master_ = false, engaged_ = false, clutch_ = false, pointing_ = false;
  bool gripper_closed_ = false, taken_ = false;
  Eigen::Vector3d first_M_{0, 0, 0}, anchor_M_{0, 0, 0}, anchor_tool_C_{0, 0, 0};
  Eigen::Vector3d tool_C_{0, 0, 0};
  Eigen::Vector3d f_C_{0, 0, 0};
  double d_m_ = 0;
};

/// The cut a careful surgeon aims at, for scripts (tests, demos): the point in direction `theta`
/// (rad, in the task plane round the tumour's centre) `margin_m` beyond the tumour's edge, or
/// half the passage to an artery where that is narrower, on the visible surface under its pixel
/// and `press_m` into it along the camera's ray (the camera frame).
Eigen::Vector3d TumourCutPoint(const NephrectomyTask& task, double theta, double margin_m = 0.0012,
                               double press_m = 0.0006);
/// Thesis eq. 4.1 for a cut that follows TumourCutPoint all the way round: ½ Σ r² Δθ over the
/// one-degree directions, r measured in the task plane from the points themselves, against the
/// tumour's area. The closed form a scripted cut's healthy tissue removed is checked against.
double TumourCutHealthyRemovedPct(const NephrectomyTask& task, double margin_m = 0.0012,
                                  double press_m = 0.0006);

/// The visible artery surface nearest the tumour in the left image, `press_m` into it along the
/// camera's ray (camera frame): where a careless cut would hit an artery, for scripts.
/// @throws InputError when no artery is in view.
Eigen::Vector3d ArteryPointNearTumour(const NephrectomyTask& task, double press_m = 0.0005);

}  // namespace keepout
