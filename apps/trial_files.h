#pragma once
// What the nephrectomy commands write about their trials: rows, report.json, trajectory.csv.

#include <string>
#include <vector>

#include "keepout/sim/nephrectomy_trial.h"
#include "keepout/study/trial_table.h"

namespace keepout::apps {

TrialRow ToRow(const TrialResult& result);

/// {"trials": [{"modality", "participant", "collisions", "collision_time_s",
/// "healthy_removed_pct", "task_time_s", "completed", and the extras}, ...]}
std::string FormatReportJson(const std::vector<TrialResult>& results, double skill, unsigned seed,
                             const TissueMotion& motion = {});

/// Rows of t, tool xyz, force xyz, distance (the jaws' clearance to the arteries), with the
/// modality and more columns after; the header comes first when `header`.
std::string FormatTrajectoryCsv(const TrialResult& result, const TrialRecording& recording,
                                bool header);

}  // namespace keepout::apps
