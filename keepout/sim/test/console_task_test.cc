#include "keepout/sim/console_task.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/sim/nephrectomy_scene.h"

namespace keepout {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kScale = 0.2;
const Eigen::Matrix3d kR_CM = Eigen::Vector3d(-1, -1, 1).asDiagonal();

std::shared_ptr<const NephrectomyTask> Scene() {
  static const auto task = std::make_shared<const NephrectomyTask>(MakeNephrectomyScene());
  return task;
}

ConsoleTaskConfig Config(Modality modality) {
  ConsoleTaskConfig config;
  config.modality = modality;
  config.motion_scale = kScale;
  config.R_CM = kR_CM;
  config.trial.time_limit_s = 60;
  return config;
}

// A scripted master at 1 kHz: each sample moves the master so that the tool goes to `target`
// (the teleoperation inverted), the gripper as given.
struct Master {
  ConsoleTask* task;
  double t = 0;
  Eigen::Vector3d p_M{-0.2, 0.065, 0};
  const Eigen::Vector3d first_M = p_M;
  double moved_5mm_at = NAN;  // the first sample 5 mm from the first one
  void Send() {
    task->OnMasterPose(t += 1e-3, p_M);
    if (std::isnan(moved_5mm_at) && (p_M - first_M).norm() >= 0.005) moved_5mm_at = t;
  }
  void Hold(double seconds) {
    for (int i = 0; i < std::lround(seconds * 1e3); ++i) Send();
  }
  void ToolTo(const Eigen::Vector3d& target) {
    p_M += kR_CM.transpose() * (target - task->tool_C()) / kScale;
    Send();
  }
  // Glides the tool to `target` over `n` samples.
  void GlideTo(const Eigen::Vector3d& target, int n) {
    const Eigen::Vector3d from = task->tool_C();
    for (int i = 1; i <= n; ++i) ToolTo(from + (target - from) * (static_cast<double>(i) / n));
  }
};

TEST(ConsoleTaskTest, TheMasterTeleoperatesTheToolWithScaleClutchAndPointerMode) {
  ConsoleTask task(Scene(), Config(Modality::kConstrained));
  const Eigen::Vector3d start = task.tool_C();
  // The tool starts 2 mm above the site, as the simulated surgeon's does.
  EXPECT_LT((start - (Scene()->scene().site_C - 0.002 * Scene()->scene().normal_C)).norm(), 1e-12);
  const Eigen::Vector3d m0(-0.2, 0.065, 0.01);
  EXPECT_LT((task.OnMasterPose(0.001, m0) - start).norm(), 1e-12);  // the first pose engages
  const Eigen::Vector3d d_M(0.01, -0.02, 0.005);
  // tool = start + s R_CM (p_M - p_M0): the hand right (HRSV x is to the left) moves it right.
  Eigen::Vector3d tool = task.OnMasterPose(0.002, m0 + d_M);
  EXPECT_LT((tool - (start + kScale * Eigen::Vector3d(-0.01, 0.02, 0.005))).norm(), 1e-12);
  // The clutch: the master moves on, the tool holds; released, it moves from there.
  task.OnClutch(true);
  EXPECT_LT((task.OnMasterPose(0.003, m0 + 3 * d_M) - tool).norm(), 1e-12);
  task.OnClutch(false);
  EXPECT_LT((task.OnMasterPose(0.004, m0 + 3 * d_M) - tool).norm(), 1e-12);
  const Eigen::Vector3d after = task.OnMasterPose(0.005, m0 + 4 * d_M);
  EXPECT_LT((after - (tool + kScale * kR_CM * d_M)).norm(), 1e-12);
  // Pointer mode holds it too; a non-finite pose holds it.
  task.OnConsoleState(0.006, ConsoleState::kDrawing, nullptr);
  EXPECT_LT((task.OnMasterPose(0.007, m0) - after).norm(), 1e-12);
  task.OnConsoleState(0.008, ConsoleState::kIdle, nullptr);
  EXPECT_LT((task.OnMasterPose(0.009, Eigen::Vector3d::Constant(NAN)) - after).norm(), 1e-12);
  EXPECT_LT((task.OnMasterPose(0.010, m0 + d_M) - after).norm(), 1e-12);  // engages here
  EXPECT_LT((task.OnMasterPose(0.011, m0) - (after - kScale * kR_CM * d_M)).norm(), 1e-12);
}

// Unconstrained: the clock starts once the master has moved 5 mm; the cut the master makes round
// the tumour is scored as the study scores it: completed, no collision, and the healthy tissue
// removed of the aimed path's closed form (½ Σ r² Δθ).
TEST(ConsoleTaskTest, AnUnconstrainedCutIsScoredAsTheStudyScoresIt) {
  ConsoleTask task(Scene(), Config(Modality::kUnconstrained));
  Master master{&task};
  master.Hold(0.5);
  EXPECT_NE(task.Status(master.t).find("the clock starts when the master moves"),
            std::string::npos);
  EXPECT_EQ(task.Result(master.t, 1, 1).task_time_s, 60);  // not started: the limit
  const double start = kPi / 2;
  const Eigen::Vector3d first = TumourCutPoint(*Scene(), start);
  master.GlideTo(first - 0.002 * first.normalized(), 500);  // over the start, lifted
  task.OnGripper(0.1);                                      // closed
  master.GlideTo(first, 200);
  for (double deg = 0; deg <= 370 && !task.TakeFinished(master.t, 0, 0); deg += 0.05)
    master.ToolTo(TumourCutPoint(*Scene(), start + deg * kPi / 180));
  const TrialResult result = task.Result(master.t, 3, 2);
  ASSERT_TRUE(result.completed) << task.Status(master.t);
  EXPECT_EQ(result.participant, 3);
  EXPECT_EQ(result.repetition, 2);
  EXPECT_EQ(result.modality, Modality::kUnconstrained);
  EXPECT_EQ(result.collisions, 0);
  EXPECT_FALSE(result.cut_tumour);
  const double expected = TumourCutHealthyRemovedPct(*Scene());
  EXPECT_NEAR(result.healthy_removed_pct, expected, 0.05 * expected);
  // The clock ran from the first master pose 5 mm from the first one to the sample that closed
  // the cut: the task time is within one sample of that.
  ASSERT_FALSE(std::isnan(master.moved_5mm_at));
  EXPECT_NEAR(result.task_time_s, master.t - master.moved_5mm_at, 2e-3);
  EXPECT_FALSE(task.TakeFinished(master.t, 0, 0));  // the row comes once
  EXPECT_NE(task.Status(master.t).find("done, the tumour is cut out"), std::string::npos);
}

// Constrained: the clock starts when the area is armed, the drawing's time and volume go in the
// row, and a press into an artery is one collision, as long as it lasts.
TEST(ConsoleTaskTest, TheConstrainedClockStartsWhenArmedAndAPressIntoAnArteryIsACollision) {
  ConsoleTask task(Scene(), Config(Modality::kConstrained));
  Master master{&task};
  master.Hold(0.2);
  task.OnConsoleState(master.t, ConsoleState::kDrawing, nullptr);
  master.Hold(0.3);
  EXPECT_NE(task.Status(master.t).find("draw the safety area"), std::string::npos);
  SafetyArea area;
  area.selected = {1, 2, 3, 4, 5};
  const double armed_at = master.t;
  task.OnConsoleState(armed_at, ConsoleState::kArmed, &area);
  const Eigen::Vector3d in_artery = ArteryPointNearTumour(*Scene());
  TrialConfig trial;
  ASSERT_LT(Scene()->ArteryClearance(in_artery, trial), 0);
  const Eigen::Vector3d above = in_artery - 0.004 * in_artery.normalized();
  master.GlideTo(above, 300);
  EXPECT_EQ(task.Result(master.t, 1, 1).collisions, 0);
  master.GlideTo(in_artery, 1);
  const double entered = master.t;
  master.Hold(0.25);
  master.GlideTo(above, 1);
  const double left_at = master.t;
  master.Hold(0.3);  // beyond the 0.1 s debounce
  const TrialResult result = task.Result(master.t, 1, 1);
  EXPECT_EQ(result.collisions, 1);
  EXPECT_NEAR(result.collision_time_s, left_at - entered, 2e-3);
  EXPECT_GT(result.max_penetration_m, 0);
  EXPECT_NEAR(result.drawing_time_s, armed_at, 1e-12);
  EXPECT_EQ(result.volume_points, 5u);
  EXPECT_FALSE(result.completed);
  EXPECT_NE(task.Status(master.t).find("cutting round the tumour"), std::string::npos);
}

TEST(ConsoleTaskTest, BadSettingsAreNamed) {
  ConsoleTaskConfig config = Config(Modality::kConstrained);
  config.motion_scale = 0;
  try {
    ConsoleTask task(Scene(), config);
    FAIL() << "a zero motion scale was taken";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("motion_scale"), std::string::npos) << e.what();
  }
  config = Config(Modality::kConstrained);
  config.R_CM = Eigen::Matrix3d::Identity() * 2;
  EXPECT_THROW(ConsoleTask(Scene(), config), InputError);
  EXPECT_THROW(ConsoleTask(nullptr, Config(Modality::kConstrained)), InputError);
}

}  // namespace
}  // namespace keepout
