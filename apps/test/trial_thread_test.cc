#include "apps/desk/trial_thread.h"

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace keepout::apps {
namespace {

using Kind = DeskEvent::Kind;

const NephrectomyTask& Task() {
  static const NephrectomyTask task(MakeNephrectomyScene());
  return task;
}

// Takes snapshots, as the window does, until `done` says so or a generous time passes (the
// trial runs in real time; nothing here depends on how fast).
template <typename Done>
Snapshot TakeUntil(TrialThread* trial, std::vector<std::string>* messages, Done done) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (true) {
    Snapshot s = trial->Take();
    for (std::string& m : s.messages) messages->push_back(std::move(m));
    if (done(s) || std::chrono::steady_clock::now() > give_up) return s;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

bool Said(const std::vector<std::string>& messages, const std::string& prefix) {
  for (const std::string& m : messages) {
    if (m.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

// The window's side and the trial's thread, as keepout interactive runs them (and under TSan):
// input events sent from this thread draw the area, the trial's thread arms it, and Esc ends it.
TEST(TrialThreadTest, EventsFromTheWindowDrawTheAreaOnTheTrialsThread) {
  DeskSession session(Task(), DeskSessionOptions{});
  std::vector<std::string> messages;
  {
    TrialThread trial(&session, {});
    const auto now = [] { return std::chrono::steady_clock::now(); };
    const std::vector<Eigen::Vector2d> outline = ArteryOutline(Task().left().object, 4.0, 1.0);
    trial.Send({.kind = Kind::kPointer}, now());
    trial.Send({.kind = Kind::kMove, .px = outline.front()}, now());
    TakeUntil(&trial, &messages, [](const Snapshot& s) { return s.view.overlay.has_pointer; });
    trial.Send({.kind = Kind::kButton, .down = true}, now());
    for (std::size_t i = 1; i <= outline.size(); ++i) {
      trial.Send({.kind = Kind::kMove, .px = outline[i % outline.size()]}, now());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    trial.Send({.kind = Kind::kButton, .down = false}, now());
    const Snapshot armed = TakeUntil(
        &trial, &messages, [](const Snapshot& s) { return s.view.state == ConsoleState::kArmed; });
    EXPECT_EQ(armed.view.state, ConsoleState::kArmed) << armed.view.reason;
    EXPECT_FALSE(armed.view.overlay.region_C.empty());
    EXPECT_EQ(armed.label, "constrained trial, repetition 1");
    EXPECT_FALSE(trial.TakeApplied().empty());  // the moves, each with the tick it landed on
    trial.Send({.kind = Kind::kQuit}, now());
    const Snapshot quit = TakeUntil(&trial, &messages, [](const Snapshot& s) { return s.quit; });
    EXPECT_TRUE(quit.quit);
  }
  EXPECT_TRUE(session.quit());
  EXPECT_TRUE(Said(messages, "state: drawing: pointer mode")) << messages.size();
  EXPECT_TRUE(Said(messages, "state: armed: safety area armed"));
}

// A script played by the trial's thread lands on the ticks it names: the trial it gives is the
// headless replay's.
TEST(TrialThreadTest, AScriptPlaysOnItsTicksAsTheHeadlessReplayDoes) {
  DeskSessionOptions options;
  options.modality = Modality::kUnconstrained;
  options.time_limit_s = 0.3;
  const std::vector<DeskEvent> script = ParseDeskInput(
      "0.01 move 320 330\n0.05 button down\n0.1 move 330 331\n0.2 wheel 3\n0.25 move 300 329\n");
  DeskSession threaded(Task(), options);
  std::vector<std::string> messages;
  {
    TrialThread trial(&threaded, script);
    TakeUntil(&trial, &messages,
              [&](const Snapshot&) { return Said(messages, "unconstrained trial"); });
    trial.Send({.kind = Kind::kQuit}, std::chrono::steady_clock::now());
    TakeUntil(&trial, &messages, [](const Snapshot& s) { return s.quit; });
  }
  ASSERT_EQ(threaded.rows().size(), 1u);
  DeskSession replayed(Task(), options);
  const std::vector<TrialRow> rows = ReplayDesk(&replayed, script, 1.0);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].collisions, threaded.rows()[0].collisions);
  EXPECT_EQ(rows[0].collision_time_s, threaded.rows()[0].collision_time_s);
  EXPECT_EQ(rows[0].healthy_removed_pct, threaded.rows()[0].healthy_removed_pct);
  EXPECT_EQ(replayed.trial().Result(0, 1).max_penetration_m,
            threaded.trial().Result(0, 1).max_penetration_m);
}

}  // namespace
}  // namespace keepout::apps
