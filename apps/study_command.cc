// `keepout study` and `keepout analyze`: the thesis's user study (§4.2-4.3) in simulation, and
// its statistics on any trials table, simulated or recorded.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/progress.h"
#include "apps/scene_task.h"
#include "apps/trial_files.h"
#include "apps/trial_overlay.h"
#include <nlohmann/json.hpp>

#include "keepout/common/atomic_file.h"
#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/common/parallel.h"
#include "keepout/sim/nephrectomy_trial.h"
#include "keepout/study/box_plots.h"
#include "keepout/study/study_analysis.h"
#include "keepout/study/trial_table.h"

namespace keepout::apps {

namespace {

std::string ReadTextFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read " + path.string());
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// The protocol: each participant does every repetition of both modalities, trials in parallel.
std::vector<TrialResult> RunProtocol(const NephrectomyTask& task, const StudyOptions& options,
                                     const TrialConfig& config, unsigned threads,
                                     const char* label) {
  struct Job {
    Participant participant;
    int repetition;
    Modality modality;
  };
  std::vector<Job> jobs;
  for (int p = 1; p <= options.participants; ++p) {
    const Participant participant = MakeParticipant(p, options.seed);
    for (int r = 1; r <= options.repetitions; ++r) {
      jobs.push_back({participant, r, Modality::kUnconstrained});
      jobs.push_back({participant, r, Modality::kConstrained});
    }
  }
  std::vector<TrialResult> results(jobs.size());
  std::size_t done = 0;
  std::mutex progress;
  ParallelFor(static_cast<int>(threads), jobs.size(), 1, [&](std::size_t i) {
    results[i] = task.Run(jobs[i].modality, jobs[i].participant, jobs[i].repetition, config);
    const std::lock_guard<std::mutex> lock(progress);
    Progress(label, ++done, jobs.size());
  });
  return results;
}

struct Variant {
  const char* key;
  const char* title;
  bool force, reactions;
};
constexpr Variant kVariants[] = {{"force_and_cues", "force and cues", true, true},
                                 {"force_only", "force only", true, false},
                                 {"cues_only", "cues only", false, true},
                                 {"neither", "neither", false, false}};

std::vector<TrialRow> Rows(const std::vector<TrialResult>& results) {
  std::vector<TrialRow> rows;
  rows.reserve(results.size());
  for (const TrialResult& r : results) rows.push_back(ToRow(r));
  return rows;
}

std::pair<int, int> TumourCuts(const std::vector<TrialResult>& results) {
  int unconstrained = 0, constrained = 0;
  for (const TrialResult& r : results) {
    if (!r.cut_tumour) continue;
    (r.modality == Modality::kConstrained ? constrained : unconstrained) += 1;
  }
  return {unconstrained, constrained};
}

// The ablation (issue: the force alone must protect): each variant's protocol, the metrics'
// medians and rank-sum p-values, and the trials that cut into the tumour.
// The mean over trials of the deepest the jaws went into an artery, in mm.
std::pair<double, double> MeanPenetrationMm(const std::vector<TrialResult>& results) {
  double sum[2] = {0, 0};
  int count[2] = {0, 0};
  for (const TrialResult& r : results) {
    const int k = r.modality == Modality::kConstrained;
    sum[k] += r.max_penetration_m * 1e3;
    ++count[k];
  }
  return {count[0] ? sum[0] / count[0] : 0.0, count[1] ? sum[1] / count[1] : 0.0};
}

// The main protocol's extras in summary.json: tumour cuts and penetration.
void AddMainExtras(const std::filesystem::path& out, const std::vector<TrialResult>& results) {
  nlohmann::ordered_json summary = nlohmann::ordered_json::parse(ReadTextFile(out / "summary.json"));
  const auto [tu, tc] = TumourCuts(results);
  summary["tumour_cut_trials"] = {{"unconstrained", tu}, {"constrained", tc}};
  const auto [pu, pc] = MeanPenetrationMm(results);
  summary["mean_max_penetration_mm"] = {{"unconstrained", pu}, {"constrained", pc}};
  WriteFileAtomically(out / "summary.json", summary.dump(2) + "\n");
  std::printf("\ntumour    cut into in %d of %zu unconstrained and %d of %zu constrained trials\n"
              "arteries  mean deepest penetration of the jaws %.3f mm unconstrained, %.3f mm "
              "constrained\n",
              tu, results.size() / 2, tc, results.size() / 2, pu, pc);
}

void WriteAblation(const std::filesystem::path& out,
                   const std::vector<std::pair<Variant, std::vector<TrialResult>>>& runs) {
  nlohmann::ordered_json summary = nlohmann::ordered_json::parse(ReadTextFile(out / "summary.json"));
  std::string md = "\n## Ablation: what produces the effect\n\n"
                   "Each row is the whole protocol again with the force on the master and the "
                   "simulated surgeon's reactions to cues (a visible collision, the red bar, the "
                   "felt force) switched on or off. With reactions off, the force is the only "
                   "difference between the modalities. Medians, unconstrained → constrained, and "
                   "the rank-sum p-value; tumour cuts are the trials whose cut entered the "
                   "tumour; deepest is the mean over trials of the jaws' deepest penetration into an artery.\n\n| variant |";
  for (const char* metric : kStudyMetrics) md += std::string(" ") + metric + " |";
  md += " tumour cuts | deepest (mm) |\n|---|";
  for (std::size_t m = 0; m < kStudyMetrics.size(); ++m) md += "---|";
  md += "---|---|\n";
  nlohmann::ordered_json ablation;
  for (const auto& [variant, results] : runs) {
    const StudySummary s = AnalyzeTrials(Rows(results));
    nlohmann::ordered_json entry;
    md += std::string("| ") + variant.title + " |";
    char cell[160];
    for (std::size_t m = 0; m < kStudyMetrics.size(); ++m) {
      const MetricSummary& metric = s.metrics[m];
      entry[kStudyMetrics[m]] = {{"median_unconstrained", metric.median_unconstrained},
                                 {"median_constrained", metric.median_constrained},
                                 {"p_value", metric.rank_sum.p_value}};
      std::snprintf(cell, sizeof cell, " %.3g → %.3g (p %.3g) |", metric.median_unconstrained,
                    metric.median_constrained, metric.rank_sum.p_value);
      md += cell;
    }
    const auto [u, c] = TumourCuts(results);
    entry["tumour_cut_trials"] = {{"unconstrained", u}, {"constrained", c}};
    const auto [pu, pc] = MeanPenetrationMm(results);
    entry["mean_max_penetration_mm"] = {{"unconstrained", pu}, {"constrained", pc}};
    std::snprintf(cell, sizeof cell, " %d → %d | %.3f → %.3f |\n", u, c, pu, pc);
    md += cell;
    ablation[variant.key] = entry;
  }
  summary["ablation"] = ablation;
  WriteFileAtomically(out / "summary.json", summary.dump(2) + "\n");
  WriteFileAtomically(out / "report.md", ReadTextFile(out / "report.md") + md);
  std::printf("\n%s", md.c_str());
}

}  // namespace

int RunStudy(const StudyOptions& options) {
  namespace fs = std::filesystem;
  Require(options.participants >= 2, "--participants", "at least 2", options.participants);
  Require(options.repetitions >= 1, "--repetitions", "at least 1", options.repetitions);
  RequireAbove("--time-limit", options.time_limit_s, 0);
  const TissueMotion motion = MakeMotion(options.scene);
  const fs::path out = options.out_dir;
  std::error_code error;
  fs::create_directories(out, error);
  if (error) throw InputError("--out " + out.string() + ": " + error.message());

  const auto start = std::chrono::steady_clock::now();
  const NephrectomyTask task = MakeTask(options.scene);
  TrialConfig config;
  config.time_limit_s = options.time_limit_s;
  config.reactions = options.reactions;
  config.motion = motion;
  ApplyAreaOptions(options.scene, &config);
  const auto threads = static_cast<unsigned>(ResolveThreads(options.threads));
  std::printf("study     %d participants x %d repetitions x 2 modalities = %d trials (seed %u, "
              "reactions %s)\n",
              options.participants, options.repetitions,
              2 * options.participants * options.repetitions, options.seed,
              options.reactions ? "on" : "off");
  PrintMotion(motion, AreaMotionNote(options.scene));
  const std::vector<TrialResult> results =
      RunProtocol(task, options, config, threads, "trials   ");
  WriteTrialsCsv(out / "trials.csv", Rows(results));
  std::printf("trials    %s/trials.csv (%.1f s on %u threads)\n", out.c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
              threads);
  AnalyzeOptions analyze;
  analyze.trials_paths = {(out / "trials.csv").string()};
  analyze.out_dir = out.string();
  analyze.title = "keepout study: " + std::to_string(options.participants) +
                  " simulated participants, " + std::to_string(options.repetitions) +
                  " repetitions (seed " + std::to_string(options.seed) + ")";
  const int status = RunAnalyze(analyze);
  if (status != 0) return status;
  AddMainExtras(out, results);
  if (!options.ablation) return 0;
  std::vector<std::pair<Variant, std::vector<TrialResult>>> runs;
  for (const Variant& variant : kVariants) {
    if (variant.force && variant.reactions == options.reactions) {
      runs.emplace_back(variant, results);  // the main protocol already ran this one
      continue;
    }
    TrialConfig v = config;
    v.force = variant.force;
    v.reactions = variant.reactions;
    runs.emplace_back(variant, RunProtocol(task, options, v, threads,
                                           (std::string(variant.key) + " ").c_str()));
  }
  WriteAblation(out, runs);
  return 0;
}

int RunAnalyze(const AnalyzeOptions& options) {
  namespace fs = std::filesystem;
  std::vector<TrialRow> rows;
  std::map<std::string, std::size_t> by_source;
  for (const std::string& path : options.trials_paths) {
    for (TrialRow& row : ReadTrialsCsv(path)) {
      ++by_source[row.source.empty() ? "unknown" : row.source];
      rows.push_back(std::move(row));
    }
  }
  if (by_source.size() > 1) {
    std::string counts;
    for (const auto& [source, n] : by_source) {
      counts += (counts.empty() ? "" : ", ") + std::to_string(n) + " " + source;
    }
    std::printf("pooled    %zu trials (%s): participants are named with their source\n",
                rows.size(), counts.c_str());
    for (TrialRow& row : rows) {
      row.participant = (row.source.empty() ? "unknown" : row.source) + "/" + row.participant;
    }
  }
  const StudySummary summary = AnalyzeTrials(rows);
  const fs::path out = options.out_dir;
  std::error_code error;
  fs::create_directories(out, error);
  if (error) throw InputError("--out " + out.string() + ": " + error.message());
  WriteFileAtomically(out / "summary.json", FormatSummaryJson(summary));
  std::vector<std::string> plots;
  std::string plot_error;
  try {
    plots = WriteBoxPlots(summary, out);
  } catch (const InputError& e) {
    plot_error = e.what();
  }
  WriteFileAtomically(out / "report.md", FormatStudyReport(summary, options.title, plots));
  std::printf("\n%-22s %14s %14s %9s   %s\n", "median (mean for time)", "unconstrained",
              "constrained", "p", "thesis");
  for (std::size_t m = 0; m < kStudyMetrics.size(); ++m) {
    const MetricSummary& s = summary.metrics[m];
    const ThesisResult& t = kThesisResults[m];
    const bool mean = m == 3;  // Table 4.2 gives mean times
    const char* p_is = !*t.p ? " (means)" : *t.p == '<' ? ", p " : ", p = ";
    std::printf("%-22s %14.3f %14.3f %9.4f   %g vs %g%s%s\n", kStudyMetrics[m],
                mean ? s.mean_unconstrained : s.median_unconstrained,
                mean ? s.mean_constrained : s.median_constrained, s.rank_sum.p_value,
                t.unconstrained, t.constrained, p_is, t.p);
  }
  std::printf("\nwrote     %s/{report.md, summary.json%s}\n", out.c_str(),
              plots.empty() ? ""
                            : ", collisions.png, collision_time_s.png, "
                              "healthy_removed_pct.png, task_time_s.png");
  if (!plot_error.empty()) throw InputError(plot_error);
  return 0;
}

}  // namespace keepout::apps
