#include "keepout/study/study_analysis.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "keepout/common/error.h"
#include "keepout/study/box_plots.h"
#include "keepout/study/cut_plot.h"
#include "keepout/study/trial_table.h"

namespace keepout {
namespace {

TrialRow Row(const std::string& modality, const std::string& participant, int repetition,
             int collisions, double time, double healthy, double task, bool completed = true) {
  return {*ParseModality(modality),
          participant,
          repetition,
          collisions,
          time,
          healthy,
          task,
          completed,
          "",
          0};
}

// Three participants, two repetitions each; unconstrained means 3, 4, 5 collisions and
// constrained 0, 1, 2: U = 9 of 9, and the exact two-sided p is 2 / C(6, 3) = 0.1.
std::vector<TrialRow> Example() {
  return {Row("unconstrained", "P1", 1, 2, 1.0, 30, 40),
          Row("unconstrained", "P1", 2, 4, 3.0, 34, 44),
          Row("unconstrained", "P2", 1, 4, 2.0, 20, 50),
          Row("unconstrained", "P2", 2, 4, 2.0, 22, 52),
          Row("unconstrained", "P3", 1, 5, 6.0, 25, 30, false),
          Row("unconstrained", "P3", 2, 5, 4.0, 27, 36),
          Row("constrained", "P1", 1, 0, 0.0, 20, 38),
          Row("constrained", "P1", 2, 0, 0.0, 18, 34),
          Row("constrained", "P2", 1, 1, 0.5, 15, 45),
          Row("constrained", "P2", 2, 1, 0.5, 17, 41),
          Row("constrained", "P3", 1, 2, 1.0, 21, 30),
          Row("constrained", "P3", 2, 2, 1.5, 23, 33)};
}

TEST(TrialTableTest, RoundTripsAndReadsColumnsInAnyOrder) {
  std::vector<TrialRow> rows = Example();
  rows[0].source = "person";
  rows[0].order = 4;
  rows[1].source = "a, \"quoted\" source";
  const std::vector<TrialRow> back = ParseTrialsCsv(FormatTrialsCsv(rows));
  ASSERT_EQ(back.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(back[i].modality, rows[i].modality);
    EXPECT_EQ(back[i].participant, rows[i].participant);
    EXPECT_EQ(back[i].repetition, rows[i].repetition);
    EXPECT_EQ(back[i].collisions, rows[i].collisions);
    EXPECT_DOUBLE_EQ(back[i].collision_time_s, rows[i].collision_time_s);
    EXPECT_DOUBLE_EQ(back[i].healthy_removed_pct, rows[i].healthy_removed_pct);
    EXPECT_DOUBLE_EQ(back[i].task_time_s, rows[i].task_time_s);
    EXPECT_EQ(back[i].completed, rows[i].completed);
    EXPECT_EQ(back[i].source, rows[i].source);
    EXPECT_EQ(back[i].order, rows[i].order);
  }
  // A table without the source and order columns (written before they existed) reads with none.
  const std::vector<TrialRow> old = ParseTrialsCsv(
      "modality,participant,repetition,collisions,collision_time_s,healthy_removed_pct,"
      "task_time_s,completed\nconstrained,P1,1,0,0,20,38,true\n");
  ASSERT_EQ(old.size(), 1u);
  EXPECT_EQ(old[0].source, "");
  EXPECT_EQ(old[0].order, 0);
  // Every value comes back as the same double, not rounded to six digits (101.2345678 s was
  // written as 101.235), however small or large.
  std::vector<TrialRow> exact = rows;
  exact[0].task_time_s = 101.2345678901234;
  exact[1].collision_time_s = 1.0 / 3.0;
  exact[2].healthy_removed_pct = 1.1e38;
  exact[3].task_time_s = 5e-324;
  const std::vector<TrialRow> exact_back = ParseTrialsCsv(FormatTrialsCsv(exact));
  EXPECT_EQ(exact_back[0].task_time_s, exact[0].task_time_s);
  EXPECT_EQ(exact_back[1].collision_time_s, exact[1].collision_time_s);
  EXPECT_EQ(exact_back[2].healthy_removed_pct, exact[2].healthy_removed_pct);
  EXPECT_EQ(exact_back[3].task_time_s, exact[3].task_time_s);
  // Names that need quoting come back as they were: a comma, a quote, a CR (it was dropped),
  // spaces at the ends (they were trimmed). A line break cannot be written.
  std::vector<TrialRow> odd = rows;
  const char* names[] = {"a,b", "say \"hi\"", "carriage\rreturn", " padded\t"};
  for (std::size_t i = 0; i < 4; ++i) odd[i].participant = names[i];
  const std::vector<TrialRow> odd_back = ParseTrialsCsv(FormatTrialsCsv(odd));
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(odd_back[i].participant, names[i]);
  odd[0].participant = "two\nlines";
  EXPECT_THROW(FormatTrialsCsv(odd), InputError);
  // A recorded study with its own column order, an extra column, a quoted name, no repetition.
  const std::vector<TrialRow> recorded = ParseTrialsCsv(
      "participant,notes,task_time_s,modality,collisions,collision_time_s,healthy_removed_pct\n"
      "\"Rossi, M.\",left-handed,41.5,unconstrained,2,3.5,28.0\r\n\n"
      "\"Rossi, M.\",,33.0,constrained,0,0,19.5\n");
  ASSERT_EQ(recorded.size(), 2u);
  EXPECT_EQ(recorded[0].participant, "Rossi, M.");
  EXPECT_EQ(recorded[1].modality, Modality::kConstrained);
  EXPECT_DOUBLE_EQ(recorded[0].task_time_s, 41.5);
  EXPECT_TRUE(recorded[0].completed);
}

TEST(TrialTableTest, RejectsMalformedRowsByLineAndColumn) {
  auto message = [](const std::string& text) {
    try {
      ParseTrialsCsv(text, "t.csv");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string header =
      "modality,participant,collisions,collision_time_s,healthy_removed_pct,task_time_s\n";
  EXPECT_NE(message("").find("empty"), std::string::npos);
  EXPECT_NE(message("modality,participant\n").find("no 'collisions' column"), std::string::npos);
  EXPECT_NE(message(header).find("no trials"), std::string::npos);
  EXPECT_NE(message(header + "free,1,0,0,1,2\n").find("line 2: modality 'free'"),
            std::string::npos);
  EXPECT_NE(message(header + "constrained,1,1.5,0,1,2\n").find("not a whole number"),
            std::string::npos);
  EXPECT_NE(message(header + "constrained,1,1,nan,1,2\n").find("collision_time_s 'nan'"),
            std::string::npos);
  EXPECT_NE(message(header + "constrained,1,1,0,-300,2\n").find("healthy_removed_pct '-300'"),
            std::string::npos);
  EXPECT_NE(message(header + "constrained,1,1,0\n").find("no 'healthy_removed_pct' value"),
            std::string::npos);
}

TEST(StudyAnalysisTest, AveragesRepetitionsThenComparesModalities) {
  const StudySummary s = AnalyzeTrials(Example());
  EXPECT_EQ(s.participants.size(), 3u);
  EXPECT_EQ(s.trials, 12u);
  EXPECT_EQ(s.incomplete, 1u);
  const MetricSummary& c = s["collisions"];
  EXPECT_EQ(c.unconstrained, (std::vector<double>{3, 4, 5}));
  EXPECT_EQ(c.constrained, (std::vector<double>{0, 1, 2}));
  EXPECT_DOUBLE_EQ(c.median_unconstrained, 4);
  EXPECT_DOUBLE_EQ(c.median_constrained, 1);
  EXPECT_DOUBLE_EQ(c.rank_sum.u_x, 9);
  EXPECT_TRUE(c.rank_sum.exact);
  EXPECT_NEAR(c.rank_sum.p_value, 0.1, 1e-12);
  // Healthy tissue: means 32, 21, 26 against 19, 16, 22 (medians 26 and 19; U = 8, one
  // arrangement in 20 beats it on each side, p = 4/20).
  const MetricSummary& h = s["healthy_removed_pct"];
  EXPECT_DOUBLE_EQ(h.median_unconstrained, 26);
  EXPECT_DOUBLE_EQ(h.median_constrained, 19);
  EXPECT_DOUBLE_EQ(h.rank_sum.u_x, 8);
  EXPECT_NEAR(h.rank_sum.p_value, 0.2, 1e-12);
  const MetricSummary& t = s["task_time_s"];
  EXPECT_DOUBLE_EQ(t.mean_unconstrained, (42 + 51 + 33) / 3.0);
  EXPECT_DOUBLE_EQ(t.mean_constrained, (36 + 43 + 31.5) / 3.0);
  ASSERT_TRUE(c.lilliefors.has_value());
  EXPECT_THROW(AnalyzeTrials({Row("constrained", "P1", 1, 0, 0, 1, 2)}), InputError);
}

TEST(StudyAnalysisTest, SummaryJsonHasTheContractedSchema) {
  std::vector<TrialRow> rows = Example();
  for (TrialRow& r : rows) r.collision_time_s = 0;  // no spread: Lilliefors is undefined
  const nlohmann::json json = nlohmann::json::parse(FormatSummaryJson(AnalyzeTrials(rows)));
  ASSERT_TRUE(json.contains("metrics"));
  for (const char* metric : kStudyMetrics) {
    const auto& m = json["metrics"][metric];
    for (const char* key : {"median_unconstrained", "median_constrained", "mean_unconstrained",
                            "mean_constrained", "p_value"}) {
      EXPECT_TRUE(m[key].is_number()) << metric << " " << key;
    }
    EXPECT_TRUE(m.contains("lilliefors_p")) << metric;
  }
  EXPECT_TRUE(json["metrics"]["collision_time_s"]["lilliefors_p"].is_null());
  EXPECT_TRUE(json["metrics"]["collisions"]["lilliefors_p"].is_number());
  EXPECT_DOUBLE_EQ(json["metrics"]["collision_time_s"]["p_value"].get<double>(), 1.0);
  EXPECT_EQ(json["participants"].get<int>(), 3);
}

TEST(StudyAnalysisTest, ReportPutsTheThesisBesideOurs) {
  const std::string report = FormatStudyReport(AnalyzeTrials(Example()), "Study", {"c.png"});
  const std::string table_row =
      "| Number of collisions | 4.0000 | 1.0000 | 0.1000 | 1.7500 | 0.5000 | < 0.001 | yes | no |";
  for (const std::string& expected :
       {table_row, std::string("4.2015"), std::string("0.7835"), std::string("29.09"),
        std::string("20.25"), std::string("40.7951"), std::string("32.6393"),
        std::string("![c.png](c.png)"), std::string("| P3 |")}) {
    EXPECT_NE(report.find(expected), std::string::npos) << expected << "\n" << report;
  }
}

TEST(BoxPlotsTest, GnuplotDrawsOnePngPerMetric) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "keepout_box_plots";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const StudySummary summary = AnalyzeTrials(Example());
  // A missing plotting tool is a clear error that leaves no half-written PNG.
  try {
    WriteBoxPlots(summary, dir, "keepout-no-such-gnuplot");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("install gnuplot"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "collisions.png"));
  if (std::system("gnuplot --version > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "gnuplot is not installed (scripts/install-deps.sh installs gnuplot-nox)";
  }
  const std::vector<std::string> files = WriteBoxPlots(summary, dir);
  ASSERT_EQ(files.size(), 4u);
  for (const std::string& f : files) {
    std::ifstream in(dir / f, std::ios::binary);
    char magic[8] = {};
    in.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << f;
    EXPECT_GT(std::filesystem::file_size(dir / f), 2000u) << f;
    EXPECT_FALSE(std::filesystem::exists(dir / (f + ".tmp")));
  }
  std::filesystem::remove_all(dir);
}

TEST(CutPlotTest, DrawsTheTumourAndTheCuts) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "keepout_cut_plot";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::vector<PlotPath> paths = {{"tumour", {}, "#d4a017"}, {"cut", {}, "#2471a3"}};
  for (int k = 0; k <= 360; ++k) {
    const double a = k * 3.14159265358979 / 180;
    paths[0].points.emplace_back(0.009 * std::cos(a), 0.009 * std::sin(a));
    paths[1].points.emplace_back(0.010 * std::cos(a), 0.010 * std::sin(a));
  }
  EXPECT_THROW(WriteCutPathsPlot(dir, "cuts.png", {}, "t"), InputError);
  EXPECT_THROW(WriteCutPathsPlot(dir, "cuts.png", paths, "t", "keepout-no-such-gnuplot"),
               InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "cuts.png"));
  if (std::system("gnuplot --version > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "gnuplot is not installed (scripts/install-deps.sh installs gnuplot-nox)";
  }
  WriteCutPathsPlot(dir, "cuts.png", paths, "Cuts");
  EXPECT_GT(std::filesystem::file_size(dir / "cuts.png"), 2000u);
  // The data file holds the paths in millimetres, one block each.
  std::ifstream data(dir / "cuts.dat");
  std::string line, first_row;
  while (std::getline(data, line) && (line.empty() || line[0] == '#')) {
  }
  EXPECT_EQ(line, "9.0000 0.0000");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace keepout
