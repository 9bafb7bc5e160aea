#include "apps/desk/desk_session.h"

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout::apps {
namespace {

namespace fs = std::filesystem;
using Kind = DeskEvent::Kind;

const NephrectomyTask& Task() {
  static const NephrectomyTask task(MakeNephrectomyScene());
  return task;
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("keepout_desk_session_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void TickFor(DeskSession* session, double seconds) {
  for (int i = 0; i < static_cast<int>(seconds / DeskSession::kTick + 0.5); ++i) session->Tick();
}

// P, then the outline round the arteries drawn with the button held (`per_vertex_s` a vertex),
// released: the lasso closes and the area is built.
void DrawArea(DeskSession* session, double per_vertex_s) {
  const std::vector<Eigen::Vector2d> outline = ArteryOutline(Task().left().object, 4.0, 1.0);
  session->Apply({.kind = Kind::kPointer});
  TickFor(session, 0.05);
  session->Apply({.kind = Kind::kMove, .px = outline.front()});
  TickFor(session, 0.05);
  session->Apply({.kind = Kind::kButton, .down = true});
  for (std::size_t i = 1; i <= outline.size(); ++i) {
    session->Apply({.kind = Kind::kMove, .px = outline[i % outline.size()]});
    TickFor(session, per_vertex_s);
  }
  session->Apply({.kind = Kind::kButton, .down = false});
}

// Two trials that run out of time: each appends its row (repetition 1, then 2 after R), to a
// CSV that `keepout analyze` reads.
TEST(DeskSessionTest, EachFinishedTrialAppendsItsRowAndRestartCountsOn) {
  const fs::path dir = TempDir("rows");
  DeskSessionOptions options;
  options.participant = "P07";
  options.modality = Modality::kUnconstrained;
  options.time_limit_s = 0.5;
  options.record_path = (dir / "trials.csv").string();
  DeskSession session(Task(), options);
  session.Apply({.kind = Kind::kMove, .px = {300, 250}});
  TickFor(&session, 0.6);
  ASSERT_TRUE(session.trial().finished());
  session.Apply({.kind = Kind::kRestart});
  EXPECT_EQ(session.repetition(), 2);
  EXPECT_FALSE(session.trial().finished());
  TickFor(&session, 0.6);
  session.Apply({.kind = Kind::kQuit});
  EXPECT_TRUE(session.quit());
  const std::vector<TrialRow> rows = ReadTrialsCsv(options.record_path);
  ASSERT_EQ(rows.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(rows[static_cast<std::size_t>(i)].participant, "P07");
    EXPECT_EQ(rows[static_cast<std::size_t>(i)].repetition, i + 1);
    EXPECT_EQ(rows[static_cast<std::size_t>(i)].modality, Modality::kUnconstrained);
    EXPECT_FALSE(rows[static_cast<std::size_t>(i)].completed);
    EXPECT_DOUBLE_EQ(rows[static_cast<std::size_t>(i)].task_time_s, 0.5);  // the limit
  }
  std::vector<std::string> messages = session.TakeMessages();
  // An unconstrained trial's console stays idle: one state line, then the rows.
  ASSERT_EQ(messages.size(), 6u);
  EXPECT_EQ(messages[0], "state: idle: unconstrained: no safety area");
  EXPECT_EQ(messages[1].rfind("unconstrained trial, repetition 1: P07: collisions 0", 0), 0u)
      << messages[1];
  EXPECT_EQ(messages[2], "  appended to " + options.record_path);
  EXPECT_EQ(messages[3], "unconstrained trial, repetition 2: started");
  EXPECT_EQ(messages[4].rfind("unconstrained trial, repetition 2: P07:", 0), 0u) << messages[4];
  fs::remove_all(dir);
}

TEST(DeskSessionTest, QuittingAnUnfinishedTrialWritesNoRow) {
  const fs::path dir = TempDir("quit");
  DeskSessionOptions options;
  options.record_path = (dir / "trials.csv").string();
  options.modality = Modality::kUnconstrained;
  DeskSession session(Task(), options);
  TickFor(&session, 0.2);
  session.Apply({.kind = Kind::kQuit});
  EXPECT_FALSE(fs::exists(options.record_path));
  EXPECT_EQ(session.TakeMessages(),
            (std::vector<std::string>{"state: idle: unconstrained: no safety area",
                                      "unconstrained trial, repetition 1: left unfinished, no "
                                      "row written"}));
  // And a restart of an unfinished trial keeps its number.
  DeskSession again(Task(), options);
  again.Apply({.kind = Kind::kRestart});
  EXPECT_EQ(again.repetition(), 1);
  fs::remove_all(dir);
}

// A session's recorded input, replayed without a window, gives the same trial rows: the events
// land on the ticks they were recorded on.
TEST(DeskSessionTest, ARecordedSessionReplaysToTheSameRows) {
  const fs::path dir = TempDir("replay");
  DeskSessionOptions options;
  options.modality = Modality::kConstrained;
  options.time_limit_s = 2.0;
  options.record_input_path = (dir / "input.txt").string();
  DeskSession live(Task(), options);
  // Draw round the arteries, then press into the area below the tumour until time is up.
  DrawArea(&live, 0.017);
  TickFor(&live, 0.3);
  ASSERT_EQ(live.trial().View().state, ConsoleState::kArmed);
  live.Apply({.kind = Kind::kMove, .px = {320, 345}});
  TickFor(&live, 0.4);
  live.Apply({.kind = Kind::kButton, .down = true});
  live.Apply({.kind = Kind::kWheel, .notches = 8});
  TickFor(&live, 2.2);
  ASSERT_TRUE(live.trial().finished());
  live.Apply({.kind = Kind::kQuit});
  live.Finish();
  ASSERT_EQ(live.rows().size(), 1u);

  DeskSessionOptions replay_options = options;
  replay_options.record_input_path.clear();
  DeskSession replay(Task(), replay_options);
  const std::vector<TrialRow> rows =
      ReplayDesk(&replay, ReadDeskInput(options.record_input_path), 0);
  ASSERT_EQ(rows.size(), 1u);
  const TrialRow& a = live.rows()[0];
  const TrialRow& b = rows[0];
  EXPECT_EQ(a.collisions, b.collisions);
  EXPECT_EQ(a.collision_time_s, b.collision_time_s);
  EXPECT_EQ(a.healthy_removed_pct, b.healthy_removed_pct);
  EXPECT_EQ(a.task_time_s, b.task_time_s);
  EXPECT_EQ(replay.trial().Result(0, 1).peak_force_N, live.trial().Result(0, 1).peak_force_N);
  EXPECT_GT(live.trial().Result(0, 1).peak_force_N, 0.1);  // the press met the wall
  EXPECT_EQ(replay.now_s(), live.now_s());
  fs::remove_all(dir);
}

TEST(DeskSessionTest, TheProtocolIsTrainingThenThreeOfEachInAShuffledOrder) {
  const std::vector<PlannedTrial> plan = ProtocolPlan(7);
  ASSERT_EQ(plan.size(), 7u);
  EXPECT_TRUE(plan[0].training);
  int count[2] = {0, 0};
  for (std::size_t i = 1; i < plan.size(); ++i) {
    EXPECT_FALSE(plan[i].training);
    EXPECT_EQ(plan[i].order, static_cast<int>(i));
    int& n = count[plan[i].modality == Modality::kConstrained ? 1 : 0];
    EXPECT_EQ(plan[i].repetition, ++n);  // each modality's repetitions in the order they come
  }
  EXPECT_EQ(count[0], 3);
  EXPECT_EQ(count[1], 3);
  // The order is the seed's alone, and the seeds give different orders.
  auto order = [](unsigned seed) {
    std::string o;
    for (const PlannedTrial& t : ProtocolPlan(seed))
      o += t.training ? 'T' : ModalityName(t.modality)[0];
    return o;
  };
  EXPECT_EQ(order(7), order(7));
  std::set<std::string> orders;
  for (unsigned seed = 1; seed <= 20; ++seed) orders.insert(order(seed));
  EXPECT_GE(orders.size(), 8u);  // 20 possible orders of CCCUUU
}

// A whole protocol at the desk: training (no row), then six trials, each run out of time and
// followed by R; the CSV holds the six rows in the plan's order.
TEST(DeskSessionTest, AProtocolRecordsSixRowsInItsOrder) {
  const fs::path dir = TempDir("protocol");
  DeskSessionOptions options;
  options.participant = "A";
  options.protocol = true;
  options.seed = 3;
  options.time_limit_s = 0.2;
  options.training_limit_s = 0.1;
  options.record_path = (dir / "trials.csv").string();
  DeskSession session(Task(), options);
  EXPECT_TRUE(session.planned().training);
  EXPECT_EQ(session.Label(), "training (no row)");
  const std::vector<std::string> first = session.TakeMessages();
  ASSERT_FALSE(first.empty());
  EXPECT_EQ(first[0].rfind("protocol: training (as long as you need, no row; R ends it), then ", 0),
            0u);
  session.Apply({.kind = Kind::kRestart});  // the training ends when the person says so
  const std::vector<PlannedTrial> plan = ProtocolPlan(3);
  for (std::size_t i = 1; i < plan.size(); ++i) {
    EXPECT_EQ(session.planned().order, static_cast<int>(i));
    EXPECT_EQ(session.Label(), "trial " + std::to_string(i) +
                                   " of 6: " + ModalityName(plan[i].modality) + ", repetition " +
                                   std::to_string(plan[i].repetition));
    // A constrained trial's clock starts once its area is armed.
    if (plan[i].modality == Modality::kConstrained) DrawArea(&session, 0.002);
    TickFor(&session, 0.3);
    ASSERT_TRUE(session.trial().finished()) << session.Label();
    if (i + 1 < plan.size()) {
      EXPECT_NE(session.Hint().find("R starts trial " + std::to_string(i + 1) + " of 6"),
                std::string::npos)
          << session.Hint();
      session.Apply({.kind = Kind::kRestart});
    }
  }
  EXPECT_TRUE(session.done());
  const std::vector<TrialRow> rows = ReadTrialsCsv(options.record_path);
  ASSERT_EQ(rows.size(), 6u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].order, static_cast<int>(i) + 1);
    EXPECT_EQ(rows[i].modality, plan[i + 1].modality);
    EXPECT_EQ(rows[i].repetition, plan[i + 1].repetition);
    EXPECT_EQ(rows[i].source, "person");
    EXPECT_EQ(rows[i].participant, "A");
  }
  const std::vector<std::string> messages = session.TakeMessages();
  EXPECT_EQ(messages.back().rfind("protocol done: 6 trials in " + options.record_path, 0), 0u)
      << messages.back();
  session.Apply({.kind = Kind::kRestart});  // nothing more to run
  EXPECT_TRUE(session.done());
  fs::remove_all(dir);
}

// --pixel-step reaches the trial's console: the area drawn at the desk is built on every 2nd
// pixel, and the armed line says so (at the default step 1 it does not).
TEST(DeskSessionTest, APixelStepBuildsTheDrawnAreaOnEveryNthPixel) {
  for (const int step : {1, 2}) {
    DeskSessionOptions options;
    options.participant = "P01";
    options.modality = Modality::kConstrained;
    options.time_limit_s = 30;
    options.pixel_step = step;
    DeskSession session(Task(), options);
    DrawArea(&session, 0.002);
    TickFor(&session, 0.3);
    ASSERT_EQ(session.trial().View().state, ConsoleState::kArmed) << "step " << step;
    std::string armed;
    for (const std::string& m : session.TakeMessages())
      if (m.rfind("state: armed", 0) == 0) armed = m;
    ASSERT_FALSE(armed.empty()) << "step " << step;
    EXPECT_EQ(armed.find("(every 2 pixels)") != std::string::npos, step == 2) << armed;
  }
}

TEST(DeskSessionTest, RefusesAnEmptyParticipantAndNoTime) {
  DeskSessionOptions options;
  options.participant = "";
  EXPECT_THROW(DeskSession(Task(), options), InputError);
  options.participant = "1";
  options.time_limit_s = 0;
  EXPECT_THROW(DeskSession(Task(), options), InputError);
}

}  // namespace
}  // namespace keepout::apps
