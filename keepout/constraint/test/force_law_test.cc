#include "keepout/constraint/force_law.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/common/test_utilities/allocation_guard.h"
#include "keepout/constraint/force_ramp.h"
#include "keepout/constraint/velocity_estimator.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

// A flat patch z = 0 with its normal +z: the tool at height z has d = z.
SurfaceQuery Flat(double z) {
  SurfaceQuery q;
  q.c_C = {0, 0, 0};
  q.n_C = {0, 0, 1};
  q.d_m = z;
  return q;
}

TEST(ForceLawTest, ConstantVelocityApproachMatchesTheClosedForm) {
  // 100 Hz poses into a 1 kHz loop, the tool moving into the patch at 20 mm/s. Once the velocity
  // estimate settles, |f| = kp * depth + kd * speed (eq. 3.2 with p_d = c, v_d = 0).
  const ForceLawParams params;
  const double speed = 0.02;
  VelocityEstimator estimator;
  for (int tick = 0; tick < 600; ++tick) {
    const double t = tick * 1e-3;
    const double stamp = std::floor(t * 100) / 100;  // the latest 100 Hz pose
    const double z = 0.004 - speed * stamp;          // inside from 0.2 s on
    estimator.Update({0, 0, z}, stamp);
    if (tick >= 300) {
      EXPECT_NEAR(estimator.velocity().z(), -speed, 1e-6) << tick;
      const V f = WallForce(Flat(z), estimator.velocity(), params);
      const double depth = -z;
      EXPECT_NEAR(f.norm(),
                  std::min(params.kp_N_per_m * depth + params.kd_Ns_per_m * speed, params.f_max_N),
                  1e-6);
      EXPECT_NEAR(f.normalized().dot(V(0, 0, 1)), 1.0, 1e-12);
    }
  }
}

TEST(ForceLawTest, SaturatesAtFMax) {
  const ForceLawParams params;
  EXPECT_DOUBLE_EQ(WallForce(Flat(-0.008), V::Zero(), params).norm(), 4.0);    // 8 N unclamped
  EXPECT_DOUBLE_EQ(WallForce(Flat(-0.002), V::Zero(), params).norm(), 2.0);    // 2 N
  EXPECT_DOUBLE_EQ(WallForce(Flat(-0.001), V(0, 0, -1), params).norm(), 4.0);  // 1 + 10 N
}

TEST(ForceLawTest, ExactlyZeroOutsideTheVolume) {
  ForceLawParams params;
  params.margin_m = 0.002;
  params.thickness_m = 0.01;
  EXPECT_EQ(WallForce(Flat(0.002), V(0, 0, -1), params), V::Zero());    // at the margin
  EXPECT_EQ(WallForce(Flat(0.05), V(0, 0, -1), params), V::Zero());     // in front
  EXPECT_EQ(WallForce(Flat(-0.0101), V(0, 0, -1), params), V::Zero());  // behind the back
  // Just inside the margin the desired point is c + margin n: the force pushes back to it.
  EXPECT_NEAR(WallForce(Flat(0.001), V::Zero(), params).z(), 1000 * 0.001, 1e-12);
  EXPECT_FALSE(InsideVolume(Flat(0.002), params));
  EXPECT_TRUE(InsideVolume(Flat(-0.01), params));
}

TEST(ForceLawTest, NeverPullsTheToolIn) {
  const ForceLawParams params;
  // Inside, but leaving fast: kp d = 1 N, damping -10 N: the wall lets go instead of pulling.
  EXPECT_EQ(WallForce(Flat(-0.001), V(0, 0, 1), params), V::Zero());
  // Sliding along the wall gives no drag and no normal change.
  EXPECT_NEAR((WallForce(Flat(-0.001), V(0.5, 0.3, 0), params) - V(0, 0, 1)).norm(), 0.0, 1e-12);
}

TEST(ForceLawTest, RandomInputsGiveBoundedFiniteForce) {
  const ForceLawParams params;
  std::mt19937_64 rng(1);
  const double specials[] = {std::numeric_limits<double>::quiet_NaN(),
                             std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity(),
                             1e30,
                             -1e30,
                             0.0,
                             -0.0,
                             1e-300};
  std::uniform_real_distribution<double> value(-0.05, 0.05);
  std::uniform_int_distribution<int> pick(0, 15);
  auto draw = [&] {
    const int k = pick(rng);
    return k < 8 ? specials[k] : value(rng);
  };
  const testing::AllocationGuard guard;
  for (int i = 0; i < 10'000'000; ++i) {
    SurfaceQuery q;
    q.n_C = V(draw(), draw(), draw());
    if (i % 2 == 0 && q.n_C.allFinite() && q.n_C.norm() > 0) q.n_C.normalize();
    q.d_m = draw();
    const V f = WallForce(q, V(draw(), draw(), draw()), params);
    if (!f.allFinite() || f.norm() > params.f_max_N * (1 + 1e-12)) {
      FAIL() << "input " << i << ": f = " << f.transpose() << " for d = " << q.d_m
             << ", n = " << q.n_C.transpose();
    }
  }
  EXPECT_EQ(guard.allocations(), 0);
}

TEST(ForceLawTest, ABadNormalGivesNoForce) {
  SurfaceQuery q = Flat(-0.002);
  q.n_C = {0, 0, 3};
  EXPECT_EQ(WallForce(q, V::Zero(), ForceLawParams{}), V::Zero());
  q.n_C = {0, 0, 0};
  EXPECT_EQ(WallForce(q, V::Zero(), ForceLawParams{}), V::Zero());
}

TEST(ForceLawTest, ParametersAreValidated) {
  ForceLawParams params;
  params.kd_Ns_per_m = -1;
  EXPECT_THROW(params.Validate(), InputError);
  params = {};
  params.f_max_N = NAN;
  EXPECT_THROW(params.Validate(), InputError);
  EXPECT_NO_THROW(ForceLawParams{}.Validate());
}

TEST(VelocityEstimatorTest, DoesNotSpikeWhenPosesArriveSlowly) {
  // Naive per-tick differences would read 10x the speed once every 10 ticks.
  VelocityEstimator estimator;
  double peak = 0;
  for (int tick = 0; tick < 2000; ++tick) {
    const double stamp = std::floor(tick * 1e-3 * 100) / 100;
    estimator.Update({0.03 * stamp, 0, 0}, stamp);
    peak = std::max(peak, estimator.velocity().norm());
  }
  EXPECT_LE(peak, 0.03 * (1 + 1e-9));
  EXPECT_NEAR(estimator.velocity().x(), 0.03, 1e-9);
}

TEST(VelocityEstimatorTest, GapsAndBadSamplesRestartAtZero) {
  VelocityEstimator estimator;
  for (int k = 0; k < 50; ++k) estimator.Update({0.01 * k * 0.01, 0, 0}, k * 0.01);
  EXPECT_GT(estimator.velocity().x(), 0.009);
  estimator.Update({1.0, 0, 0}, 0.49 + 0.2);  // 200 ms later: a gap, not a 2 m/s jump
  EXPECT_EQ(estimator.velocity(), V::Zero());
  estimator.Update({0.5, 0, 0}, 0.70);
  EXPECT_NE(estimator.velocity(), V::Zero());
  estimator.Update({NAN, 0, 0}, 0.71);
  EXPECT_EQ(estimator.velocity(), V::Zero());
  estimator.Update({0.5, 0, 0}, 0.72);
  estimator.Update({0.6, 0, 0}, 0.60);  // older stamp: restart
  EXPECT_EQ(estimator.velocity(), V::Zero());
}

TEST(ForceRampTest, FadesInLinearly) {
  ForceRamp ramp(0.2);
  ramp.Start(10.0);
  EXPECT_EQ(ramp.Scale(10.0), 0.0);
  EXPECT_NEAR(ramp.Scale(10.05), 0.25, 1e-12);
  EXPECT_NEAR(ramp.Scale(10.1), 0.5, 1e-12);
  EXPECT_EQ(ramp.Scale(10.3), 1.0);
  EXPECT_EQ(ramp.Scale(9.0), 0.0);
  EXPECT_EQ(ForceRamp(0.0).Scale(0.0), 1.0);
}

// Eq. 3.2 with ṗ_d (moving tissue), closed form: f = clamp(kp e + kd u·(ṗ_d − v), 0, f_max) u.
TEST(ForceLawTest, TheProxyForceDampsTheVelocityRelativeToTheSurface) {
  const ForceLawParams p;                                      // kp 1000 N/m, kd 10 N s/m, 4 N
  const Eigen::Vector3d proxy(0, 0, 0.08), tool(0, 0, 0.082);  // 2 mm in; u = -z
  const Eigen::Vector3d still = Eigen::Vector3d::Zero();
  const Eigen::Vector3d out(0, 0, -0.05), in(0, 0, 0.05), sideways(0.05, 0, 0);
  EXPECT_NEAR(ProxyForce(proxy, tool, still, p, out).z(), -2.5, 1e-12);       // the tissue pushes
  EXPECT_NEAR(ProxyForce(proxy, tool, out, p, out).z(), -2.0, 1e-12);         // moving with it
  EXPECT_NEAR(ProxyForce(proxy, tool, still, p, in).z(), -1.5, 1e-12);        // it recedes
  EXPECT_NEAR(ProxyForce(proxy, tool, still, p, sideways).z(), -2.0, 1e-12);  // along u only
  EXPECT_NEAR(ProxyForce(proxy, tool, still, p, 100 * out).norm(), 4.0, 1e-12);     // capped
  EXPECT_EQ(ProxyForce(proxy, tool, still, p, 100 * in), Eigen::Vector3d::Zero());  // never pulls
  EXPECT_EQ(ProxyForce(proxy, tool, still, p, Eigen::Vector3d(NAN, 0, 0)), Eigen::Vector3d::Zero());
  // The default is the static law.
  EXPECT_EQ(ProxyForce(proxy, tool, in, p), ProxyForce(proxy, tool, in, p, still));
}

}  // namespace
}  // namespace keepout
