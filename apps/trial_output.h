#pragma once
// What the nephrectomy commands write: trial rows, report.json, trajectory.csv, overlays.

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "keepout/sim/nephrectomy_trial.h"
#include "keepout/study/trial_table.h"

namespace keepout::apps {

struct SceneOptions;
/// The task the options ask for: the built-in scene, or organ meshes, seen by the endoscope.
NephrectomyTask MakeTask(const SceneOptions& options);

TrialRow ToRow(const TrialResult& result);

/// {"trials": [{"modality", "participant", "collisions", "collision_time_s",
/// "healthy_removed_pct", "task_time_s", "completed", and the extras}, ...]}
std::string FormatReportJson(const std::vector<TrialResult>& results, double skill, unsigned seed);

/// Rows of t, tool xyz, force xyz, distance (the jaws' clearance to the arteries), with the
/// modality and more columns after; the header comes first when `header`.
std::string FormatTrajectoryCsv(const TrialResult& result, const TrialRecording& recording,
                                bool header);

/// The surgeon's view at the recording's snapshot (the closest approach to an artery), for the
/// left (right = false) or right eye.
cv::Mat RenderTrialOverlay(const NephrectomyTask& task, const TrialRecording& recording,
                           bool right);

/// A one-line progress bar on stderr: "label [#####.....] 12/60".
void Progress(const std::string& label, std::size_t done, std::size_t total);

}  // namespace keepout::apps
