// `keepout study` and `keepout analyze`: the thesis's user study (§4.2-4.3) in simulation, and
// its statistics on any trials table, simulated or recorded.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "apps/commands.h"
#include "apps/trial_output.h"

#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"
#include "keepout/sim/nephrectomy_trial.h"
#include "keepout/study/box_plots.h"
#include "keepout/study/study_analysis.h"
#include "keepout/study/trial_table.h"

namespace keepout::apps {

int RunStudy(const StudyOptions& options) {
  namespace fs = std::filesystem;
  if (options.participants < 2) throw InputError("--participants must be at least 2");
  if (options.repetitions < 1) throw InputError("--repetitions must be at least 1");
  if (!(options.time_limit_s > 0)) throw InputError("--time-limit must be > 0 seconds");
  const fs::path out = options.out_dir;
  std::error_code error;
  fs::create_directories(out, error);
  if (error) throw InputError("--out " + out.string() + ": " + error.message());

  const auto start = std::chrono::steady_clock::now();
  const NephrectomyTask task = MakeTask(options.scene);
  TrialConfig config;
  config.time_limit_s = options.time_limit_s;
  // The protocol: each participant does every repetition of both modalities.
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
  std::printf("study     %d participants x %d repetitions x 2 modalities = %zu trials (seed %u)\n",
              options.participants, options.repetitions, jobs.size(), options.seed);
  std::vector<TrialResult> results(jobs.size());
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex progress;
  std::exception_ptr failure;
  auto worker = [&] {
    for (std::size_t i = next++; i < jobs.size(); i = next++) {
      try {
        results[i] = task.Run(jobs[i].modality, jobs[i].participant, jobs[i].repetition, config);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(progress);
        if (!failure) failure = std::current_exception();
      }
      const std::lock_guard<std::mutex> lock(progress);
      Progress("trials   ", ++done, jobs.size());
    }
  };
  const unsigned threads = options.threads > 0 ? static_cast<unsigned>(options.threads)
                                               : std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  std::vector<TrialRow> rows;
  rows.reserve(results.size());
  for (const TrialResult& r : results) rows.push_back(ToRow(r));
  WriteTrialsCsv(out / "trials.csv", rows);
  std::printf("trials    %s/trials.csv (%.1f s on %u threads)\n", out.c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
              threads);
  AnalyzeOptions analyze;
  analyze.trials_path = (out / "trials.csv").string();
  analyze.out_dir = out.string();
  analyze.title = "keepout study: " + std::to_string(options.participants) +
                  " simulated participants, " + std::to_string(options.repetitions) +
                  " repetitions (seed " + std::to_string(options.seed) + ")";
  return RunAnalyze(analyze);
}

int RunAnalyze(const AnalyzeOptions& options) {
  namespace fs = std::filesystem;
  const std::vector<TrialRow> rows = ReadTrialsCsv(options.trials_path);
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
