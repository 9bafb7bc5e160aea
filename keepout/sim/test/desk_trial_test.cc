#include "keepout/sim/desk_trial.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/pointer/lasso_pointer.h"
#include "keepout/sim/virtual_endoscope.h"

namespace keepout {
namespace {

constexpr double kPi = 3.14159265358979323846;

const NephrectomyTask& Task() {
  static const NephrectomyTask task(MakeNephrectomyScene());
  return task;
}

// A person at the desk, as a test scripts one: the controls held for each tick.
class Person {
 public:
  explicit Person(DeskTrial* trial) : trial_(trial) {}
  DeskControls controls;
  void Wait(double seconds) {
    for (int i = 0; i < Ticks(seconds) && !trial_->finished(); ++i) trial_->Tick(controls);
  }
  void Key(DeskKey key) {
    trial_->Press(key);
    trial_->Tick(controls);
  }
  // The cursor glides to `to` at `px_per_s`.
  void MoveTo(const Eigen::Vector2d& to, double px_per_s) {
    const Eigen::Vector2d from = controls.cursor_px;
    const int n = std::max(1, Ticks((to - from).norm() / px_per_s));
    for (int i = 1; i <= n && !trial_->finished(); ++i) {
      controls.cursor_px = from + (to - from) * (static_cast<double>(i) / n);
      trial_->Tick(controls);
    }
  }
  // Draws a closed outline in pointer mode: P, to its first vertex, the button held round it,
  // released (the lasso closes, the area is built and armed, and pointer mode ends).
  void DrawArea(const std::vector<Eigen::Vector2d>& outline) {
    Key(DeskKey::kPointer);
    MoveTo(outline.front(), 400);
    controls.button = true;
    for (std::size_t i = 1; i <= outline.size(); ++i) MoveTo(outline[i % outline.size()], 250);
    controls.button = false;
    Wait(0.05);
  }

 private:
  static int Ticks(double seconds) { return static_cast<int>(std::ceil(seconds / 1e-3)); }
  DeskTrial* trial_;
};

Eigen::Vector2d Pixel(const Eigen::Vector3d& p_C) { return Task().rig().left.Project(p_C); }

// The pixel of the site plane's point `r` from the tumour's centre in direction theta.
Eigen::Vector2d AroundTumour(double theta, double r) {
  const NephrectomyScene& scene = Task().scene();
  const Eigen::Vector2d uv =
      Task().map().tumour_centre + r * Eigen::Vector2d(std::cos(theta), std::sin(theta));
  return Pixel(scene.FromPlane(uv));
}

double TumourEdge(double theta) {
  int k = static_cast<int>(std::lround(theta * 180 / kPi)) % 360;
  if (k < 0) k += 360;
  return Task().map().tumour_radius[static_cast<std::size_t>(k)];
}

// The cut a careful person makes: round the tumour at `margin` from its edge (at most the
// passage's middle), the button held, at about 3 mm/s.
void CutAround(Person* person, double margin) {
  const double start = kPi / 2;
  auto at = [&](double theta) {
    int k = static_cast<int>(std::lround(theta * 180 / kPi)) % 360;
    if (k < 0) k += 360;
    const double passage = Task().map().passage[static_cast<std::size_t>(k)];
    const double m = std::isfinite(passage) ? std::min(margin, 0.5 * passage) : margin;
    return AroundTumour(theta, TumourEdge(theta) + m);
  };
  person->MoveTo(at(start), 400);
  person->Wait(0.2);
  person->controls.button = true;
  person->Wait(0.2);
  for (int deg = 1; deg <= 370; ++deg) person->MoveTo(at(start + deg * kPi / 180), 30);
  person->controls.button = false;
}

TEST(DeskTrialTest, TheMasterForAPixelPutsThePointerOnIt) {
  PointerConfig config;
  config.workspace = MasterWorkspace::RightMtm();
  LassoPointer pointer(config);
  double t = 0;
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(12.5, 400), Eigen::Vector2d(320, 240),
                                   Eigen::Vector2d(639, 0), Eigen::Vector2d(100.25, 77.75)}) {
    const PointerUpdate update =
        pointer.Update({.time_s = t += 0.01, .p_M = DeskTrial::MasterForPixel(config, px)});
    EXPECT_NEAR((update.pixel - px).norm(), 0, 1e-9) << px.transpose();
  }
  // The closed form at the corners: the workspace's x_max is the image's left column (HRSV's x
  // points to the operator's left), y_max its top row.
  const Eigen::Vector3d top_left = DeskTrial::MasterForPixel(config, {0, 0});
  EXPECT_NEAR(top_left.x(), config.workspace.x_max_m, 1e-12);
  EXPECT_NEAR(top_left.y(), config.workspace.y_max_m, 1e-12);
}

TEST(DeskTrialTest, APersonDrawsTheAreaThenCutsTheTumourOut) {
  TrialConfig config;
  config.time_limit_s = 60;
  DeskTrial trial(Task(), Modality::kConstrained, config);
  Person person(&trial);
  person.Wait(0.1);
  EXPECT_FALSE(trial.View().task_running);
  EXPECT_EQ(trial.View().hint, "draw the safety area first: press P");
  person.DrawArea(ArteryOutline(Task().left().object, 8.0, 1.0));
  const DeskView armed = trial.View();
  ASSERT_EQ(armed.state, ConsoleState::kArmed) << armed.reason;
  ASSERT_TRUE(armed.task_running);
  EXPECT_GT(armed.overlay.region_C.size(), 1000u);
  ASSERT_EQ(armed.overlay.outlines_C.size(), 1u);
  const double drawn_at = trial.time_s();

  CutAround(&person, 0.0012);
  ASSERT_TRUE(trial.finished());
  const TrialResult result = trial.Result(7, 2);
  EXPECT_TRUE(result.completed);
  EXPECT_EQ(result.participant, 7);
  EXPECT_EQ(result.repetition, 2);
  EXPECT_EQ(result.modality, Modality::kConstrained);
  EXPECT_LT(result.drawing_time_s, drawn_at);
  // The task's clock is the cut's alone: it starts when the area is armed.
  EXPECT_NEAR(result.task_time_s + result.drawing_time_s, trial.time_s(), 1e-9);
  EXPECT_GT(result.volume_points, 1000u);
  EXPECT_FALSE(result.cut_tumour);
  // Healthy tissue removed, against the closed form of the path aimed at: the polygon of
  // the tumour's edge pushed out by the margin (the hand's lag shortens it a little).
  double aimed = 0;
  for (int k = 0; k < 360; ++k) {
    const double passage = Task().map().passage[static_cast<std::size_t>(k)];
    const double m = std::isfinite(passage) ? std::min(0.0012, 0.5 * passage) : 0.0012;
    const double r = Task().map().tumour_radius[static_cast<std::size_t>(k)] + m;
    aimed += 0.5 * r * r * kPi / 180;
  }
  const double expected = (aimed - Task().map().tumour_area_m2) / Task().map().tumour_area_m2 * 100;
  EXPECT_NEAR(result.healthy_removed_pct, expected, 0.25 * expected);
  EXPECT_GT(result.healthy_removed_pct, 0);
}

// A person pressing down into the artery below the tumour (the wheel turned 10 notches: 1.6 mm
// under what the camera sees), in each modality and with the force switched off: the constraint
// holds the jaws near the solid's surface, where the hand and the wall balance, and it is the force
// that does it.
struct Pressed {
  double penetration_m, peak_force_N, tool_depth_m;
};
Pressed PressIntoTheArtery(Modality modality, bool force) {
  TrialConfig config;
  config.time_limit_s = 30;
  config.force = force;
  DeskTrial trial(Task(), modality, config);
  Person person(&trial);
  if (modality == Modality::kConstrained) {
    person.DrawArea(ArteryOutline(Task().left().object, 3.0, 1.0));
    EXPECT_EQ(trial.View().state, ConsoleState::kArmed);
  }
  const double below = -kPi / 2;
  // The artery's centre line: its wall is passage_below (1.5 mm) from the tumour's edge, and its
  // radius is 1.2 mm.
  const Eigen::Vector2d over = AroundTumour(below, TumourEdge(below) + 0.0015 + 0.0012);
  person.MoveTo(over, 400);
  person.Wait(1.0);
  // What the camera sees there: the artery's top.
  const PointCloud& cloud = Task().left().cloud;
  const Eigen::Vector3d top =
      cloud.points[static_cast<std::size_t>(std::lround(over.y())) * cloud.width +
                   static_cast<std::size_t>(std::lround(over.x()))]
          .cast<double>();
  person.controls.wheel_notches = 10;
  person.controls.button = true;
  person.Wait(3.0);
  const TrialResult r = trial.Result(1, 1);
  const Eigen::Vector3d tool = trial.View().overlay.tool_C;
  return {r.max_penetration_m, r.peak_force_N, (tool - top).dot(top.normalized())};
}

TEST(DeskTrialTest, TheForceHoldsAPersonsPressOutOfTheArtery) {
  const Pressed free = PressIntoTheArtery(Modality::kUnconstrained, true);
  const Pressed constrained = PressIntoTheArtery(Modality::kConstrained, true);
  const Pressed no_force = PressIntoTheArtery(Modality::kConstrained, false);
  std::printf("tip depth / jaws in the artery / peak force: free %.5f / %.5f / %.3f, "
              "constrained %.5f / %.5f / %.3f, no force %.5f / %.5f / %.3f\n",
              free.tool_depth_m, free.penetration_m, free.peak_force_N, constrained.tool_depth_m,
              constrained.penetration_m, constrained.peak_force_N, no_force.tool_depth_m,
              no_force.penetration_m, no_force.peak_force_N);
  // Unconstrained, the tip goes where the hand means it: 1.6 mm under the artery's top.
  EXPECT_NEAR(free.tool_depth_m, 0.0016, 0.0001);
  EXPECT_EQ(free.peak_force_N, 0);
  // Constrained, the wall stops the tip at less than half of that (the hand on the master, 150 N/m,
  // against kp through the motion scale, on a wall whose normal leans off the line of sight),
  // and the jaws go less deep into the artery.
  EXPECT_LT(constrained.tool_depth_m, 0.55 * free.tool_depth_m);
  EXPECT_LT(constrained.penetration_m, free.penetration_m - 0.0002);
  EXPECT_GT(constrained.peak_force_N, 0.5);
  EXPECT_LE(constrained.peak_force_N, 4.0 + 1e-9);
  // The ablation: the area without its force protects nothing.
  EXPECT_NEAR(no_force.penetration_m, free.penetration_m, 1e-5);
  EXPECT_NEAR(no_force.tool_depth_m, free.tool_depth_m, 1e-5);
}

TEST(DeskTrialTest, TheClutchHoldsTheToolWhileTheCursorMovesOn) {
  DeskTrial trial(Task(), Modality::kUnconstrained);
  Person person(&trial);
  const Eigen::Vector2d a(300, 250), b(360, 250);
  person.MoveTo(a, 400);
  person.Wait(0.5);
  const Eigen::Vector2d before = Pixel(trial.View().overlay.tool_C);
  EXPECT_NEAR((before - a).norm(), 0, 1.0);
  person.controls.clutch = true;
  person.MoveTo(b, 400);
  person.Wait(0.5);
  EXPECT_NEAR((Pixel(trial.View().overlay.tool_C) - before).norm(), 0, 0.1);
  // Released, the tool moves with the cursor again, from where it held.
  person.controls.clutch = false;
  person.MoveTo(b + Eigen::Vector2d(0, 30), 400);
  person.Wait(0.5);
  EXPECT_NEAR((Pixel(trial.View().overlay.tool_C) - (a + Eigen::Vector2d(0, 30))).norm(), 0, 1.0);
}

TEST(DeskTrialTest, UnconstrainedStartsAtOnceAndHasNoPointer) {
  DeskTrial trial(Task(), Modality::kUnconstrained);
  Person person(&trial);
  EXPECT_TRUE(trial.View().task_running);
  person.Key(DeskKey::kPointer);
  EXPECT_FALSE(trial.View().overlay.has_pointer);
  EXPECT_EQ(trial.View().reason, "an unconstrained trial has no safety area: P does nothing");
  person.Wait(1.0);
  const TrialResult r = trial.Result(1, 1);
  EXPECT_FALSE(r.completed);
  EXPECT_EQ(r.task_time_s, TrialConfig{}.time_limit_s);  // not completed: the limit
}

TEST(DeskTrialTest, ClearRemovesTheAreaAndItsForce) {
  DeskTrial trial(Task(), Modality::kConstrained);
  Person person(&trial);
  person.DrawArea(ArteryOutline(Task().left().object, 8.0, 1.0));
  ASSERT_EQ(trial.View().state, ConsoleState::kArmed);
  person.Key(DeskKey::kClear);
  EXPECT_EQ(trial.View().state, ConsoleState::kIdle);
  EXPECT_TRUE(trial.View().overlay.region_C.empty());
  EXPECT_TRUE(std::isinf(trial.View().distance_m));
  EXPECT_TRUE(trial.View().task_running);  // the task goes on, unprotected
}

TEST(DeskTrialTest, TheSameInputGivesTheSameTrial) {
  auto run = [] {
    TrialConfig config;
    config.time_limit_s = 8;
    DeskTrial trial(Task(), Modality::kUnconstrained, config);
    Person person(&trial);
    CutAround(&person, 0.003);
    person.Wait(10);
    return trial.Result(1, 1);
  };
  const TrialResult a = run(), b = run();
  EXPECT_EQ(a.collisions, b.collisions);
  EXPECT_EQ(a.collision_time_s, b.collision_time_s);
  EXPECT_EQ(a.healthy_removed_pct, b.healthy_removed_pct);
  EXPECT_EQ(a.max_penetration_m, b.max_penetration_m);
  EXPECT_FALSE(a.completed);  // 8 s is too short for the cut
}

TEST(DeskTrialTest, RefusesMovingTissueAndBadSettings) {
  TrialConfig moving;
  moving.motion.breathing_amplitude_m = 0.002;
  EXPECT_THROW(DeskTrial(Task(), Modality::kConstrained, moving), InputError);
  DeskConfig desk;
  desk.hover_m = 0;
  try {
    DeskTrial(Task(), Modality::kConstrained, {}, desk);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("desk.hover_m"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace keepout
