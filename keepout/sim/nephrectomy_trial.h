#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "keepout/camera/stereo_rig.h"
#include "keepout/common/modality.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/haptics/haptic_controller.h"
#include "keepout/selection/lasso.h"
#include "keepout/sim/nephrectomy_scene.h"
#include "keepout/sim/simulated_surgeon.h"
#include "keepout/sim/site_map.h"
#include "keepout/sim/tissue_motion.h"
#include "keepout/sim/virtual_endoscope.h"

namespace keepout {

struct TrialConfig {
  double time_limit_s = 120.0;  ///< then the trial stops with completed = false
  double tick_s = 1e-3;         ///< the haptic loop's period; poses arrive every tick
  /// The instrument, a capsule: the jaws from the tip back towards the camera by jaw_length,
  /// with this radius. The constraint keeps the same capsule out (haptics.tool is set from
  /// these) and collisions are counted on it.
  double tool_radius_m = 0.0005;
  double jaw_length_m = 0.010;
  /// The surgeon reacts to cues (a visible collision; with the aids, the red bar and the felt
  /// force) by stepping away and pausing. Off: no reaction at all, so the force on the master is
  /// the only thing that differs between the modalities (the study's ablation).
  bool reactions = true;
  /// The constrained trial's force on the master (off: the area and the bar, no force).
  bool force = true;
  double contact_tolerance_m = 0.0003;  ///< the tip touches the kidney within this of its surface
  double collision_debounce_s = 0.1;
  double trajectory_period_s = 0.01;
  HapticConfig haptics;  ///< the library's defaults: kp 1000 N/m, kd 10 N s/m, 4 N
  SurgeonModel surgeon;
  /// The anatomy's motion (breathing, a bulge), off by default. The endoscope's frames, the
  /// collisions, the contact and the cut are all measured on the moving tissue.
  TissueMotion motion;
  /// With moving tissue, the constrained trial's area follows it as the live console does
  /// (LiveConsole with follow_tissue and follow_rigid): the area's texture is tracked in the
  /// left image of every frame (camera_hz), each frame moves the volume by the tissue's fitted
  /// rigid motion at once, and the rebuilds from the frames' clouds follow. Off: the area stays
  /// where it was drawn (the ablation). Ignored while the tissue holds still.
  bool follow = false;
  /// The builder's pace while following: it rebuilds from the latest frame every this many
  /// frames (3 at 30 Hz: a builder busy for about 100 ms a rebuild, as measured live), 0 never
  /// (the rigid moves alone).
  int rebuild_every_frames = 3;
  /// The keep-out solid's KeepOutSolidParams::pixel_step: 2 builds it on every other pixel (the
  /// console's setting for a faster draw-to-feel).
  int pixel_step = 1;
  /// @throws InputError naming the bad setting.
  void Validate() const;
};

/// One trial's metrics, as thesis §4.2 records them, and a few more.
struct TrialResult {
  Modality modality = Modality::kUnconstrained;
  int participant = 0;
  int repetition = 0;
  int collisions = 0;
  double collision_time_s = 0;
  double healthy_removed_pct = 0;
  double task_time_s = 0;  ///< tumour removal only (drawing the area is not counted, as in §4.3)
  bool completed = false;
  double max_penetration_m = 0;  ///< deepest the jaws went into an artery
  bool cut_tumour = false;       ///< the cut entered the tumour (a positive margin is the point)
  double peak_force_N = 0;
  double drawing_time_s = 0;      ///< constrained: drawing the safety area
  std::size_t volume_points = 0;  ///< constrained: points in the safety volume
  /// Constrained: how far the protected artery surface is from the keep-out solid's surface,
  /// p95 over the cut (every 0.1 s) and over up to 64 of the area's points that lie on an artery,
  /// each where its tissue is at the moment. 0 on still tissue; with moving tissue it is what a
  /// volume that stays where it was drawn gets wrong (0 when the area has no artery point).
  double volume_error_p95_m = 0;
  /// Constrained and followed: how long each frame took, from its arrival at the console to
  /// its volume's hand-over to the loop, p95 over the trial (the console's own clock: the
  /// tracking and the rigid move on this machine, as LiveConsole::FollowLatencyStats().live
  /// measures it). NaN when the area is not followed.
  double volume_latency_p95_s = std::numeric_limits<double>::quiet_NaN();
  int followed_frames = 0;  ///< frames the followed area was moved or rebuilt for
  int lost_frames = 0;      ///< frames on which the area was not found (held, then cleared)
};

struct TrialSample {
  double t = 0;
  Eigen::Vector3d tool_C{0, 0, 0}, force_C{0, 0, 0};
  /// The tool tip in the tissue's rest frame (the scene's own coordinates, which are C when the
  /// tissue holds still): where on the anatomy the tool is.
  Eigen::Vector3d tool_rest{0, 0, 0};
  double artery_clearance_m = 0;  ///< jaws to the nearest artery wall (negative: inside)
  double volume_distance_m = 0;   ///< signed distance to the safety volume (+inf: none)
  bool cutting = false, colliding = false;
};

/// What a trial leaves for pictures and files.
struct TrialRecording {
  std::vector<TrialSample> samples;     ///< every trajectory_period_s
  std::optional<Lasso> lasso;           ///< the drawn safety area (constrained)
  std::vector<std::uint32_t> selected;  ///< its pixels in the left image
  /// The console's state and reason each time they changed while the area was drawn and built
  /// ("drawing: pointer mode: ...", ..., "armed: safety area armed: ..."), as /keepout/state
  /// would have said them (constrained), and, with a followed area, each change during the cut
  /// (lost, held, cleared).
  std::vector<std::string> console;
  /// The cut line, in order, on the tissue: in its rest frame (C when it holds still), as the
  /// left image shows it.
  std::vector<Eigen::Vector3d> cut_C;
  std::vector<std::size_t> cut_breaks;  ///< indices into cut_C where the tool lifted and resumed
  /// The overlay's moment: the tool's closest approach to an artery, and how much of the cut
  /// was done then.
  TrialSample snapshot;
  std::size_t snapshot_cut_points = 0;
};

/// The virtual partial nephrectomy: a scene seen by the virtual endoscope, and trials in it by a
/// simulated surgeon through the library's own pipeline. A constrained trial draws the area
/// with the master through the console the ROS node runs (ConsoleSession: the pointer pedal, the
/// gripper, the latest frame of the 30 Hz endoscope), builds it with BuildSafetyArea (the left
/// cloud's points inside the lasso, the closed keep-out solid behind them) and runs the cut
/// through HapticController at the loop's rate; the force moves the master, which moves the
/// tool. With TrialConfig::follow and moving tissue the console is LiveConsole, the node's own,
/// fed the left image and its cloud of every frame, and the area follows the tissue.
/// Where the safety area's points come from: the endoscope's exact depth, or the stereo
/// pipeline (keepout/stereo: SGBM on the rendered pair), as on a real console.
enum class DepthSource { kExact, kStereo };

class NephrectomyTask {
 public:
  /// Renders the endoscope's views and maps the site once (and with kStereo runs the stereo
  /// pipeline on the pair). @throws InputError for a bad scene.
  explicit NephrectomyTask(NephrectomyScene scene, const StereoRig& rig = DefaultEndoscopeRig(),
                           DepthSource depth = DepthSource::kExact);

  /// One trial; the same participant, repetition and modality give the same trial.
  /// @throws InputError for a bad configuration, or a safety area that cannot be drawn.
  TrialResult Run(Modality modality, const Participant& participant, int repetition,
                  const TrialConfig& config = {}, TrialRecording* recording = nullptr) const;

  const NephrectomyScene& scene() const { return scene_; }
  const StereoRig& rig() const { return rig_; }
  const SiteMap& map() const { return map_; }
  const EndoscopeImage& left() const { return left_; }
  const EndoscopeImage& right() const { return right_; }
  /// The organised cloud the safety area is selected from (the left camera's frame).
  const PointCloud& area_cloud() const { return stereo_cloud_ ? *stereo_cloud_ : left_.cloud; }

  /// Signed clearance between a tool (tip at p_C, jaws back towards the camera) and the nearest
  /// artery wall; negative inside.
  double ArteryClearance(const Eigen::Vector3d& tip_C, const TrialConfig& config) const;
  /// The same while the tissue moves: the tool at tip_C at time t against the arteries where
  /// they are then. Each jaw sample is mapped to the rest frame exactly, so the sign (a
  /// collision or not) is exact; the clearance's size is within the bulge's factor
  /// [1 − L, 1 + L] (exact for breathing alone, which is rigid).
  double ArteryClearanceAt(const Eigen::Vector3d& tip_C, const MovingAnatomy& anatomy, double t,
                           const TrialConfig& config) const;
  /// Signed distance of p_C from the kidney's surface (positive outside).
  double KidneyDistance(const Eigen::Vector3d& p_C) const;
  /// Signed distance of p_C from the tumour's surface (positive outside).
  double TumourDistance(const Eigen::Vector3d& p_C) const;
  /// The simulated tool's jaw axis at tip p_C: from the tip towards the camera centre.
  static Eigen::Vector3d JawAxis(const Eigen::Vector3d& tip_C);

 private:
  NephrectomyScene scene_;
  StereoRig rig_;
  SiteMap map_;
  EndoscopeImage left_, right_;
  std::optional<PointCloud> stereo_cloud_;  // with DepthSource::kStereo
  std::unique_ptr<MeshVolume> kidney_;
  std::unique_ptr<HeightMap> kidney_height_;
  std::unique_ptr<MeshVolume> tumour_;
  std::vector<std::unique_ptr<MeshVolume>> arteries_;
};

}  // namespace keepout
