#include "keepout/console/console_session.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/console/test/console_fixtures.h"

namespace keepout {
namespace {

using testing::FlatFrame;
using testing::MasterAt;

// The job's area, which the test's lasso must give.
std::shared_ptr<const SafetyArea> Built(const AreaJob& job, int threads) {
  AreaOutcome outcome = BuildSafetyArea(job, threads);
  EXPECT_TRUE(outcome) << outcome.refusal;
  if (!outcome) throw std::runtime_error("no area: " + outcome.refusal);
  return outcome.area;
}

// A fixed camera: the camera pedal moves nothing, and only its double tap clears the area.
ConsoleConfig FixedCamera() {
  ConsoleConfig config;
  config.camera_pedal_clears = false;
  return config;
}

struct Driver {
  explicit Driver(const ConsoleConfig& config = ConsoleConfig{}) : session(config) {}
  ConsoleSession session;
  double t = 1;
  std::optional<AreaJob> Move(double u, double v) {
    t += 0.01;
    return session.OnMaster(t, MasterAt(u, v));
  }
  // Pointer pedal, gripper closed, a square from (u0, v0) to (u1, v1), gripper open.
  std::optional<AreaJob> DrawSquare(double u0, double v0, double u1, double v1) {
    session.OnPointerPedal(true, t);
    session.OnPointerPedal(false, t);
    EXPECT_EQ(session.state(), ConsoleState::kDrawing);
    EXPECT_EQ(Move(u0, v0), std::nullopt);
    session.OnGripper(0.1);
    for (double u = u0; u <= u1; u += 1) EXPECT_EQ(Move(u, v0), std::nullopt);
    for (double v = v0; v <= v1; v += 1) EXPECT_EQ(Move(u1, v), std::nullopt);
    for (double u = u1; u >= u0; u -= 1) EXPECT_EQ(Move(u, v1), std::nullopt);
    for (double v = v1; v >= v0; v -= 1) EXPECT_EQ(Move(u0, v), std::nullopt);
    session.OnGripper(0.6);
    return Move(u0, v0);
  }
  // A fresh cloud, the square drawn, and its area built and handed to the session.
  std::shared_ptr<const SafetyArea> AddArea(double u0, double v0, double u1, double v1) {
    session.OnCloud(testing::FlatFrame(t));
    const auto job = DrawSquare(u0, v0, u1, v1);
    EXPECT_TRUE(job) << session.reason();
    if (!job) return nullptr;
    auto area = Built(*job, 1);
    session.OnAreaBuilt(job->id, area);
    return area;
  }
};

TEST(ConsoleSessionTest, DrawingALassoArmsTheAreaOfTheSelectedPixels) {
  Driver d;
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
  EXPECT_EQ(d.session.volume(), nullptr);
  d.session.OnCloud(FlatFrame(d.t));
  const auto job = d.DrawSquare(10, 10, 30, 25);
  ASSERT_TRUE(job.has_value());
  EXPECT_EQ(d.session.state(), ConsoleState::kDrawing);  // still no force while it builds
  EXPECT_EQ(d.session.volume(), nullptr);

  auto area = Built(*job, 1);
  // Brute force: the pixel centres strictly inside the square (the even-odd rule on its edges
  // is tested in selection); every point of the area lies on the plane inside it.
  for (const auto& p : area->points_C) {
    const double u = p.x() / 0.1 * 60 + 31.5, v = p.y() / 0.1 * 60 + 23.5;
    EXPECT_GE(u, 10 - 1e-6);
    EXPECT_LE(u, 30 + 1e-6);
    EXPECT_GE(v, 10 - 1e-6);
    EXPECT_LE(v, 25 + 1e-6);
  }
  EXPECT_GE(area->points_C.size(), 19u * 14u);
  EXPECT_LE(area->points_C.size(), 21u * 16u);
  EXPECT_FALSE(area->lasso_C.empty());
  for (const auto& p : area->lasso_C) EXPECT_NEAR(p.z(), 0.1, 1e-6);

  d.session.OnAreaBuilt(job->id, area);
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  ASSERT_NE(d.session.volume(), nullptr);
  // The plane's closed form: 2 mm in front of it over the area, d = 2 mm, n towards the camera.
  const SurfaceQuery q =
      d.session.volume()->Query({0.1 * (20 - 31.5) / 60, 0.1 * (17 - 23.5) / 60, 0.098});
  EXPECT_NEAR(q.d_m, 0.002, 1e-6);
  EXPECT_NEAR(q.n_C.z(), -1, 1e-6);
}

TEST(ConsoleSessionTest, APixelStepBuildsTheSolidOnEveryNthPixelAndSaysSo) {
  Driver d;
  d.session.OnCloud(FlatFrame(d.t));
  const auto job = d.DrawSquare(10, 10, 30, 25);
  ASSERT_TRUE(job.has_value());
  const AreaOutcome full = BuildSafetyArea(*job, 1);
  const AreaOutcome stepped = BuildSafetyArea(*job, 1, {.pixel_step = 2});
  ASSERT_TRUE(full) << full.refusal;
  ASSERT_TRUE(stepped) << stepped.refusal;
  // The selection is the same; the solid's surface has a quarter of the grid's cells (the
  // square's 19 x 14 pixels make 18 x 13 cells at step 1, 9 x 6 at step 2).
  EXPECT_EQ(stepped.area->selected, full.area->selected);
  EXPECT_LT(stepped.area->triangles * 3, full.area->triangles);
  EXPECT_NE(stepped.area->summary.find("(every 2 pixels)"), std::string::npos)
      << stepped.area->summary;
  EXPECT_EQ(full.area->summary.find("every"), std::string::npos) << full.area->summary;
  // The plane's closed form holds on either: 2 mm in front of it, d = 2 mm.
  const Eigen::Vector3d x(0.1 * (20 - 31.5) / 60, 0.1 * (17 - 23.5) / 60, 0.098);
  EXPECT_NEAR(stepped.area->volume->Query(x).d_m, 0.002, 1e-6);
  EXPECT_NEAR(full.area->volume->Query(x).d_m, 0.002, 1e-6);
}

TEST(ConsoleSessionTest, ADeferredCloudIsComputedForTheLassoAndGivesTheSameArea) {
  Driver d;
  const auto direct = FlatFrame(d.t);
  auto deferred = std::make_shared<CloudFrame>();
  deferred->camera = direct->camera;
  deferred->time_s = d.t;
  int calls = 0;
  deferred->deferred = [&calls, direct] {
    ++calls;
    return direct->cloud;
  };
  d.session.OnCloud(deferred);
  const auto job = d.DrawSquare(10, 10, 30, 25);
  ASSERT_TRUE(job);
  EXPECT_EQ(calls, 0);  // nothing is computed before a lasso closes
  const SafetyArea area = *Built(*job, 1);
  EXPECT_EQ(calls, 1);
  const SafetyArea reference = *Built(AreaJob{job->id, job->lasso, direct, std::nullopt, {}}, 1);
  EXPECT_EQ(area.points_C, reference.points_C);
  EXPECT_EQ(area.lasso_C, reference.lasso_C);
}

TEST(ConsoleSessionTest, PointerModeTurnsTheForceOffAndARejectedLassoKeepsThePreviousArea) {
  Driver d;
  d.session.OnCloud(FlatFrame(d.t));
  const auto job = d.DrawSquare(10, 10, 30, 25);
  ASSERT_TRUE(job);
  auto area = Built(*job, 2);
  d.session.OnAreaBuilt(job->id, area);
  ASSERT_EQ(d.session.state(), ConsoleState::kArmed);

  // Pointer mode again: no force while the pointer is in use.
  d.session.OnPointerPedal(true, d.t);
  EXPECT_EQ(d.session.state(), ConsoleState::kDrawing);
  EXPECT_EQ(d.session.volume(), nullptr);
  // A tap of the gripper without moving: a degenerate stroke.
  d.Move(40, 40);
  d.session.OnGripper(0.1);
  d.Move(40, 40);
  d.session.OnGripper(0.6);
  EXPECT_EQ(d.Move(40, 40), std::nullopt);
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  EXPECT_NE(d.session.reason().find("rejected"), std::string::npos) << d.session.reason();
  EXPECT_NE(d.session.reason().find("previous safety area stays armed"), std::string::npos);
  EXPECT_EQ(d.session.volume(), area->volume);
}

TEST(ConsoleSessionTest, CameraPedalDoubleTapClearsButTwoSlowTapsDoNot) {
  Driver d(FixedCamera());
  d.session.OnCloud(FlatFrame(d.t));
  const auto job = d.DrawSquare(10, 10, 30, 25);
  ASSERT_TRUE(job);
  d.session.OnAreaBuilt(job->id, Built(*job, 1));
  d.session.OnCameraPedal(true, 10.0);
  d.session.OnCameraPedal(false, 10.1);
  d.session.OnCameraPedal(true, 10.7);  // 0.7 s later: two single taps
  d.session.OnCameraPedal(false, 10.8);
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  d.session.OnCameraPedal(true, 11.0);  // 0.3 s after the last press: a double tap
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
  EXPECT_EQ(d.session.volume(), nullptr);
  EXPECT_NE(d.session.reason().find("cleared"), std::string::npos);
}

// What a pedal message says (PedalEvent) is the same for every front end: a tap (the dVRK's 2)
// is a press and its release, a clutch tap does not hold the clutch, and a held pedal is one
// press however many messages repeat it.
TEST(ConsoleSessionTest, PedalEventsTapPressAndHold) {
  Driver d(FixedCamera());
  d.session.OnCloud(FlatFrame(d.t));
  d.session.OnPedal(Pedal::kPointer, PedalEvent::kTapped, d.t);
  EXPECT_EQ(d.session.state(), ConsoleState::kDrawing);
  d.session.OnPedal(Pedal::kPointer, PedalEvent::kTapped, d.t + 0.1);  // the second tap leaves
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
  // Held: the repeated messages of one press enter pointer mode once, not on and off.
  for (int i = 0; i < 3; ++i) d.session.OnPedal(Pedal::kPointer, PedalEvent::kPressed, d.t + 0.2);
  EXPECT_EQ(d.session.state(), ConsoleState::kDrawing);
  d.session.OnPedal(Pedal::kPointer, PedalEvent::kReleased, d.t + 0.3);
  EXPECT_EQ(d.session.state(), ConsoleState::kDrawing);
  d.session.OnPedal(Pedal::kPointer, PedalEvent::kPressed, d.t + 0.4);
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
  d.session.OnPedal(Pedal::kPointer, PedalEvent::kReleased, d.t + 0.5);

  // The clutch freezes the pointer only while held: after a tap the pointer follows again.
  d.session.OnPedal(Pedal::kPointer, PedalEvent::kTapped, d.t);
  ASSERT_EQ(d.session.state(), ConsoleState::kDrawing);
  d.Move(20, 20);
  const Eigen::Vector2d at = d.session.pointer()->pixel();
  d.session.OnPedal(Pedal::kClutch, PedalEvent::kPressed, d.t);
  d.Move(40, 30);
  EXPECT_EQ(d.session.pointer()->pixel(), at);  // frozen while the clutch is held
  d.session.OnPedal(Pedal::kClutch, PedalEvent::kTapped, d.t);
  d.Move(41, 30);
  EXPECT_NE(d.session.pointer()->pixel(), at);  // released by the tap
  d.session.OnPedal(Pedal::kPointer, PedalEvent::kTapped, d.t);

  // Two taps of the camera pedal within double_tap_s clear the area.
  const auto job = d.DrawSquare(10, 10, 30, 25);
  ASSERT_TRUE(job);
  d.session.OnAreaBuilt(job->id, Built(*job, 1));
  ASSERT_EQ(d.session.state(), ConsoleState::kArmed);
  d.session.OnPedal(Pedal::kCamera, PedalEvent::kTapped, 20.0);
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  d.session.OnPedal(Pedal::kCamera, PedalEvent::kTapped, 20.2);
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
}

// The area is drawn in the camera frame of one instant. With an ECM, the camera pedal moves the
// camera: one press clears the area (keepout does not follow the camera yet), as does the ECM's
// pose moving by more than 1 mm or 0.5 degrees from where it was when the lasso closed, whatever
// moved it; a pose that stays within those (the arm's noise) keeps the area.
TEST(ConsoleSessionTest, ACameraThatMayMoveOrMovesClearsTheArea) {
  Driver d;  // the default: an ECM
  d.session.OnCloud(FlatFrame(d.t));
  auto arm = [&] {
    d.session.OnCloud(FlatFrame(d.t));  // a fresh cloud for each lasso
    const auto job = d.DrawSquare(10, 10, 30, 25);
    ASSERT_TRUE(job);
    d.session.OnAreaBuilt(job->id, Built(*job, 1));
    ASSERT_EQ(d.session.state(), ConsoleState::kArmed);
  };
  arm();
  d.session.OnCameraPedal(true, 20.0);
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
  EXPECT_NE(d.session.reason().find("the camera pedal moves the camera"), std::string::npos)
      << d.session.reason();
  d.session.OnCameraPedal(false, 20.5);

  Eigen::Isometry3d ecm = Eigen::Isometry3d::Identity();
  ecm.translation() = Eigen::Vector3d(0.1, 0.2, -0.3);
  d.session.OnCameraPose(21, ecm);  // the camera before the drawing
  arm();
  Eigen::Isometry3d noise = ecm;
  noise.translation() += Eigen::Vector3d(0.0006, -0.0005, 0.0003);  // 0.84 mm
  noise.rotate(Eigen::AngleAxisd(0.4 * M_PI / 180, Eigen::Vector3d::UnitX()));
  d.session.OnCameraPose(22, noise);
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed) << d.session.reason();
  Eigen::Isometry3d nan = ecm;
  nan.translation().x() = NAN;
  d.session.OnCameraPose(22.5, nan);  // ignored
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  Eigen::Isometry3d moved = ecm;
  moved.translation() += Eigen::Vector3d(0, 0, 0.002);  // 2 mm along the camera's axis
  d.session.OnCameraPose(23, moved);
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
  EXPECT_NE(d.session.reason().find("the camera moved 2.00 mm and 0.00 deg"), std::string::npos)
      << d.session.reason();
  // A turn alone clears it too.
  d.session.OnCameraPose(24, moved);
  arm();
  Eigen::Isometry3d turned = moved;
  turned.rotate(Eigen::AngleAxisd(1.0 * M_PI / 180, Eigen::Vector3d::UnitY()));
  d.session.OnCameraPose(25, turned);
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
  EXPECT_NE(d.session.reason().find("1.00 deg"), std::string::npos) << d.session.reason();
  // With no area, the camera moves freely.
  d.session.OnCameraPose(26, ecm);
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
}

// Followed (track_camera): each cloud carries the camera's pose, the area is placed in the
// patient frame by it, and the camera may move with the area armed. The camera pedal clears it
// only when no fresh camera pose arrives; a lasso drawn while the camera moved, or on a cloud
// without the camera's pose, is refused.
TEST(ConsoleSessionTest, AFollowedCameraKeepsTheAreaAndRefusesALassoDrawnWhileItMoved) {
  ConsoleConfig config;
  config.track_camera = true;
  config.max_camera_pose_age_s = 5;  // a drawing here takes simulated seconds
  Driver d(config);
  Eigen::Isometry3d X0 = Eigen::Isometry3d::Identity();
  X0.rotate(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()));
  X0.translation() = Eigen::Vector3d(0.05, -0.02, 0.3);
  d.session.OnCameraPose(d.t, X0);
  d.session.OnCloud(FlatFrame(d.t));  // paired with X0, the fresh pose when it arrives
  auto job = d.DrawSquare(10, 10, 30, 25);
  ASSERT_TRUE(job) << d.session.reason();
  const auto area = Built(*job, 1);
  ASSERT_TRUE(area->X_WA);
  EXPECT_TRUE(area->X_WA->isApprox(X0));
  EXPECT_NE(area->summary.find("follows the camera"), std::string::npos) << area->summary;
  // The volume is in W: 2 mm behind the plane (z = 0.1 in the camera's frame) at the square's
  // centre, carried into W by X0, is 2 mm inside; the same point in camera coordinates is not.
  const Eigen::Vector3d inside_A((20 - 31.5) / 60 * 0.1, (17.5 - 23.5) / 60 * 0.1, 0.102);
  EXPECT_NEAR(area->volume->Query(X0 * inside_A).d_m, -0.002, 1e-6);
  EXPECT_GT(area->volume->Query(inside_A).d_m, 0.01);
  d.session.OnAreaBuilt(job->id, area);
  ASSERT_EQ(d.session.state(), ConsoleState::kArmed);

  // The camera moves far, and its pedal is pressed while its pose is fresh: the area stays.
  Eigen::Isometry3d X1 = X0;
  X1.translate(Eigen::Vector3d(0.01, 0, 0.02));
  X1.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));
  d.session.OnCameraPose(d.t, X1);
  d.session.OnCameraPedal(true, d.t);
  d.session.OnCameraPedal(false, d.t);
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed) << d.session.reason();
  EXPECT_EQ(d.session.area(), area);

  // A lasso drawn on the moved camera's cloud while the camera moves again: refused, and the
  // armed area stays.
  d.session.OnCloud(FlatFrame(d.t));  // paired with X1
  d.session.OnPointerPedal(true, d.t);
  d.session.OnPointerPedal(false, d.t);
  EXPECT_EQ(d.Move(10, 10), std::nullopt);
  d.session.OnGripper(0.1);
  for (double u = 10; u <= 30; u += 1) EXPECT_EQ(d.Move(u, 10), std::nullopt);
  Eigen::Isometry3d X2 = X1;
  X2.translate(Eigen::Vector3d(0, 0.003, 0));  // 3 mm while drawing
  d.session.OnCameraPose(d.t, X2);
  for (double v = 10; v <= 25; v += 1) EXPECT_EQ(d.Move(30, v), std::nullopt);
  for (double u = 30; u >= 10; u -= 1) EXPECT_EQ(d.Move(u, 25), std::nullopt);
  for (double v = 25; v >= 10; v -= 1) EXPECT_EQ(d.Move(10, v), std::nullopt);
  d.session.OnGripper(0.6);
  EXPECT_EQ(d.Move(10, 10), std::nullopt);
  EXPECT_NE(d.session.reason().find("the camera moved 3.00 mm and 0.00 deg while it was drawn"),
            std::string::npos)
      << d.session.reason();
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  EXPECT_EQ(d.session.area(), area);

  // A cloud without the camera's pose (none was fresh when it arrived, one is when the lasso
  // closes): refused.
  d.t += 10;
  d.session.OnCloud(FlatFrame(d.t));
  d.session.OnCameraPose(d.t, X2);
  EXPECT_EQ(d.DrawSquare(10, 10, 30, 25), std::nullopt);
  EXPECT_NE(d.session.reason().find("no fresh camera pose"), std::string::npos)
      << d.session.reason();
  EXPECT_EQ(d.session.area(), area);

  // The camera's pose goes stale (its stream stopped): the camera pedal now clears the area,
  // since a camera that moves could not be followed.
  d.t += 10;
  d.session.OnCameraPedal(true, d.t);
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
  EXPECT_NE(d.session.reason().find("no fresh camera pose (the ECM's measured_cp) arrives"),
            std::string::npos)
      << d.session.reason();
}

TEST(ConsoleSessionTest, ToolFaultsShowWhileArmedAndAStaleJobIsDropped) {
  Driver d;
  d.session.SetToolFault("PSM1 pose stale");
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);  // nothing to protect yet
  d.session.OnCloud(FlatFrame(d.t));
  const auto job = d.DrawSquare(10, 10, 30, 25);
  ASSERT_TRUE(job);
  auto area = Built(*job, 1);
  // Pointer mode re-entered (pedal) before the build finished: the old job is dropped.
  d.session.OnPointerPedal(true, d.t);  // cancels the pending build
  d.session.OnPointerPedal(false, d.t);
  d.session.OnAreaBuilt(job->id, area);
  EXPECT_EQ(d.session.volume(), nullptr);
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);

  d.session.OnCloud(FlatFrame(d.t));  // the camera runs on: a fresh cloud
  const auto job2 = d.DrawSquare(10, 10, 30, 25);
  ASSERT_TRUE(job2);
  d.session.OnAreaBuilt(job2->id, area);
  EXPECT_EQ(d.session.state(), ConsoleState::kFault);
  EXPECT_NE(d.session.reason().find("PSM1 pose stale"), std::string::npos);
  const auto revision = d.session.revision();
  d.session.SetToolFault(std::nullopt);
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  EXPECT_GT(d.session.revision(), revision);
}

TEST(ConsoleSessionTest, NoCloudStaleCloudAndEmptySelectionSayWhy) {
  {
    Driver d;  // no cloud at all: no image to point at, pointer mode is refused
    d.session.OnPointerPedal(true, d.t);
    EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
    EXPECT_NE(d.session.reason().find("no point cloud"), std::string::npos);
  }
  {
    Driver d;  // a cloud 5 s old
    d.session.OnCloud(FlatFrame(d.t - 5));
    EXPECT_EQ(d.DrawSquare(10, 10, 30, 25), std::nullopt);
    EXPECT_NE(d.session.reason().find("s old"), std::string::npos) << d.session.reason();
  }
  {
    Driver d;  // an all-NaN cloud: the build fails with the selection's reason
    auto frame = FlatFrame(d.t);
    for (auto& p : frame->cloud.points) p.setConstant(NAN);
    d.session.OnCloud(frame);
    const auto job = d.DrawSquare(10, 10, 30, 25);
    ASSERT_TRUE(job);
    AreaOutcome outcome = BuildSafetyArea(*job, 1);  // an outcome, not an exception
    EXPECT_FALSE(outcome) << "an all-NaN cloud built an area";
    EXPECT_NE(outcome.refusal.find("no valid point"), std::string::npos) << outcome.refusal;
    d.session.OnAreaOutcome(job->id, std::move(outcome));
    EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
    EXPECT_NE(d.session.reason().find("no safety area could be built"), std::string::npos);
  }
  ConsoleConfig bad;
  bad.double_tap_s = 0;
  EXPECT_THROW(ConsoleSession{bad}, InputError);
}

// Several areas (issue 20, point 3): each closed lasso adds one; the loop holds their union,
// whose answer at any point is the nearest area's (brute force over the areas' own volumes), and
// the state lists them.
TEST(ConsoleSessionTest, EachLassoAddsAnAreaAndTheLoopHoldsTheirUnion) {
  Driver d(FixedCamera());
  const auto left = d.AddArea(4, 8, 20, 30), right = d.AddArea(40, 8, 58, 30);
  ASSERT_TRUE(left && right);
  ASSERT_EQ(d.session.areas().size(), 2u);
  EXPECT_EQ(d.session.area(), right);  // the newest
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  EXPECT_NE(d.session.reason().find("safety area 2 armed: 2 safety areas: [1] "), std::string::npos)
      << d.session.reason();
  EXPECT_NE(d.session.reason().find(" [2] " + right->summary), std::string::npos);
  const auto volume = d.session.volume();
  ASSERT_TRUE(volume);
  EXPECT_NE(volume, left->volume);
  EXPECT_NE(volume, right->volume);
  int near_left = 0, near_right = 0;
  for (double u = -5; u <= 68; u += 1.5) {
    for (double z = 0.09; z <= 0.115; z += 0.0025) {
      const Eigen::Vector3d x((u - 31.5) / 60 * 0.1, (19 - 23.5) / 60 * 0.1, z);
      const double a = left->volume->Query(x).d_m, b = right->volume->Query(x).d_m;
      ASSERT_NEAR(volume->Query(x).d_m, std::min(a, b), 1e-12) << u << " " << z;
      near_left += a < b;
      near_right += b < a;
    }
  }
  EXPECT_GT(near_left, 50);
  EXPECT_GT(near_right, 50);
  // Pointer mode turns the force off for all of them, and shows them still.
  d.session.OnPointerPedal(true, d.t);
  EXPECT_EQ(d.session.volume(), nullptr);
  EXPECT_EQ(d.session.areas().size(), 2u);
  d.session.OnPointerPedal(true, d.t + 0.1);  // (held: one press)
  d.session.OnPointerPedal(false, d.t + 0.2);
  d.session.OnPointerPedal(true, d.t + 0.3);  // out again, nothing drawn
  d.session.OnPointerPedal(false, d.t + 0.3);
  EXPECT_EQ(d.session.volume(), volume);  // the same union: no swap for nothing
  EXPECT_NE(d.session.reason().find("the 2 safety areas stay armed"), std::string::npos)
      << d.session.reason();
}

// Clearing: a double tap with the pointer inside an area's outline clears that one (and pointer
// mode goes on); a double tap otherwise clears the newest; the pedal held for long_press_s
// clears all, unless the camera moved while it was held (a camera move, not a command).
TEST(ConsoleSessionTest, DoubleTapPointingClearsOneLongPressClearsAll) {
  ConsoleConfig config;
  config.track_camera = true;  // the camera pedal then moves the camera with the areas on
  config.max_camera_pose_age_s = 1000;
  Driver d(config);
  d.session.OnCameraPose(d.t, Eigen::Isometry3d::Identity());
  auto double_tap = [&](double t) {
    d.session.OnCameraPedal(true, t);
    d.session.OnCameraPedal(false, t + 0.05);
    d.session.OnCameraPedal(true, t + 0.2);
    d.session.OnCameraPedal(false, t + 0.25);
  };
  d.AddArea(4, 8, 20, 30);  // the first, cleared below by pointing at it
  const auto a2 = d.AddArea(24, 8, 38, 30), a3 = d.AddArea(42, 8, 58, 30);
  ASSERT_EQ(d.session.areas().size(), 3u);

  // Point inside the first area and double-tap: it goes, the others stay, pointer mode goes on.
  d.session.OnPointerPedal(true, d.t);
  d.session.OnPointerPedal(false, d.t);
  d.Move(12, 19);
  double_tap(d.t);
  ASSERT_EQ(d.session.areas().size(), 2u);
  EXPECT_EQ(d.session.areas()[0], a2);
  EXPECT_EQ(d.session.areas()[1], a3);
  EXPECT_EQ(d.session.state(), ConsoleState::kDrawing);
  EXPECT_NE(d.session.reason().find("safety area 1 cleared (camera pedal double tap, pointing "
                                    "inside it); armed: 2 safety areas"),
            std::string::npos)
      << d.session.reason();
  // The camera moves (followed): the outlines move on the image with it. The camera turns so
  // that the second area (pixels 24-38) is where the pointer at pixel 12 looks.
  Eigen::Isometry3d turned = Eigen::Isometry3d::Identity();
  turned.translation() = Eigen::Vector3d((31 - 12) / 60.0 * 0.1, 0, 0);  // 31.7 mm to the right
  d.session.OnCameraPose(d.t, turned);
  d.Move(12, 19);  // pixel 12 now sees what pixel 31 saw: inside the second area
  double_tap(d.t + 1);
  ASSERT_EQ(d.session.areas().size(), 1u);
  EXPECT_EQ(d.session.areas()[0], a3);
  d.session.OnCameraPose(d.t, Eigen::Isometry3d::Identity());
  d.session.OnPointerPedal(true, d.t + 2);  // out of pointer mode
  d.session.OnPointerPedal(false, d.t + 2);
  EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  EXPECT_EQ(d.session.volume(), a3->volume);  // one area left: its own volume again

  // Not pointing: a double tap clears the newest.
  d.t += 3;
  ASSERT_TRUE(d.AddArea(4, 8, 20, 30));  // the newest, cleared by the next double tap
  ASSERT_EQ(d.session.areas().size(), 2u);
  double_tap(d.t + 1);
  ASSERT_EQ(d.session.areas().size(), 1u);
  EXPECT_EQ(d.session.areas()[0], a3);
  EXPECT_NE(d.session.reason().find("safety area 2 cleared (camera pedal double tap: the newest)"),
            std::string::npos)
      << d.session.reason();

  // Held 1.5 s while the camera moved 5 mm: a camera move, the areas stay.
  d.t += 3;
  d.AddArea(4, 8, 20, 30);
  ASSERT_EQ(d.session.areas().size(), 2u);
  d.session.OnCameraPedal(true, d.t);
  Eigen::Isometry3d moved = Eigen::Isometry3d::Identity();
  moved.translation().y() = 0.005;
  d.session.OnCameraPose(d.t + 1, moved);
  d.session.OnCameraPedal(false, d.t + 1.5);
  EXPECT_EQ(d.session.areas().size(), 2u) << d.session.reason();
  // Held 1.5 s with the camera still: all cleared.
  d.session.OnCameraPedal(true, d.t + 3);
  d.session.OnCameraPedal(false, d.t + 4.5);
  EXPECT_TRUE(d.session.areas().empty());
  EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
  EXPECT_EQ(d.session.volume(), nullptr);
  EXPECT_NE(d.session.reason().find("all safety areas cleared (camera pedal held 1.5 s)"),
            std::string::npos)
      << d.session.reason();
}

// max_areas: a lasso beyond it is refused and says what to do; max_areas 1 is the old console
// (each area replaces the last). An ECM that is not followed measures its motion from where the
// first area was drawn, so small moves between lassos cannot add up unnoticed.
TEST(ConsoleSessionTest, TheMostAreasTheOneAreaConsoleAndMotionSinceTheFirst) {
  {
    ConsoleConfig config = FixedCamera();
    config.max_areas = 2;
    Driver d(config);
    for (int i = 0; i < 2; ++i) {
      d.session.OnCloud(FlatFrame(d.t));
      const auto job = d.DrawSquare(10, 10, 30, 25);
      ASSERT_TRUE(job);
      d.session.OnAreaBuilt(job->id, Built(*job, 1));
    }
    d.session.OnCloud(FlatFrame(d.t));
    EXPECT_EQ(d.DrawSquare(10, 10, 30, 25), std::nullopt);
    EXPECT_NE(d.session.reason().find("the lasso was refused: 2 safety areas are armed, the most "
                                      "there may be (pointer.max_areas)"),
              std::string::npos)
        << d.session.reason();
    EXPECT_EQ(d.session.areas().size(), 2u);
    EXPECT_EQ(d.session.state(), ConsoleState::kArmed);
  }
  {
    ConsoleConfig config = FixedCamera();
    config.max_areas = 1;
    Driver d(config);
    std::shared_ptr<const SafetyArea> last;
    for (int i = 0; i < 3; ++i) {
      d.session.OnCloud(FlatFrame(d.t));
      const auto job = d.DrawSquare(10, 10, 30, 25);
      ASSERT_TRUE(job);
      last = Built(*job, 1);
      d.session.OnAreaBuilt(job->id, last);
    }
    ASSERT_EQ(d.session.areas().size(), 1u);
    EXPECT_EQ(d.session.volume(), last->volume);
    EXPECT_NE(d.session.reason().find("safety area armed: " + last->summary), std::string::npos);
  }
  {
    Driver d;  // an ECM, not followed
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    d.session.OnCameraPose(d.t, pose);
    for (int i = 0; i < 2; ++i) {
      d.session.OnCloud(FlatFrame(d.t));
      const auto job = d.DrawSquare(10, 10, 30, 25);
      ASSERT_TRUE(job);
      d.session.OnAreaBuilt(job->id, Built(*job, 1));
      ASSERT_EQ(d.session.areas().size(), i + 1u);
      pose.translation().x() += 0.0007;  // 0.7 mm from where this area was drawn: allowed
      d.session.OnCameraPose(d.t, pose);
    }
    // 1.4 mm from where the first area was drawn: all are cleared.
    EXPECT_EQ(d.session.state(), ConsoleState::kIdle);
    EXPECT_TRUE(d.session.areas().empty());
    EXPECT_NE(d.session.reason().find("the camera moved 1.40 mm"), std::string::npos)
        << d.session.reason();
  }
  ConsoleConfig bad;
  bad.max_areas = 17;
  EXPECT_THROW(ConsoleSession{bad}, InputError);
  bad.max_areas = 0;
  EXPECT_THROW(ConsoleSession{bad}, InputError);
}

}  // namespace
}  // namespace keepout
