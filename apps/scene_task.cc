#include "apps/scene_task.h"

#include <cstdio>

#include "apps/commands.h"

#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/constraint/keep_out_solid.h"

namespace keepout::apps {

NephrectomyTask MakeTask(const SceneOptions& options) {
  RequireAbove("--focal-px", options.focal_px, 0);
  RequireAbove("--baseline-mm", options.baseline_mm, 0);
  const StereoRig rig = DefaultEndoscopeRig(options.focal_px, options.baseline_mm * 1e-3);
  const DepthSource depth = options.depth;
  if (options.kidney.empty()) {
    if (!options.tumour.empty() || !options.arteries.empty()) {
      throw InputError("--tumour and --arteries need --kidney");
    }
    return NephrectomyTask(MakeNephrectomyScene(), rig, depth);
  }
  SceneMeshes files;
  files.kidney = options.kidney;
  files.tumour = options.tumour;
  files.arteries = options.arteries;
  files.scale = options.scale;
  return NephrectomyTask(LoadNephrectomyScene(files), rig, depth);
}

void PrintMotion(const TissueMotion& motion, const char* note) {
  if (!motion.moving()) return;
  std::printf(
      "motion    breathing %.1f mm peak to peak at %.2f Hz, bulge %.1f mm, endoscope at "
      "%.0f Hz%s\n",
      motion.breathing_amplitude_m * 1e3, motion.breathing_hz, motion.bulge_m * 1e3,
      motion.camera_hz, note);
}

TissueMotion MakeMotion(const SceneOptions& options) {
  RequireAtLeast("--breathing-mm", options.breathing_mm, 0);
  RequireWithin("--breathing-hz", options.breathing_hz, 0.01, 5.0);
  RequireAtLeast("--deform-mm", options.deform_mm, 0);
  RequireWithin("--camera-hz", options.camera_hz, 1.0, 1000.0);
  RequireAtLeast("--rebuild-every", options.rebuild_every, 0);
  TissueMotion motion;
  motion.breathing_amplitude_m = options.breathing_mm * 1e-3;
  motion.breathing_hz = options.breathing_hz;
  motion.bulge_m = options.deform_mm * 1e-3;
  motion.camera_hz = options.camera_hz;
  motion.Validate();  // the bulge's slope
  return motion;
}

const char* AreaMotionNote(const SceneOptions& options) {
  return options.follow ? "; the safety area follows the tissue (tracked in each frame)"
                        : "; the safety area stays where it was drawn (try --follow)";
}

void ApplyAreaOptions(const SceneOptions& options, TrialConfig* config) {
  config->follow = options.follow;
  config->rebuild_every_frames = options.rebuild_every;
  RequireWithin("--pixel-step", options.pixel_step, 1, KeepOutSolidParams::kMaxPixelStep);
  config->pixel_step = options.pixel_step;
}

}  // namespace keepout::apps
