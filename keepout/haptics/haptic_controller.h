#pragma once

#include <limits>
#include <string_view>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "keepout/constraint/force_law.h"
#include "keepout/constraint/force_ramp.h"
#include "keepout/constraint/passivity_controller.h"
#include "keepout/constraint/point_set_volume.h"
#include "keepout/constraint/safety_volume.h"
#include "keepout/constraint/surface_proxy.h"
#include "keepout/constraint/velocity_estimator.h"
#include "keepout/haptics/pose_watchdog.h"
#include "keepout/haptics/samples.h"

namespace keepout {

/// The part of the instrument the constraint keeps out (DESIGN §2): a capsule, the segment from
/// the tip back along the jaw axis by `jaw_length` with the instrument's `radius`. Zero length and
/// radius give the bare tip point.
struct ToolShape {
  double jaw_length_m = 0.010;
  double radius_m = 0.0;
  /// Segment points are at most this far apart; each has its own proxy, and the force is eq. 3.2
  /// on the one deepest past its proxy, so the stiffness stays kp whatever the sampling.
  double sample_spacing_m = 0.001;
  static constexpr int kMaxSamples = 65;

  /// @throws InputError naming the bad setting (WHERE.jaw_length_m, WHERE.tool_radius_m,
  ///         WHERE.tool_sample_spacing_m).
  void Validate(std::string_view where = "haptics") const;
  int samples() const;
};

struct HapticConfig {
  double rate_hz = 1000.0;
  ForceLawParams law;
  PoseWatchdogParams watchdog;
  ToolShape tool;
  /// A volume that appears (or the loop re-arming) ramps the force in from zero over this; a
  /// volume that replaces another blends from the force being sent to the new one's over it.
  double ramp_s = 0.2;
  /// A volume that replaces another blends over ramp_s × min(1, |Δf| / swap_full_jump_N), Δf the
  /// step the swap itself makes in the law's force (the new volume's against the old one's at
  /// the tool, not against the force being sent, which may still be blending): a new area that
  /// changes the force by 1 N or more blends over the whole ramp, a followed area's refresh that
  /// changes it by 0.05 N in 10 ms, so the wall keeps up with the tissue instead of trailing it by
  /// the ramp. The blend's rate stays at most max(swap_full_jump_N / ramp_s, |Δf| / ramp_s). 0:
  /// every swap takes the whole ramp. A volume after none (or a fault) always ramps in over the
  /// whole ramp.
  double swap_full_jump_N = 1.0;
  double velocity_cutoff_hz = 30.0;
  PassivityParams passivity;  ///< on by default
  /// Follow a moving camera: the tool's poses arrive in the camera's current frame C, the
  /// volume is in a patient-fixed frame W (a PlacedVolume), and each tick maps the tool into W
  /// with the latest CameraSample and the force back into C. No fresh camera pose: zero force
  /// (PoseFault::kCameraStale).
  bool track_camera = false;
  double max_camera_pose_age_s = 0.1;  ///< an older camera pose is not trusted (track_camera)
  /// HapticLoop only: a tool pose that arrives (SetTool) wakes the loop for a tick at once,
  /// besides the rate_hz clock, so a fresh pose reaches the master without waiting up to a
  /// period for the next tick. The clock re-phases to that tick (its next tick is 1.5 periods
  /// later, then one each period), so a stream at the clock's rate or faster drives the loop by
  /// itself, jitter included, and the clock ticks on when the stream stops (the watchdog must
  /// still see the silence). Any two ticks are at least half a period apart, however fast
  /// poses come. keepout replay ticks on the clock only.
  bool tick_on_pose = false;

  /// @throws InputError naming the bad setting.
  /// @throws InputError naming the bad setting as the node config does (haptics.rate_hz, ...).
  void Validate(std::string_view where = "haptics") const;
};

/// What one tick decided.
struct HapticOutput {
  Eigen::Vector3d f_C{0, 0, 0};  ///< force on the master, camera frame, newtons
  /// The jaws' clearance: the smallest signed distance of the capsule to the volume (its radius
  /// and the margin counted), negative by the deepest penetration past its proxy when inside;
  /// +inf where there is no surface. Outside it is never more than the truth and, under 10 mm,
  /// at least 90 % of it (a cheaper search far away); from 10 mm on it is a lower bound. The
  /// samples' clearances are refreshed three a tick at most: jaws that move fast alongside the
  /// surface may read low for a few ticks.
  double d_m = 0;
  Eigen::Vector3d proxy_C{0, 0, 0};  ///< the deepest segment point's proxy (p_d)
  Eigen::Vector3d contact_C{0, 0, 0};  ///< that segment point (p_c)
  /// ṗ_d: how the surface moves at the proxy (SafetyVolume::SurfaceVelocity), m/s in the camera
  /// frame; zero when free or on still tissue.
  Eigen::Vector3d v_surface_C{0, 0, 0};
  double scale = 0;  ///< the share of the new volume's force in the blend, 0 during a fault
  double passivity_scale = 1;    ///< what the passivity controller kept of the force, [0, 1]
  /// The watchdog's verdict: anything but kOk means the pose stream is not trusted and the
  /// force is 0.
  PoseFault fault = PoseFault::kNoPose;
  /// A volume is held and the pose is trusted: a force may act on any tick from here on (the
  /// wrench stream to the master must run). False whenever the force is released to zero.
  bool engaged = false;
  bool faulted() const noexcept { return fault != PoseFault::kOk; }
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
  /// tick's re-seats the proxies and blends from the force being sent, so a new volume never
  /// steps the force and never drops it; the first volume ramps in from zero.
  ///
  /// With track_camera, `camera` (may be null: none yet) places the tool's camera frame C in the
  /// patient frame W of `volume`: the proxies, the velocity, the blend and the passivity port all
  /// live in W (the tissue's frame, so a camera that moves neither moves the wall nor shows up as
  /// tool velocity), and the output's vectors are in C. Without track_camera it is ignored and W
  /// is C.
  HapticOutput Step(double now_s, const ToolSample& tool, const SafetyVolume* volume,
                    const CameraSample* camera = nullptr) noexcept;

 private:
  HapticConfig config_;
  int samples_ = 1;
  PoseWatchdog watchdog_;
  VelocityEstimator velocity_;
  ForceRamp ramp_;
  PassivityController passivity_;
  SurfaceProxy proxies_[ToolShape::kMaxSamples];
  Eigen::Vector3d blend_from_f_W_{0, 0, 0};
  double blend_from_J_ = 0;
  double last_blend_ = 0;
  Eigen::Vector3d last_f_W_{0, 0, 0};
  Eigen::Vector3d last_target_f_W_{0, 0, 0};  // the last tick's law on its volume, unblended
  double last_swap_s_ = -std::numeric_limits<double>::infinity();  // the volume last changed
  double last_stored_J_ = 0;
  const SafetyVolume* last_volume_ = nullptr;
};

}  // namespace keepout
