#include "keepout/study/study_analysis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include <nlohmann/json.hpp>

#include "keepout/common/error.h"

namespace keepout {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Mean(const std::vector<double>& v) {
  double sum = 0;
  for (const double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

double Value(const TrialRow& row, std::size_t metric) {
  switch (metric) {
    case 0:
      return row.collisions;
    case 1:
      return row.collision_time_s;
    case 2:
      return row.healthy_removed_pct;
    default:
      return row.task_time_s;
  }
}

std::string Fixed(double v, int digits) {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, v);
  return buffer;
}

std::string P(double p) { return p < 0.001 ? "< 0.001" : Fixed(p, 4); }

}  // namespace

const MetricSummary& StudySummary::operator[](const std::string& name) const {
  for (std::size_t i = 0; i < kStudyMetrics.size(); ++i) {
    if (name == kStudyMetrics[i]) return metrics[i];
  }
  throw InputError("no metric '" + name + "'");
}

StudySummary AnalyzeTrials(const std::vector<TrialRow>& rows) {
  StudySummary summary;
  summary.trials = rows.size();
  // Per (modality, participant): sums over repetitions, in order of first appearance.
  std::map<std::pair<Modality, std::string>, std::pair<std::array<double, 4>, int>> sums;
  for (const TrialRow& row : rows) {
    if (!row.completed) ++summary.incomplete;
    if (std::find(summary.participants.begin(), summary.participants.end(), row.participant) ==
        summary.participants.end()) {
      summary.participants.push_back(row.participant);
    }
    auto& [sum, count] = sums[{row.modality, row.participant}];
    for (std::size_t m = 0; m < 4; ++m) sum[m] += Value(row, m);
    ++count;
  }
  for (std::size_t m = 0; m < 4; ++m) {
    MetricSummary& metric = summary.metrics[m];
    for (const std::string& p : summary.participants) {
      for (const Modality modality : {Modality::kUnconstrained, Modality::kConstrained}) {
        const bool constrained = modality == Modality::kConstrained;
        const auto it = sums.find({modality, p});
        const double mean = it == sums.end() ? NAN : it->second.first[m] / it->second.second;
        (constrained ? metric.by_participant_constrained : metric.by_participant_unconstrained)
            .push_back(mean);
        if (it != sums.end())
          (constrained ? metric.constrained : metric.unconstrained).push_back(mean);
      }
    }
    if (metric.unconstrained.empty() || metric.constrained.empty()) {
      throw InputError(std::string("the trials have no ") +
                       (metric.unconstrained.empty() ? "unconstrained" : "constrained") +
                       " rows: both modalities are needed to compare them");
    }
    metric.median_unconstrained = Median(metric.unconstrained);
    metric.median_constrained = Median(metric.constrained);
    metric.mean_unconstrained = Mean(metric.unconstrained);
    metric.mean_constrained = Mean(metric.constrained);
    metric.rank_sum = RankSumTest(metric.unconstrained, metric.constrained);
    std::vector<double> pooled = metric.unconstrained;
    pooled.insert(pooled.end(), metric.constrained.begin(), metric.constrained.end());
    const bool spread =
        std::any_of(pooled.begin(), pooled.end(), [&](double v) { return v != pooled.front(); });
    if (spread && pooled.size() >= 4) metric.lilliefors = LillieforsTest(pooled);
  }
  return summary;
}

std::string FormatSummaryJson(const StudySummary& summary) {
  nlohmann::ordered_json json;
  json["participants"] = summary.participants.size();
  json["trials"] = summary.trials;
  json["incomplete"] = summary.incomplete;
  nlohmann::ordered_json metrics = nlohmann::ordered_json::object();
  for (std::size_t m = 0; m < 4; ++m) {
    const MetricSummary& s = summary.metrics[m];
    nlohmann::ordered_json entry;
    entry["median_unconstrained"] = s.median_unconstrained;
    entry["median_constrained"] = s.median_constrained;
    entry["mean_unconstrained"] = s.mean_unconstrained;
    entry["mean_constrained"] = s.mean_constrained;
    entry["p_value"] = s.rank_sum.p_value;
    entry["lilliefors_p"] = s.lilliefors ? nlohmann::ordered_json(s.lilliefors->p_value)
                                         : nlohmann::ordered_json(nullptr);
    entry["rank_sum_exact"] = s.rank_sum.exact;
    entry["u"] = s.rank_sum.u_x;
    metrics[kStudyMetrics[m]] = entry;
  }
  json["metrics"] = metrics;
  return json.dump(2) + "\n";
}

std::string FormatStudyReport(const StudySummary& summary, const std::string& title,
                              const std::vector<std::string>& plot_files) {
  std::string out = "# " + title + "\n\n";
  out += std::to_string(summary.participants.size()) + " participants, " +
         std::to_string(summary.trials) + " trials (" + std::to_string(summary.incomplete) +
         " stopped at the time limit). Each participant's repetitions are averaged per modality "
         "before the statistics, as in thesis §4.2. p: two-sided Wilcoxon rank-sum (Mann-Whitney "
         "U) test, unconstrained against constrained";
  const bool exact = summary.metrics[0].rank_sum.exact;
  out += exact ? ", exact permutation distribution (ties as mid-ranks).\n\n"
               : ", normal approximation with tie and continuity corrections.\n\n";
  out += "## Table 4.1: median values\n\n";
  out +=
      "| metric | unconstrained | constrained | p | thesis unconstrained | thesis constrained | "
      "thesis p | same direction | p < 0.05 |\n|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t m = 0; m < 3; ++m) {
    const MetricSummary& s = summary.metrics[m];
    const ThesisResult& t = kThesisResults[m];
    const bool same =
        (s.median_constrained < s.median_unconstrained) == (t.constrained < t.unconstrained) &&
        s.median_constrained != s.median_unconstrained;
    out += std::string("| ") + kStudyMetricLabels[m] + " | " +
           Fixed(s.median_unconstrained, m == 2 ? 2 : 4) + " | " +
           Fixed(s.median_constrained, m == 2 ? 2 : 4) + " | " + P(s.rank_sum.p_value) + " | " +
           Fixed(t.unconstrained, m == 2 ? 2 : 4) + " | " + Fixed(t.constrained, m == 2 ? 2 : 4) +
           " | " + t.p + " | " + (same ? "yes" : "no") + " | " +
           (s.rank_sum.p_value < 0.05 ? "yes" : "no") + " |\n";
  }
  const MetricSummary& time = summary.metrics[3];
  out += "\n## Table 4.2: mean tumour removal time\n\n";
  out +=
      "| | unconstrained | constrained | p | thesis unconstrained | thesis constrained | "
      "same direction |\n|---|---|---|---|---|---|---|\n";
  out += "| Average time (s) | " + Fixed(time.mean_unconstrained, 4) + " | " +
         Fixed(time.mean_constrained, 4) + " | " + P(time.rank_sum.p_value) + " | " +
         Fixed(kThesisResults[3].unconstrained, 4) + " | " +
         Fixed(kThesisResults[3].constrained, 4) + " | " +
         ((time.mean_constrained < time.mean_unconstrained) ? "yes" : "no") + " |\n";
  out += "\n## Means, and normality\n\n";
  out +=
      "Lilliefors' test on the participant means of both modalities together (the thesis "
      "found p < 0.001 for each metric, hence the rank-sum test).\n\n";
  out +=
      "| metric | mean unconstrained | mean constrained | Lilliefors D | Lilliefors p |\n"
      "|---|---|---|---|---|\n";
  for (std::size_t m = 0; m < 4; ++m) {
    const MetricSummary& s = summary.metrics[m];
    out += std::string("| ") + kStudyMetrics[m] + " | " + Fixed(s.mean_unconstrained, 4) + " | " +
           Fixed(s.mean_constrained, 4) + " | " +
           (s.lilliefors ? Fixed(s.lilliefors->d, 4) : std::string("-")) + " | " +
           (s.lilliefors ? P(s.lilliefors->p_value) : std::string("undefined (no spread)")) +
           " |\n";
  }
  if (!plot_files.empty()) {
    out += "\n## Distributions (thesis Figs 4.8-4.10, 4.12)\n\n";
    for (const std::string& file : plot_files) {
      out.append("![").append(file).append("](").append(file).append(")\n");
    }
  }
  out += "\n## Per participant (mean of repetitions)\n\n| participant |";
  for (const char* m : kStudyMetrics)
    out += std::string(" ") + m + " unconstrained | " + m + " constrained |";
  out += "\n|---|";
  for (std::size_t m = 0; m < 8; ++m) out += "---|";
  out += "\n";
  for (std::size_t i = 0; i < summary.participants.size(); ++i) {
    out += "| " + summary.participants[i] + " |";
    for (std::size_t m = 0; m < 4; ++m) {
      const MetricSummary& s = summary.metrics[m];
      const double u = s.by_participant_unconstrained[i], c = s.by_participant_constrained[i];
      out.append(" ").append(std::isnan(u) ? std::string("-") : Fixed(u, 2));
      out.append(" | ").append(std::isnan(c) ? std::string("-") : Fixed(c, 2)).append(" |");
    }
    out += "\n";
  }
  return out;
}

}  // namespace keepout
