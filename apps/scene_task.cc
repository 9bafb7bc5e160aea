#include "apps/scene_task.h"

#include "apps/commands.h"

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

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

}  // namespace keepout::apps
