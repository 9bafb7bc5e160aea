#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "keepout/common/modality.h"
#include "keepout/console/console_session.h"
#include "keepout/haptics/haptic_controller.h"
#include "keepout/render/ar_overlay.h"
#include "keepout/sim/nephrectomy_trial.h"
#include "keepout/sim/simulated_surgeon.h"
#include "keepout/sim/trial_scorer.h"

namespace keepout {

/// What a person's controls at a desk are doing at one moment (the mouse as the master).
struct DeskControls {
  /// The mouse in the endoscope image's pixels. In pointer mode it moves the master over the
  /// workspace the pointer maps (so the pointer goes where the mouse goes, until the clutch or
  /// the image border parts them); in the task it is where the hand aims the tool on the tissue.
  Eigen::Vector2d cursor_px{320, 240};
  int wheel_notches = 0;  ///< the wheel's position: each notch up presses the tool deeper
  bool button = false;    ///< the left button held: the gripper closed (draws, or cuts)
  bool clutch = false;    ///< Space held: the clutch pedal
};

/// The keys a desk trial takes (R and Esc are the front end's: a new trial, or the end).
enum class DeskKey {
  kPointer,  ///< P: the pointer pedal, entering or leaving pointer mode
  kClear,    ///< C: clears the safety areas
};

/// How the mouse becomes the hand.
struct DeskConfig {
  double hover_m = 0.002;   ///< button up: the hand holds the tool this far above what it sees
  double press_m = 0.0006;  ///< button held: this far into it (the simulated surgeon's press)
  double notch_m = 0.0001;  ///< the wheel: each notch up presses this much deeper (down: less)
  double max_press_m = 0.004;
  /// The hand follows the mouse through a first-order lag of this time constant (a mouse
  /// reports at the display's rate, the hand does not jump).
  double hand_lag_s = 0.02;
  /// A real master (TickMaster): the rotation from the MTM's frame to the camera's. The default
  /// takes the dVRK console's HRSV frame (x to the operator's left, y up, z away from the
  /// operator) to the camera's (x right, y down, z into the scene). The motion scale is
  /// TrialConfig::surgeon.motion_scale (0.4).
  Eigen::Matrix3d R_CM = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  /// @throws InputError naming the bad setting.
  void Validate() const;
};

/// What the person sees and the panel shows, after the last tick.
struct DeskView {
  double time_s = 0;          ///< since the trial began
  double task_time_s = 0;     ///< the task's clock (0 until it starts)
  bool task_running = false;  ///< the task's clock runs: drawing is over (constrained)
  bool finished = false;      ///< the cut encloses the tumour, or the time limit passed
  ConsoleState state = ConsoleState::kIdle;
  std::string reason;  ///< the console's (constrained) or the trial's own line
  std::string hint;    ///< what to do next, for the panel
  ArOverlay overlay;   ///< for RenderArOverlay on the left image
  Eigen::Vector3d force_C{0, 0, 0};
  double force_N = 0;
  double distance_m = 0;  ///< the jaws' clearance to the safety volume (+inf: none)
  double artery_clearance_m = 0;
  int collisions = 0;
  double collision_time_s = 0;
  double coverage = 0;  ///< the share of directions around the tumour cut so far, [0, 1]
  double healthy_removed_pct = 0;
  bool cutting = false, colliding = false;
};

/// The virtual partial nephrectomy done by a person (thesis §4.1-4.2, as its volunteers did it),
/// one 1 ms tick at a time, with the same parts the simulated surgeon's trial uses: the console
/// (ConsoleSession: pointer mode, the lasso, BuildSafetyArea), the hand on the master
/// (HandOnMaster, whose aim is the mouse), HapticController at the loop's rate, and the
/// study's metrics (CollisionCounter, CutTracker). Still tissue only.
///
/// Constrained: the person first draws the safety area (P, then the button held to draw and
/// released to close the lasso, then P again); the task's clock starts once an area is armed and
/// pointer mode is left. Unconstrained: the clock starts at once, and P does nothing.
/// The trial's metrics count only while the clock runs; the cut is the tool's path while the
/// button is held and the tip touches the kidney. Everything is a function of the ticks and
/// keys given, so a recorded input replays to the same trial.
class DeskTrial {
 public:
  /// @throws InputError for a bad configuration.
  DeskTrial(const NephrectomyTask& task, Modality modality, const TrialConfig& config = {},
            const DeskConfig& desk = {});

  /// A key, at the time of the next tick (several keys before a tick are taken in order).
  void Press(DeskKey key);
  /// One tick of config.tick_s with the controls as they are. Nothing happens once finished.
  /// A lasso that closes is built here, at once (a few milliseconds).
  void Tick(const DeskControls& controls);
  /// The same tick driven by a real master instead of the mouse (a dVRK console: keepout_node's
  /// task mode): the sample's pose moves the pointer in pointer mode, and otherwise the virtual
  /// tool through the teleoperation (DeskConfig::R_CM and the motion scale, from where the two
  /// were when it last engaged; the clutch holds the tool). The gripper closed below the
  /// pointer's threshold draws, or cuts. The person's hand is real, so there is no hand model:
  /// the force (View().force_C, camera frame) is for the master, as the node sends it. A
  /// non-finite sample holds the tool and the pointer where they were.
  void TickMaster(const MasterSample& master);

  bool finished() const { return scorer_.finished(); }
  double time_s() const { return t_; }
  Modality modality() const { return modality_; }
  /// The trial's row so far (complete once finished): task_time_s is the clock's, or the time
  /// limit when the task did not complete.
  TrialResult Result(int participant, int repetition) const;
  DeskView View() const;
  /// The console's state and reason now (cheap; View() copies the overlay): idle, pointer mode,
  /// armed; unconstrained trials stay idle with the trial's own line.
  ConsoleState state() const;
  std::string reason() const;
  /// The tool's tip after the last tick (cheap; the same as View().overlay.tool_C).
  const Eigen::Vector3d& tool_C() const { return tool_C_; }
  /// What to do next (DeskView::hint).
  std::string hint() const;
  /// The trial's samples every config.trajectory_period_s while the clock runs, and the area.
  const TrialRecording& recording() const { return scorer_.recording(); }

  /// The master position (the MTM base frame, m) that puts the pointer at `pixel` through the
  /// console's workspace map (thesis appendix A.2-A.3, inverted).
  static Eigen::Vector3d MasterForPixel(const PointerConfig& pointer, const Eigen::Vector2d& pixel);

 private:
  void Aim(const DeskControls& controls);
  // A tick's parts: the console (pointer mode, the lasso, the area), the haptic controller, and
  // what happens in the scene (the metrics).
  void Console(const Eigen::Vector3d& p_M, double gripper_rad, bool clutch);
  void Loop(const Eigen::Vector3d& tool, const Eigen::Vector3d& port_C);
  void Scene(const Eigen::Vector3d& tool, bool gripper_closed);

  const NephrectomyTask& task_;
  Modality modality_;
  TrialConfig config_;
  DeskConfig desk_;
  ConsoleConfig console_config_;
  std::unique_ptr<ConsoleSession> session_;  // constrained
  std::shared_ptr<const CloudFrame> frame_;  // the still scene's latest frame
  double next_frame_ = 0;
  std::vector<DeskKey> keys_;  // pressed since the last tick, in order
  double t_ = 0;
  std::string note_;  // the trial's own line (unconstrained, or why a lasso gave no area)

  // The hand and the tool.
  HandOnMaster hand_;
  HapticController controller_;
  Eigen::Vector3d aim_C_, aim_smooth_C_, aim_prev_C_;
  Eigen::Vector2d tool_offset_px_{0, 0};  // clutch: the cursor moved while the tool held
  Eigen::Vector2d last_cursor_px_{0, 0};
  bool have_cursor_ = false;
  double last_range_m_ = 0;
  HapticOutput out_;
  // A real master's teleoperation.
  bool engaged_ = false;
  Eigen::Vector3d anchor_M_{0, 0, 0}, anchor_tool_C_{0, 0, 0}, teleop_tool_C_{0, 0, 0};
  Eigen::Vector3d last_p_M_{0, 0, 0};
  Eigen::Vector3d tool_C_{0, 0, 0};  // the tool after the last tick
  std::shared_ptr<const SafetyVolume> volume_;

  TrialScorer scorer_;  // the metrics
};

}  // namespace keepout
