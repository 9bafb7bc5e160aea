#include "keepout/pointer/lasso_pointer.h"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

using V2 = Eigen::Vector2d;
using V3 = Eigen::Vector3d;

// The thesis's own frame and map (x to the operator's right), which most tests below restate.
PointerConfig Config() {
  PointerConfig config;
  config.workspace = MasterWorkspace::ThesisLeftMtm();
  config.x_left = false;
  config.image_width = 640;
  config.image_height = 480;
  return config;
}

MasterSample Sample(double t, const V3& p, double gripper = 1.0, bool clutch = false) {
  MasterSample s;
  s.time_s = t;
  s.p_M = p;
  s.gripper_rad = gripper;
  s.clutch = clutch;
  return s;
}

// The absolute map of the thesis (A.2 then A.3), the reference for the pointer's motion.
V2 AbsolutePixel(const PointerConfig& c, const V3& p) {
  return NormalisedToPixel(c.workspace.Normalise(p), c.image_width, c.image_height, c.y_up,
                           c.x_left);
}

TEST(MasterWorkspaceTest, ThesisRangesMapOntoMinusOneToOne) {
  const MasterWorkspace left = MasterWorkspace::ThesisLeftMtm();
  EXPECT_TRUE(left.Normalise({-0.22, -0.03, 0.5}).isApprox(V2(-1, -1)));
  EXPECT_TRUE(left.Normalise({0.10, 0.16, -0.2}).isApprox(V2(1, 1)));
  EXPECT_NEAR(left.Normalise({-0.06, 0.065, 0}).norm(), 0.0, 1e-12);
  const MasterWorkspace right = MasterWorkspace::ThesisRightMtm();
  EXPECT_TRUE(right.Normalise({0.04, -0.03, 0}).isApprox(V2(-1, -1)));
  EXPECT_TRUE(right.Normalise({0.36, 0.16, 0}).isApprox(V2(1, 1)));
  EXPECT_THROW((MasterWorkspace{0.1, 0.1, 0, 1}.Validate()), InputError);
  EXPECT_THROW((MasterWorkspace{0, 1, NAN, 1}.Validate()), InputError);
}

TEST(MasterWorkspaceTest, NormalisedToPixelCentres) {
  EXPECT_EQ(NormalisedToPixel({-1, 1}, 640, 480, true, false), V2(0, 0));
  EXPECT_EQ(NormalisedToPixel({1, -1}, 640, 480, true, false), V2(639, 479));
  EXPECT_EQ(NormalisedToPixel({1, 1}, 640, 480, false, false), V2(639, 479));  // thesis A.3
  EXPECT_EQ(NormalisedToPixel({0, 0}, 641, 481, true, false), V2(320, 240));
  EXPECT_EQ(NormalisedToPixel({1, 1}, 640, 480, true, true), V2(0, 0));  // HRSV: +x is left
}

// On a dVRK console the MTM's poses are in HRSV: x to the operator's left, y up. The default
// workspaces are the thesis's ranges mirrored in x (its frame's x points to the right: the left
// arm's range lies at smaller x), so each hand sits on its own side of the eyepiece's centre
// (HRSV's origin), and a hand moving right moves the pointer right.
TEST(MasterWorkspaceTest, TheDefaultsAreTheThesisRangesInHrsv) {
  const MasterWorkspace left = MasterWorkspace::LeftMtm(), right = MasterWorkspace::RightMtm();
  EXPECT_DOUBLE_EQ(left.x_min_m, -0.10);
  EXPECT_DOUBLE_EQ(left.x_max_m, 0.22);
  EXPECT_DOUBLE_EQ(right.x_min_m, -0.36);
  EXPECT_DOUBLE_EQ(right.x_max_m, -0.04);
  EXPECT_GT(left.x_min_m + left.x_max_m, 0);    // the left hand on the operator's left (+x)
  EXPECT_LT(right.x_min_m + right.x_max_m, 0);  // the right hand on the right (-x)
  // The same hand position, seen in either frame (x negated), gives the same pixel.
  PointerConfig thesis = Config();
  PointerConfig hrsv;
  hrsv.image_width = 640;
  hrsv.image_height = 480;
  ASSERT_TRUE(hrsv.x_left && hrsv.y_up);
  const V3 hand_thesis(0.03, 0.1, 0);
  EXPECT_TRUE(AbsolutePixel(hrsv, V3(-hand_thesis.x(), hand_thesis.y(), 0))
                  .isApprox(AbsolutePixel(thesis, hand_thesis)));
}

TEST(LassoPointerTest, AHandMovingRightInHrsvMovesThePointerRight) {
  PointerConfig config;  // the defaults: HRSV
  config.image_width = 640;
  config.image_height = 480;
  LassoPointer pointer(config);
  const V2 start = pointer.Update(Sample(0, {0.06, 0.065, 0})).pixel;
  EXPECT_NEAR((start - V2(319.5, 239.5)).norm(), 0, 1e-9);  // the workspace's centre
  // 1 cm to the operator's right is -x in HRSV: the pointer moves right by 1 cm of gain.
  const V2 right = pointer.Update(Sample(0.01, {0.05, 0.065, 0})).pixel;
  EXPECT_NEAR(right.x() - start.x(), 0.01 * 639 / 0.32, 1e-9);
  EXPECT_NEAR(right.y(), start.y(), 1e-12);
  const V2 up = pointer.Update(Sample(0.02, {0.05, 0.075, 0})).pixel;  // 1 cm up
  EXPECT_LT(up.y(), right.y());
}

TEST(LassoPointerTest, FollowsTheAbsoluteMapWithoutClutchOrBorder) {
  const PointerConfig config = Config();
  LassoPointer pointer(config);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> x(-0.2, 0.08), y(-0.02, 0.15), z(-0.1, 0.1);
  for (int i = 0; i < 500; ++i) {
    const V3 p(x(rng), y(rng), z(rng));
    const PointerUpdate u = pointer.Update(Sample(0.01 * (i + 1), p));
    EXPECT_NEAR((u.pixel - AbsolutePixel(config, p)).norm(), 0.0, 1e-6) << i;
  }
}

TEST(LassoPointerTest, StopsAtTheBorderLikeAMouse) {
  const PointerConfig config = Config();
  LassoPointer pointer(config);
  pointer.Update(Sample(0.0, {-0.06, 0.065, 0}));
  // Far to the right: stuck at the last column; coming back moves at once.
  EXPECT_EQ(pointer.Update(Sample(0.1, {0.5, 0.065, 0})).pixel.x(), 639.0);
  const double gain = (config.image_width - 1) / 0.32;
  EXPECT_NEAR(pointer.Update(Sample(0.2, {0.49, 0.065, 0})).pixel.x(), 639.0 - 0.01 * gain, 1e-9);
  // Far up and left: top-left corner, never outside.
  const PointerUpdate corner = pointer.Update(Sample(0.3, {-5, 5, 0}));
  EXPECT_EQ(corner.pixel, V2(0, 0));
}

TEST(LassoPointerTest, ClutchFreezesThePointerWhileTheHandRepositions) {
  LassoPointer pointer(Config());
  pointer.Update(Sample(0.0, {-0.06, 0.065, 0}));
  const V2 before = pointer.Update(Sample(0.1, {-0.05, 0.07, 0})).pixel;
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(
        pointer
            .Update(Sample(0.2 + 0.01 * i, {-0.05 - 0.005 * i, 0.07 - 0.003 * i, 0.01}, 1.0, true))
            .pixel,
        before);
  }
  // Released: relative motion from where it froze, no jump to the hand's absolute position.
  const V3 hand = {-0.05 - 0.005 * 19, 0.07 - 0.003 * 19, 0.01};
  const PointerUpdate after = pointer.Update(Sample(1.0, hand + V3(0.001, 0, 0)));
  const double gain = (640 - 1) / 0.32;
  EXPECT_NEAR((after.pixel - (before + V2(0.001 * gain, 0))).norm(), 0.0, 1e-9);
}

TEST(LassoPointerTest, GripperHysteresisMakesOneStroke) {
  LassoPointer pointer(Config());
  const double angles[] = {1.0, 0.3, 0.26, 0.24, 0.27, 0.22, 0.3, 0.44, 0.4, 0.46, 0.3, 0.5};
  std::vector<PointerEvent> events;
  double t = 0;
  V3 p(-0.1, 0.05, 0);
  for (double angle : angles) {
    p += V3(0.004, 0.003 * std::sin(t * 9), 0);  // keep moving so the stroke has area
    events.push_back(pointer.Update(Sample(t += 0.01, p, angle)).event);
  }
  const auto count = [&](PointerEvent e) { return std::count(events.begin(), events.end(), e); };
  EXPECT_EQ(count(PointerEvent::kStrokeStarted), 1);
  EXPECT_EQ(events[3], PointerEvent::kStrokeStarted);  // first angle below 0.25
  EXPECT_EQ(count(PointerEvent::kLassoClosed) + count(PointerEvent::kLassoRejected), 1);
  EXPECT_NE(events[9], PointerEvent::kNone);  // first angle above 0.45 closes it
}

TEST(LassoPointerTest, DrawsAClosedLassoWithSpacedVertices) {
  PointerConfig config = Config();
  config.min_vertex_spacing_px = 3.0;
  LassoPointer pointer(config);
  const V3 centre(-0.06, 0.065, 0);
  const double radius = 0.03;
  pointer.Update(Sample(0, centre + V3(radius, 0, 0)));
  EXPECT_EQ(pointer.Update(Sample(0.01, centre + V3(radius, 0, 0), 0.1)).event,
            PointerEvent::kStrokeStarted);
  EXPECT_TRUE(pointer.drawing());
  for (int i = 1; i <= 400; ++i) {
    const double a = 2 * std::numbers::pi * i / 400.0;
    const PointerUpdate u = pointer.Update(
        Sample(0.01 + 0.005 * i, centre + radius * V3(std::cos(a), std::sin(a), 0), 0.1));
    EXPECT_TRUE(u.drawing);
  }
  const std::vector<V2> stroke = pointer.stroke();
  for (std::size_t i = 1; i < stroke.size(); ++i)
    EXPECT_GE((stroke[i] - stroke[i - 1]).norm(), 3.0 - 1e-9);
  const PointerUpdate done = pointer.Update(Sample(3, centre + V3(radius, 0, 0), 0.9));
  ASSERT_EQ(done.event, PointerEvent::kLassoClosed) << done.reason;
  EXPECT_FALSE(done.drawing);
  ASSERT_TRUE(done.lasso.has_value());
  // A circle of the hand is an ellipse of the pointer: the axes have different gains
  // (639 px over 0.32 m in x, 479 px over 0.19 m in y). Every vertex lies on it, and the lasso
  // encloses about its area, pi rx ry.
  const V2 c = AbsolutePixel(config, centre);
  const double rx = radius * (config.image_width - 1) / 0.32,
               ry = radius * (config.image_height - 1) / 0.19;
  EXPECT_NEAR(Lasso::FanArea(done.lasso->vertices()), std::numbers::pi * rx * ry,
              0.02 * std::numbers::pi * rx * ry);
  for (const V2& v : done.lasso->vertices()) {
    EXPECT_NEAR(std::hypot((v.x() - c.x()) / rx, (v.y() - c.y()) / ry), 1.0, 1e-6);
  }
}

TEST(LassoPointerTest, DegenerateStrokesAreRejectedWithAReason) {
  LassoPointer pointer(Config());
  pointer.Update(Sample(0, {-0.06, 0.065, 0}));
  pointer.Update(Sample(0.1, {-0.06, 0.065, 0}, 0.1));  // click without moving
  PointerUpdate u = pointer.Update(Sample(0.2, {-0.06, 0.065, 0}, 0.9));
  EXPECT_EQ(u.event, PointerEvent::kLassoRejected);
  EXPECT_NE(u.reason.find("distinct vertices"), std::string::npos) << u.reason;

  pointer.Update(Sample(0.3, {-0.06, 0.065, 0}, 0.1));  // a straight line
  for (int i = 1; i <= 20; ++i)
    pointer.Update(Sample(0.3 + 0.01 * i, {-0.06 + 0.002 * i, 0.065, 0}, 0.1));
  u = pointer.Update(Sample(1.0, {-0.02, 0.065, 0}, 0.9));
  EXPECT_EQ(u.event, PointerEvent::kLassoRejected);
  EXPECT_NE(u.reason.find("almost no area"), std::string::npos) << u.reason;
}

TEST(LassoPointerTest, BadSamplesAreIgnored) {
  LassoPointer pointer(Config());
  const V2 start = pointer.Update(Sample(1.0, {-0.06, 0.065, 0})).pixel;
  PointerUpdate u = pointer.Update(Sample(1.1, {NAN, 0.065, 0}));
  EXPECT_EQ(u.event, PointerEvent::kSampleIgnored);
  EXPECT_EQ(u.pixel, start);
  u = pointer.Update(Sample(1.2, {-0.05, 0.065, 0}, INFINITY));
  EXPECT_EQ(u.event, PointerEvent::kSampleIgnored);
  u = pointer.Update(Sample(0.5, {0.0, 0.0, 0}));  // older than the last good sample
  EXPECT_EQ(u.event, PointerEvent::kSampleIgnored);
  EXPECT_NE(u.reason.find("out of order"), std::string::npos);
  EXPECT_EQ(pointer.pixel(), start);
}

TEST(LassoPointerTest, BadConfigurationIsAnError) {
  PointerConfig config = Config();
  config.close_below_rad = 0.5;
  config.open_above_rad = 0.4;
  EXPECT_THROW(LassoPointer{config}, InputError);
  config = Config();
  config.image_width = 1;
  EXPECT_THROW(LassoPointer{config}, InputError);
}

}  // namespace
}  // namespace keepout
