#pragma once
// The surgeon's view of a recorded trial, with the AR overlay.

#include <opencv2/core.hpp>

#include "keepout/sim/nephrectomy_trial.h"

namespace keepout::apps {

/// The surgeon's view at the recording's snapshot (the closest approach to an artery), for the
/// left (right = false) or right eye.
cv::Mat RenderTrialOverlay(const NephrectomyTask& task, const TrialRecording& recording,
                           bool right);

}  // namespace keepout::apps
