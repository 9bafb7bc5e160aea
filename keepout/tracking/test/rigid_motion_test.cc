#include "keepout/tracking/rigid_motion.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace keepout {
namespace {

constexpr double kF = 700, kCx = 319.5, kCy = 239.5;
constexpr int kW = 640, kH = 480;

// The organised cloud a 640x480 pinhole camera (f = 700 px) sees of a sphere: each pixel's ray
// meets it (the nearer root), NaN where it misses.
PointCloud SphereCloud(const Eigen::Vector3d& centre, double radius) {
  std::vector<Eigen::Vector3f> points(static_cast<std::size_t>(kW * kH),
                                      Eigen::Vector3f::Constant(NAN));
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      const Eigen::Vector3d d = Eigen::Vector3d((u - kCx) / kF, (v - kCy) / kF, 1).normalized();
      const double b = d.dot(centre), c = centre.squaredNorm() - radius * radius;
      const double disc = b * b - c;
      if (disc < 0) continue;
      points[static_cast<std::size_t>(v * kW + u)] = ((b - std::sqrt(disc)) * d).cast<float>();
    }
  }
  return PointCloud::Organized(kW, kH, std::move(points));
}

cv::Point2f Project(const Eigen::Vector3d& p) {
  return {static_cast<float>(kF * p.x() / p.z() + kCx),
          static_cast<float>(kF * p.y() / p.z() + kCy)};
}

struct Scene {
  PointCloud from, to;
  std::vector<cv::Point2f> px_from, px_to;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
};

// Tissue: a 50 mm sphere 100 mm away (a kidney's curvature), moved by X (a breath: 2 mm up, 1 mm
// in depth, a 2 degree turn); features on its front, seen in both frames.
Scene Breath(int features) {
  Scene s;
  const Eigen::Vector3d centre(0.005, 0, 0.15);
  const double radius = 0.05;
  s.X = Eigen::Translation3d(0.0005, -0.002, 0.001) *
        Eigen::AngleAxisd(2 * M_PI / 180, Eigen::Vector3d(0.3, 1, 0.2).normalized());
  s.from = SphereCloud(centre, radius);
  s.to = SphereCloud(s.X * centre, radius);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(200, 440), v(140, 340);
  while (static_cast<int>(s.px_from.size()) < features) {
    const cv::Point2f px(static_cast<float>(u(rng)), static_cast<float>(v(rng)));
    Eigen::Vector3d p;
    if (!CloudPointAt(s.from, px, &p)) continue;
    s.px_from.push_back(px);
    s.px_to.push_back(Project(s.X * p));
  }
  return s;
}

double AngleDeg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * 180 / M_PI; }

TEST(RigidMotionTest, RecoversAKnownBreathFromTrackedFeatures) {
  const Scene s = Breath(200);
  const RigidFit fit = FitRigidMotion(s.from, s.to, s.px_from, s.px_to);
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_EQ(fit.correspondences, 200);
  EXPECT_GE(fit.inliers, 190);
  const Eigen::Isometry3d error = fit.X * s.X.inverse();
  EXPECT_LT(error.translation().norm(), 2e-5);  // 20 um
  EXPECT_LT(AngleDeg(error.linear()), 0.02);
  EXPECT_LT(fit.rms_m, 2e-5);
}

// A tool crossing the area: a quarter of the features move with it (3 mm sideways, not with
// the tissue). They are outliers; the tissue's motion is still found.
TEST(RigidMotionTest, FeaturesOnAToolAreOutliers) {
  Scene s = Breath(200);
  for (std::size_t i = 0; i < s.px_to.size(); i += 4) s.px_to[i].x += 25;
  const RigidFit fit = FitRigidMotion(s.from, s.to, s.px_from, s.px_to);
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_LE(fit.inliers, 150 + 3);
  EXPECT_GE(fit.inliers, 140);
  const Eigen::Isometry3d error = fit.X * s.X.inverse();
  EXPECT_LT(error.translation().norm(), 3e-5);
  EXPECT_LT(AngleDeg(error.linear()), 0.03);
  // The ablation: a plain least-squares fit to all of them (no RANSAC) is pulled off.
  RigidFitConfig all;
  all.inlier_m = 1.0;  // everything is an inlier
  const RigidFit pulled = FitRigidMotion(s.from, s.to, s.px_from, s.px_to, all);
  ASSERT_TRUE(pulled.ok);
  EXPECT_GT((pulled.X * s.X.inverse()).translation().norm(), 3e-4);
}

TEST(RigidMotionTest, BadInputIsNamed) {
  const Scene s = Breath(40);
  const PointCloud flat = PointCloud::Unorganized(s.from.points);
  RigidFit fit = FitRigidMotion(flat, s.to, s.px_from, s.px_to);
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.reason.find("organised"), std::string::npos) << fit.reason;
  fit = FitRigidMotion(s.from, s.to, s.px_from, {});
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.reason.find("differ in length"), std::string::npos) << fit.reason;
  // Features where the second frame has no depth (off the sphere), and outside the image.
  std::vector<cv::Point2f> off(s.px_to.size(), cv::Point2f(2, 2));
  off[0] = cv::Point2f(-5, 1e9);
  fit = FitRigidMotion(s.from, s.to, s.px_from, off);
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.reason.find("0 features have depth in both frames"), std::string::npos)
      << fit.reason;
  // Non-finite pixels are not lifted.
  std::vector<cv::Point2f> nan(s.px_to.size(), cv::Point2f(NAN, NAN));
  EXPECT_FALSE(FitRigidMotion(s.from, s.to, s.px_from, nan).ok);
  // All features moving apart (no rigid motion): too few agree.
  std::vector<cv::Point2f> scattered = s.px_to;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> jitter(-40, 40);
  for (auto& p : scattered) p += cv::Point2f(jitter(rng), jitter(rng));
  fit = FitRigidMotion(s.from, s.to, s.px_from, scattered);
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.reason.find("move together in depth"), std::string::npos) << fit.reason;
}

TEST(RigidMotionTest, CloudPointAtInterpolatesAndFallsBack) {
  std::vector<Eigen::Vector3f> pts = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 3}};
  const PointCloud c = PointCloud::Organized(2, 2, pts);
  Eigen::Vector3d p;
  ASSERT_TRUE(CloudPointAt(c, {0.5f, 0.5f}, &p));
  EXPECT_NEAR(p.z(), 1.5, 1e-6);  // the mean of the four
  EXPECT_NEAR(p.x(), 0.5, 1e-6);
  pts[3] = Eigen::Vector3f::Constant(NAN);
  const PointCloud holed = PointCloud::Organized(2, 2, pts);
  ASSERT_TRUE(CloudPointAt(holed, {0.2f, 0.7f}, &p));  // nearest: (0, 1)
  EXPECT_EQ(p, Eigen::Vector3d(0, 1, 1));
  EXPECT_FALSE(CloudPointAt(holed, {0.9f, 0.9f}, &p));  // nearest is the hole
  EXPECT_FALSE(CloudPointAt(holed, {1.5f, 0.0f}, &p));  // outside
}

}  // namespace
}  // namespace keepout
