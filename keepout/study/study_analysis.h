#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "keepout/study/statistics.h"
#include "keepout/study/trial_table.h"

namespace keepout {

/// The four metrics of thesis §4.2, in the order of its tables, and how the tables name them.
inline constexpr std::array<const char*, 4> kStudyMetrics = {"collisions", "collision_time_s",
                                                             "healthy_removed_pct", "task_time_s"};
inline constexpr std::array<const char*, 4> kStudyMetricLabels = {
    "Number of collisions", "Total duration of collisions (s)", "% of healthy tissue removed",
    "Task time (s)"};

/// The thesis's results per metric: Table 4.1's medians and p as printed, and for the task time
/// Table 4.2's means (it gives no p).
struct ThesisResult {
  double unconstrained, constrained;
  const char* p;
};
inline constexpr std::array<ThesisResult, 4> kThesisResults = {{
    {1.7500, 0.5000, "< 0.001"},
    {4.2015, 0.7835, "0.0013"},
    {29.09, 20.25, "< 0.001"},
    {40.7951, 32.6393, ""},
}};

struct MetricSummary {
  /// One value per participant: the mean of their repetitions (as §4.2 does).
  std::vector<double> unconstrained, constrained;
  /// The same, by StudySummary::participants (NaN: no trial in that modality).
  std::vector<double> by_participant_unconstrained, by_participant_constrained;
  double median_unconstrained = 0, median_constrained = 0;
  double mean_unconstrained = 0, mean_constrained = 0;
  RankSumResult rank_sum;  ///< unconstrained against constrained, two-sided
  /// Lilliefors' test on the participant means of both modalities together; empty when all
  /// are equal (no spread to test).
  std::optional<LillieforsResult> lilliefors;
};

struct StudySummary {
  std::array<MetricSummary, 4> metrics;  ///< in kStudyMetrics order
  std::vector<std::string> participants;
  std::size_t trials = 0;
  std::size_t incomplete = 0;  ///< trials stopped at the time limit
  const MetricSummary& operator[](const std::string& name) const;
};

/// @throws InputError if a modality has no trials.
StudySummary AnalyzeTrials(const std::vector<TrialRow>& rows);

/// {"participants": N, "trials": T, "incomplete": I, "metrics": {"collisions": {
///  "median_unconstrained", "median_constrained", "mean_unconstrained", "mean_constrained",
///  "p_value", "lilliefors_p" (null if undefined), "rank_sum_exact", "u"}, ...}}
std::string FormatSummaryJson(const StudySummary& summary);

/// The report: Table 4.1 (medians and rank-sum p) and Table 4.2 (mean task times) with the
/// thesis's numbers beside ours, the normality tests, and the box plots by file name.
std::string FormatStudyReport(const StudySummary& summary, const std::string& title,
                              const std::vector<std::string>& plot_files);

}  // namespace keepout
