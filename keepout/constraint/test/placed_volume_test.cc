#include "keepout/constraint/placed_volume.h"

#include <cmath>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/common/test_utilities/allocation_guard.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/constraint/test/cube_mesh.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;
using testing::CubeDistance;

Eigen::Isometry3d SomePose(std::mt19937_64* rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() =
      Eigen::Quaterniond(n(*rng), n(*rng), n(*rng), n(*rng)).normalized().toRotationMatrix();
  X.translation() = 0.05 * V(n(*rng), n(*rng), n(*rng));
  return X;
}

// The cube placed anywhere answers as the closed form does at the point brought back into the
// cube's frame: the same signed distance, and a closest point and normal that are the cube's
// carried into W (x = c + d n, with c on the moved cube).
TEST(PlacedVolumeTest, APlacedCubeMatchesTheClosedFormInItsNewPose) {
  std::mt19937_64 rng(11);
  auto cube = std::make_shared<const MeshVolume>(testing::Cube(), V::Zero(),
                                                 MeshVolume::Orientation::kWinding);
  std::uniform_real_distribution<double> u(-2 * testing::kCubeHalf, 2 * testing::kCubeHalf);
  for (int pose = 0; pose < 20; ++pose) {
    const Eigen::Isometry3d X_WA = SomePose(&rng);
    const PlacedVolume placed(cube, X_WA);
    for (int i = 0; i < 1000; ++i) {
      const V x_A(u(rng), u(rng), u(rng));
      const V x_W = X_WA * x_A;
      const SurfaceQuery q = placed.Query(x_W);
      ASSERT_NEAR(q.d_m, CubeDistance(x_A), 1e-12);
      ASSERT_NEAR(q.n_C.norm(), 1.0, 1e-12);
      ASSERT_LT((q.c_C + q.d_m * q.n_C - x_W).norm(), 1e-12);
      ASSERT_NEAR(CubeDistance(X_WA.inverse() * q.c_C), 0.0, 1e-12);
      const SurfaceQuery near = placed.QueryNear(x_W, q.feature);
      ASSERT_NEAR(near.d_m, q.d_m, 1e-12);
      if (q.d_m > 0) {
        std::uint32_t hint = q.feature;
        const double clearance = placed.ClearanceNear(x_W, &hint, 0.1);
        ASSERT_GE(clearance, q.d_m - 1e-12);
        ASSERT_LE(clearance, 1.1 * q.d_m + 1e-12);
      }
      // A ball that the closed form keeps clear of the boundary may be reported clear; one that
      // reaches it never is.
      const double r = 0.5 * std::abs(CubeDistance(x_A));
      EXPECT_FALSE(placed.NoBoundaryWithin(x_W, 2.01 * std::abs(CubeDistance(x_A)), q.feature));
      EXPECT_EQ(placed.NoBoundaryWithin(x_W, r, q.feature),
                cube->NoBoundaryWithin(x_A, r, q.feature));
    }
  }
}

TEST(PlacedVolumeTest, OnlyARigidPoseOfAVolumeIsAccepted) {
  auto cube = std::make_shared<const MeshVolume>(testing::Cube(), V::Zero(),
                                                 MeshVolume::Orientation::kWinding);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  EXPECT_THROW(PlacedVolume(nullptr, X), InputError);
  Eigen::Isometry3d scaled = X;
  scaled.linear() *= 1.01;
  EXPECT_THROW(PlacedVolume(cube, scaled), InputError);
  Eigen::Isometry3d mirrored = X;
  mirrored.linear()(0, 0) = -1;
  EXPECT_THROW(PlacedVolume(cube, mirrored), InputError);
  Eigen::Isometry3d nan = X;
  nan.translation().x() = NAN;
  EXPECT_THROW(PlacedVolume(cube, nan), InputError);
}

TEST(PlacedVolumeTest, QueriesAllocateNothingAndNonFiniteIsOutside) {
  std::mt19937_64 rng(12);
  const PlacedVolume placed(std::make_shared<const MeshVolume>(testing::Cube(), V::Zero(),
                                                               MeshVolume::Orientation::kWinding),
                            SomePose(&rng));
  const testing::AllocationGuard guard;
  double sum = 0;
  std::uint32_t hint = SurfaceQuery::kNoFeature;
  for (int i = 0; i < 1000; ++i) {
    const V x = placed.X_WA() * V(4e-5 * i - 0.02, 0.001, 0.012);
    sum +=
        placed.Query(x).d_m + placed.QueryNear(x, hint).d_m + placed.ClearanceNear(x, &hint, 0.1);
  }
  const SurfaceQuery q = placed.Query(V::Constant(NAN));
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_EQ(q.d_m, INFINITY);
}

// A rigid motion's velocity field, closed form: a turn by theta about z over dt moves
// x = (r, 0, 0) to (r cos theta, r sin theta, 0); LinearVelocity::Of gives the difference over dt.
// A placed volume reports the field at a boundary point, and refuses one that is not finite.
TEST(PlacedVolumeTest, ItsSurfaceVelocityIsTheMotionItWasGiven) {
  const double theta = 0.01, dt = 0.02, r = 0.03;
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
  delta.linear() = Eigen::AngleAxisd(theta, V::UnitZ()).toRotationMatrix();
  delta.translation() = V(0.001, -0.002, 0.0005);
  const LinearVelocity v = LinearVelocity::Of(delta, dt);
  const V x(r, 0, 0);
  EXPECT_NEAR((v.At(x) - (delta * x - x) / dt).norm(), 0, 1e-12);
  EXPECT_NEAR(v.At(x).y(), (r * std::sin(theta) - 0.002) / dt, 1e-12);
  EXPECT_EQ(LinearVelocity::Of(delta, 0).At(x), V::Zero());
  auto cube = std::make_shared<const MeshVolume>(testing::Cube(), V::Zero(),
                                                 MeshVolume::Orientation::kWinding);
  std::mt19937_64 rng(5);
  const Eigen::Isometry3d X_WA = SomePose(&rng);
  const PlacedVolume placed(cube, X_WA, v);
  const SurfaceQuery q = placed.Query(X_WA * V(0, 0, 2 * testing::kCubeHalf));
  EXPECT_NEAR((placed.SurfaceVelocity(q.c_C, q.feature) - v.At(q.c_C)).norm(), 0, 1e-12);
  // Placed again, the inner volume's velocity is carried along (turned into the outer frame).
  const auto inner = std::make_shared<const PlacedVolume>(cube, Eigen::Isometry3d::Identity(), v);
  const PlacedVolume outer(inner, X_WA);
  const V c = X_WA * x;
  EXPECT_NEAR((outer.SurfaceVelocity(c, 0) - X_WA.linear() * v.At(x)).norm(), 0, 1e-12);
  EXPECT_EQ(PlacedVolume(cube, X_WA).SurfaceVelocity(c, 0), V::Zero());
  LinearVelocity bad;
  bad.b = V(NAN, 0, 0);
  EXPECT_THROW(PlacedVolume(cube, X_WA, bad), InputError);
}

}  // namespace
}  // namespace keepout
