#pragma once

#include <Eigen/Core>

#include "keepout/constraint/force_law.h"
#include "keepout/constraint/force_ramp.h"
#include "keepout/constraint/passivity_controller.h"
#include "keepout/constraint/point_set_volume.h"
#include "keepout/constraint/safety_volume.h"
#include "keepout/constraint/velocity_estimator.h"
#include "keepout/haptics/pose_watchdog.h"

namespace keepout {

/// The tool tip as the pose stream delivers it (trivially copyable, for LatestValueSlot).
struct ToolSample {
  double stamp_s = 0;          ///< 0: no pose yet
  double x = 0, y = 0, z = 0;  ///< p_CT, metres
  /// The master's own position, rotated into the camera frame and multiplied by the
  /// teleoperation's motion scale (so that it moves as far as the tool does), if the stream has
  /// it: the passivity observer sums the energy at the master's port from its displacements and
  /// compares it with what the wall's spring stores, so the port must be in the tool's units. A teleoperated tool's pose arrives late and at 100 Hz, and an observer fed
  /// with it sees a delayed wall as a perfect one. Without it, the tool position stands in.
  bool has_master = false;
  double mx = 0, my = 0, mz = 0;
  Eigen::Vector3d p_C() const { return {x, y, z}; }
  Eigen::Vector3d master_C() const { return {mx, my, mz}; }
};

struct HapticConfig {
  double rate_hz = 1000.0;
  ForceLawParams law;
  PoseWatchdogParams watchdog;
  double ramp_s = 0.2;  ///< force fade-in when a volume appears or the loop re-arms
  double velocity_cutoff_hz = 30.0;
  PassivityParams passivity;  ///< on by default

  /// @throws InputError naming the bad setting.
  void Validate() const;
};

/// What one tick decided.
struct HapticOutput {
  Eigen::Vector3d f_C{0, 0, 0};  ///< force on the master, camera frame, newtons
  double d_m = 0;                ///< signed distance to the surface (+inf: no surface here)
  double scale = 0;              ///< watchdog x ramp factor applied
  double passivity_scale = 1;    ///< what the passivity controller kept of the force, [0, 1]
  bool fault = true;             ///< the pose stream is not trusted: the force is fading or 0
};

/// One tick of the haptic loop, shared by the real-time thread and the simulated-time tools:
/// watchdog, velocity estimate, closest point on the volume, force law, ramp-in, passivity
/// controller. Real-time safe:
/// no allocation, no locks, no I/O, no exceptions; any fault leads to zero force.
class HapticController {
 public:
  /// @throws InputError for a bad configuration (construct off the loop thread).
  explicit HapticController(const HapticConfig& config);

  /// `volume` may be null (no safety volume: zero force). A volume that differs from the last
  /// tick's starts the ramp-in, so a new volume with the tool already inside never jumps.
  HapticOutput Step(double now_s, const ToolSample& tool, const SafetyVolume* volume) noexcept;

 private:
  HapticConfig config_;
  PoseWatchdog watchdog_;
  VelocityEstimator velocity_;
  ForceRamp ramp_;
  PassivityController passivity_;
  double last_scale_ = 0;
  const SafetyVolume* last_volume_ = nullptr;
};

}  // namespace keepout
