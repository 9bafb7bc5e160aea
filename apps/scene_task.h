#pragma once
// The nephrectomy task the scene options ask for (demo, study).

#include "keepout/sim/nephrectomy_trial.h"

namespace keepout::apps {

struct SceneOptions;
/// The task the options ask for: the built-in scene, or organ meshes, seen by the endoscope.
NephrectomyTask MakeTask(const SceneOptions& options);
/// One line on stdout saying how the anatomy moves (nothing when it holds still).
void PrintMotion(const TissueMotion& motion, const char* note = "");
/// What the trials do with a moving area, for PrintMotion.
const char* AreaMotionNote(const SceneOptions& options);
/// The options' settings of the safety area (following, the solid's pixel step) into a trial's
/// configuration (MakeMotion checks the follow settings).
/// @throws InputError naming --pixel-step when it is out of range.
void ApplyAreaOptions(const SceneOptions& options, TrialConfig* config);
/// The motion the options ask for (and the follow settings checked). @throws InputError naming
/// the option.
TissueMotion MakeMotion(const SceneOptions& options);

}  // namespace keepout::apps
