#include "keepout/sim/desk_trial.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/pointer/lasso_pointer.h"
#include "keepout/sim/console_task.h"
#include "keepout/sim/scripted_master.h"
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

// A real master (TickMaster): the tool moves by the master's motion, scaled by 0.4 and rotated
// from HRSV into the camera frame (the closed form), and holds while the clutch is pressed.
TEST(DeskTrialTest, ARealMasterTeleoperatesTheToolWithScaleAndClutch) {
  DeskTrial trial(Task(), Modality::kUnconstrained);
  const Eigen::Matrix3d R_CM = DeskConfig{}.R_CM;
  double t = 0;
  auto tick = [&](const Eigen::Vector3d& p_M, bool clutch, int n = 1) {
    for (int i = 0; i < n; ++i) {
      trial.TickMaster({.time_s = t += 1e-3, .p_M = p_M, .gripper_rad = 1.0, .clutch = clutch});
    }
    return trial.tool_C();
  };
  const Eigen::Vector3d start_M(0.05, 0.02, -0.01);
  const Eigen::Vector3d tool0 = tick(start_M, false);
  const Eigen::Vector3d d1(0.010, -0.004, 0.002);
  const Eigen::Vector3d tool1 = tick(start_M + d1, false);
  EXPECT_NEAR((tool1 - (tool0 + 0.4 * R_CM * d1)).norm(), 0, 1e-12);
  // HRSV's x is the operator's left: the hand moved left (+x) moves the tool left in the image
  // (-x), and up (+y) moves it up (-y).
  EXPECT_LT((tool1 - tool0).x(), 0);
  EXPECT_GT((tool1 - tool0).y(), 0);  // d1 went down (-y)
  // Clutched, the master moves 3 cm and the tool holds; released, it moves on from there.
  const Eigen::Vector3d held = tick(start_M + d1 + Eigen::Vector3d(0.03, 0, 0), true, 50);
  EXPECT_NEAR((held - tool1).norm(), 0, 1e-12);
  // The tick the clutch is released on engages the teleoperation where the master is.
  EXPECT_NEAR((tick(start_M + d1 + Eigen::Vector3d(0.03, 0, 0), false) - tool1).norm(), 0, 1e-12);
  const Eigen::Vector3d d2(-0.002, 0.001, 0.0005);
  const Eigen::Vector3d tool2 = tick(start_M + d1 + Eigen::Vector3d(0.03, 0, 0) + d2, false);
  EXPECT_NEAR((tool2 - (tool1 + 0.4 * R_CM * d2)).norm(), 0, 1e-12);
  // A non-finite sample holds the tool.
  const Eigen::Vector3d nan(std::nan(""), 0, 0);
  EXPECT_NEAR((tick(nan, false, 5) - tool2).norm(), 0, 1e-12);
}

// At a console: the simulation's scripted master draws the area (with its clutch repositioning
// halfway), then a hand that puts the tool where it means to cuts the tumour out.
TEST(DeskTrialTest, AtAConsoleTheMasterDrawsTheAreaAndCutsTheTumourOut) {
  TrialConfig config;
  config.time_limit_s = 60;
  DeskTrial trial(Task(), Modality::kConstrained, config);
  PointerConfig pointer;
  pointer.workspace = MasterWorkspace::RightMtm();
  trial.Press(DeskKey::kPointer);
  const std::vector<MasterSample> samples =
      TraceOutlineWithMaster(ArteryOutline(Task().left().object, 4.0, 1.0), pointer);
  ASSERT_FALSE(samples.empty());
  double t = 0;
  Eigen::Vector3d p_M = samples.front().p_M;
  for (const MasterSample& s : samples) {  // each 100 Hz sample held for its 10 ticks
    for (; t < s.time_s; t += 1e-3) {
      trial.TickMaster(
          {.time_s = t, .p_M = s.p_M, .gripper_rad = s.gripper_rad, .clutch = s.clutch});
    }
    p_M = s.p_M;
  }
  for (int i = 0; i < 100; ++i) trial.TickMaster({.time_s = t += 1e-3, .p_M = p_M});
  ASSERT_EQ(trial.View().state, ConsoleState::kArmed) << trial.View().reason;
  ASSERT_TRUE(trial.View().task_running);

  // The cut: each tick the hand moves the master so that the tool goes where it aims (the
  // teleoperation inverted), round the tumour at 3 mm/s, pressed 0.6 mm into the tissue.
  const Eigen::Matrix3d R_CM = DeskConfig{}.R_CM;
  auto move_tool_to = [&](const Eigen::Vector3d& target, bool gripper_closed) {
    const Eigen::Vector3d tool = trial.tool_C();
    p_M += R_CM.transpose() * (target - tool) / 0.4;
    trial.TickMaster({.time_s = t += 1e-3, .p_M = p_M, .gripper_rad = gripper_closed ? 0.0 : 1.0});
  };
  const double start = kPi / 2;
  auto at = [&](double theta) { return TumourCutPoint(Task(), theta); };
  // Over to the start, lifted, then down.
  const Eigen::Vector3d first = at(start);
  for (int i = 1; i <= 500; ++i) {
    const Eigen::Vector3d from = trial.tool_C();
    move_tool_to(from + (first - 0.002 * first.normalized() - from) / (501 - i), false);
  }
  for (int i = 0; i < 200; ++i) move_tool_to(first, true);
  for (double deg = 0; deg <= 370 && !trial.finished(); deg += 0.01) {
    move_tool_to(at(start + deg * kPi / 180), true);
  }
  ASSERT_TRUE(trial.finished());
  const TrialResult result = trial.Result(1, 1);
  EXPECT_TRUE(result.completed);
  EXPECT_EQ(result.collisions, 0);
  EXPECT_FALSE(result.cut_tumour);
  // Against the area the aimed path encloses, ½ Σ r² Δθ over one-degree steps, r measured in the
  // task plane from the aim points themselves (where the rays through the pixels meet the kidney,
  // 0.6 mm in): the teleoperation is exact, so the cut is the aimed path.
  const double expected = TumourCutHealthyRemovedPct(Task());
  EXPECT_NEAR(result.healthy_removed_pct, expected, 0.05 * expected);
}

// At a console the force is the law's on the tool where the master put it: pressed 1 mm past
// the armed area's surface (over the artery), the jaws' capsule is 1 mm + its radius in, and the
// force is kp times that, within the cap, pushing back out.
TEST(DeskTrialTest, AtAConsoleTheForceIsTheLawsWhereTheMasterPutsTheTool) {
  DeskTrial trial(Task(), Modality::kConstrained);
  Person person(&trial);
  person.DrawArea(ArteryOutline(Task().left().object, 3.0, 1.0));
  ASSERT_EQ(trial.View().state, ConsoleState::kArmed);
  const double below = -kPi / 2;
  const Eigen::Vector2d over = AroundTumour(below, TumourEdge(below) + 0.0015 + 0.0012);
  const PointCloud& cloud = Task().left().cloud;
  const Eigen::Vector3d top =
      cloud
          .points[static_cast<std::size_t>(std::lround(over.y())) * cloud.width +
                  static_cast<std::size_t>(std::lround(over.x()))]
          .cast<double>();
  const Eigen::Matrix3d R_CM = DeskConfig{}.R_CM;
  Eigen::Vector3d p_M(0.0, 0.05, 0.0);
  double t = 10;
  trial.TickMaster({.time_s = t, .p_M = p_M});
  std::vector<double> depths, forces, along;
  for (const double depth : {-0.003, -0.001, 0.0, 0.0005, 0.001}) {
    const Eigen::Vector3d target = top + depth * top.normalized();
    for (int i = 0; i < 300; ++i) {  // the tool goes there, and stays for the loop's ramp
      const Eigen::Vector3d tool = trial.tool_C();
      p_M += R_CM.transpose() * (target - tool) / 0.4 / std::max(1, 100 - i);
      trial.TickMaster({.time_s = t += 1e-3, .p_M = p_M});
    }
    const DeskView v = trial.View();
    depths.push_back(-v.distance_m);
    forces.push_back(v.force_N);
    along.push_back(v.force_C.dot(top.normalized()));
  }
  // Outside (3 mm above), no force; then it grows with the depth, as kp d (1000 N/m), capped at
  // 4 N, and pushes back out of the tissue (against the line of sight).
  EXPECT_EQ(forces[0], 0);
  for (std::size_t i = 1; i < forces.size(); ++i) {
    if (depths[i] <= 0) continue;
    EXPECT_NEAR(forces[i], std::min(4.0, 1000 * depths[i]), 0.05) << "depth " << depths[i];
    EXPECT_LT(along[i], 0) << "depth " << depths[i];
  }
  EXPECT_GT(forces.back(), forces[2]);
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
