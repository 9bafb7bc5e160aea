#include "keepout/sim/desk_input.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/sim/virtual_endoscope.h"

namespace keepout {
namespace {

using Kind = DeskEvent::Kind;

TEST(DeskInputTest, ReadsEveryEvent) {
  const std::vector<DeskEvent> events = ParseDeskInput(
      "# keepout desk input 1\n"
      "0 move 320 240.5\n"
      "\n"
      "0.5 button down   # drawing\n"
      "0.9\tbutton up\r\n"
      "1.0 wheel -3\n"
      "1.1 clutch down\n"
      "1.1 clutch up\n"
      "1.2 key p\n1.3 key c\n1.4 key r\n1.5 key esc",
      "script");
  const std::vector<DeskEvent> expected = {{.t_s = 0, .kind = Kind::kMove, .px = {320, 240.5}},
                                           {.t_s = 0.5, .kind = Kind::kButton, .down = true},
                                           {.t_s = 0.9, .kind = Kind::kButton, .down = false},
                                           {.t_s = 1.0, .kind = Kind::kWheel, .notches = -3},
                                           {.t_s = 1.1, .kind = Kind::kClutch, .down = true},
                                           {.t_s = 1.1, .kind = Kind::kClutch, .down = false},
                                           {.t_s = 1.2, .kind = Kind::kPointer},
                                           {.t_s = 1.3, .kind = Kind::kClear},
                                           {.t_s = 1.4, .kind = Kind::kRestart},
                                           {.t_s = 1.5, .kind = Kind::kQuit}};
  EXPECT_EQ(events, expected);
  // Our writer's text reads back to the same events, bit for bit.
  std::vector<DeskEvent> odd = expected;
  odd[0].px = {1.0 / 3.0, 479.99999999999994};
  odd[1].t_s = 0.1 + 0.2;
  EXPECT_EQ(ParseDeskInput(FormatDeskInput(odd)), odd);
  EXPECT_TRUE(ParseDeskInput("").empty());
}

TEST(DeskInputTest, NamesTheLineAndTheProblem) {
  auto error = [](const std::string& text) {
    try {
      ParseDeskInput(text, "s.txt");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error("0 move 1 2\n0.5 jump\n"),
            "s.txt: line 2: unknown event 'jump' (move, button, wheel, clutch, key)");
  EXPECT_EQ(error("1 key p\n0.5 key p\n"),
            "s.txt: line 2: times must not decrease (0.5 after an event later)");
  EXPECT_EQ(error("nan move 1 2"),
            "s.txt: line 1: expected a time in seconds (a finite number, not negative) first, "
            "got 'nan'");
  EXPECT_EQ(error("-1 key p"),
            "s.txt: line 1: expected a time in seconds (a finite number, not negative) first, "
            "got '-1'");
  EXPECT_EQ(error("0 move 1"), "s.txt: line 1: expected 'T move X Y'");
  EXPECT_EQ(error("0 move 1 inf"),
            "s.txt: line 1: move: expected two finite pixel coordinates within ±100000");
  EXPECT_EQ(error("0 button sideways"), "s.txt: line 1: expected 'T button down|up'");
  EXPECT_EQ(error("0 wheel 1.5"),
            "s.txt: line 1: wheel: expected a whole number of notches within ±1000");
  EXPECT_EQ(error("0 key x"), "s.txt: line 1: key: expected p, c, r or esc, got 'x'");
  EXPECT_EQ(error("0"),
            "s.txt: line 1: expected an event after the time (move, button, wheel, clutch, key)");
  try {
    ReadDeskInput("/nonexistent/input.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/input.txt: cannot open the input script");
  }
}

TEST(DeskInputTest, APlayerAppliesWhatIsDueAndStopsAtRestartOrQuit) {
  DeskInputPlayer player(
      ParseDeskInput("0 move 10 20\n0.1 button down\n0.2 wheel 2\n0.2 wheel 1\n0.3 clutch down\n"
                     "0.4 key r\n0.5 move 30 40\n0.6 key esc\n"));
  DeskControls controls;
  EXPECT_FALSE(player.PlayUntil(0.25, &controls, nullptr));
  EXPECT_EQ(controls.cursor_px, Eigen::Vector2d(10, 20));
  EXPECT_TRUE(controls.button);
  EXPECT_EQ(controls.wheel_notches, 3);
  EXPECT_FALSE(controls.clutch);
  EXPECT_EQ(player.PlayUntil(1.0, &controls, nullptr), Kind::kRestart);
  EXPECT_TRUE(controls.clutch);
  EXPECT_EQ(controls.cursor_px, Eigen::Vector2d(10, 20));  // after R: not yet
  EXPECT_EQ(player.PlayUntil(1.0, &controls, nullptr), Kind::kQuit);
  EXPECT_EQ(controls.cursor_px, Eigen::Vector2d(30, 40));
  EXPECT_TRUE(player.done());
  EXPECT_DOUBLE_EQ(player.end_s(), 0.6);
}

// A script that draws the safety area drives a real trial to armed, and the same script written
// out and read back gives the same trial.
TEST(DeskInputTest, AScriptDrawsTheAreaAndReplaysToTheSameTrial) {
  static const NephrectomyTask task(MakeNephrectomyScene());
  const std::vector<Eigen::Vector2d> outline = ArteryOutline(task.left().object, 4.0, 1.0);
  std::vector<DeskEvent> events;
  double t = 0.05;
  events.push_back({.t_s = t, .kind = Kind::kPointer});
  events.push_back({.t_s = t += 0.05, .kind = Kind::kMove, .px = outline.front()});
  events.push_back({.t_s = t += 0.05, .kind = Kind::kButton, .down = true});
  for (std::size_t i = 1; i <= outline.size(); ++i) {  // at the display's 60 Hz
    const Eigen::Vector2d& a = outline[i - 1];
    const Eigen::Vector2d& b = outline[i % outline.size()];
    const int steps = std::max(1, static_cast<int>((b - a).norm() / 4));
    for (int k = 1; k <= steps; ++k) {
      events.push_back({.t_s = t += 1.0 / 60, .kind = Kind::kMove, .px = a + (b - a) * k / steps});
    }
  }
  events.push_back({.t_s = t += 0.05, .kind = Kind::kButton, .down = false});
  // Then the tool pressed into the tissue below the tumour, into the area.
  events.push_back({.t_s = t += 0.5, .kind = Kind::kMove, .px = {320, 345}});
  events.push_back({.t_s = t += 0.5, .kind = Kind::kButton, .down = true});
  events.push_back({.t_s = t += 0.01, .kind = Kind::kWheel, .notches = 8});
  const double end = t + 2.0;

  auto run = [&](const std::vector<DeskEvent>& script) {
    DeskTrial trial(task, Modality::kConstrained);
    DeskInputPlayer player(script);
    DeskControls controls;
    while (trial.time_s() < end) {
      player.PlayUntil(trial.time_s() + 1e-3, &controls, &trial);
      trial.Tick(controls);
    }
    return std::make_pair(trial.View(), trial.Result(1, 1));
  };
  const auto [view, result] = run(events);
  EXPECT_EQ(view.state, ConsoleState::kArmed) << view.reason;
  EXPECT_GT(result.volume_points, 1000u);
  EXPECT_GT(result.peak_force_N, 0.1);  // the pressed tool met the wall
  const auto [again_view, again] = run(ParseDeskInput(FormatDeskInput(events)));
  EXPECT_EQ(again.volume_points, result.volume_points);
  EXPECT_EQ(again.peak_force_N, result.peak_force_N);
  EXPECT_EQ(again.max_penetration_m, result.max_penetration_m);
  EXPECT_EQ(again_view.overlay.tool_C, view.overlay.tool_C);
}

}  // namespace
}  // namespace keepout
