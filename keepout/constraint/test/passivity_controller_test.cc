#include "keepout/constraint/passivity_controller.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "keepout/common/test_utilities/allocation_guard.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

// An active wall: a spring along +z evaluated on the port's position `lag` ticks late, against a
// port that moves in and out of it. Brute force sums the energy the applied
// forces really returned, Σ f_k·(x_{k+1} − x_k) (negative: absorbed).
double ReturnedEnergy(int lag, bool enabled, double* worst_miss, double* dissipated) {
  const double k = 1000.0;
  PassivityController controller(PassivityParams{enabled, PassivityParams{}.reserve_J});
  std::vector<double> z;
  double returned = 0;
  *worst_miss = 0;
  V last_f = V::Zero(), last_step = V::Zero();
  for (int i = 0; i < 20000; ++i) {
    const double s = i * 1e-3;  // in and out at 3-6 Hz, 1 to 4 mm deep
    z.push_back(-0.0015 +
                (0.0015 + 0.001 * std::sin(s)) * std::sin(2 * M_PI * (3 * s + 0.1 * s * s)));
    const double late = z[static_cast<std::size_t>(std::max(0, i - lag))];
    const V f(0, 0, late < 0 ? -k * late : 0.0);
    const double pen = std::max(0.0, -z.back());
    if (i > 0) {
      const V step(0, 0, z[i] - z[i - 1]);
      returned += last_f.dot(step);
      *worst_miss = std::max(*worst_miss, std::abs(last_f.dot(step - last_step)));
      last_step = step;
    }
    last_f = controller.Apply(f, V(0, 0, z.back()), 0.5 * k * pen * pen);
    EXPECT_LE(last_f.norm(), f.norm() + 1e-15);  // never raises the force
    if (f.norm() > 0) {
      EXPECT_GE(last_f.dot(f), 0.0);  // never reverses it
    }
  }
  *dissipated = controller.dissipated_J();
  return returned;
}

TEST(PassivityControllerTest, NeverReturnsMoreEnergyThanItTookIn) {
  for (int lag : {0, 3, 10}) {
    double miss = 0, dissipated = 0, unused = 0;
    const double returned = ReturnedEnergy(lag, true, &miss, &dissipated);
    const double plain = ReturnedEnergy(lag, false, &unused, &unused);
    // 100 in-and-out cycles; each may miss by a tick's misprediction, plus the slack.
    const double bound = PassivityParams{}.reserve_J + 100 * miss;
    std::printf("lag %d: returned %.3g J (plain law %.3g J), bound %.3g J\n", lag, returned, plain,
                bound);
    EXPECT_LE(returned, bound) << "lag " << lag;
    EXPECT_GT(plain, 2 * bound);  // the sampled, late spring alone is active: the test can fail
    EXPECT_GT(dissipated, 0.0);
  }
}

TEST(PassivityControllerTest, APassiveDamperIsLeftAlone) {
  PassivityController controller;
  double z = 0, last = 0;
  for (int i = 0; i < 5000; ++i) {
    z = 0.003 * std::sin(i * 0.01);
    const V f(0, 0, -10.0 * (z - last) / 1e-3);  // a damper on the port's own velocity
    last = z;
    const V out = controller.Apply(f, V(0, 0, z), 0.0);
    EXPECT_EQ(out, f) << i;
  }
  EXPECT_EQ(controller.dissipated_J(), 0.0);
}

TEST(PassivityControllerTest, RampedChargeCanPushTheToolOut) {
  // A wall appears around a resting tool and ramps in; the charge lets it push the tool out.
  PassivityController controller;
  const double k = 1000.0, pen0 = 0.002;
  double scale = 0, z = -pen0, pushed = 0, spring_alone = 0;
  for (int i = 0; i < 400; ++i) {
    const double before = scale;
    scale = std::min(1.0, i / 200.0);
    const double pen = std::max(0.0, -z);
    const V f(0, 0, k * pen * scale);
    const double spring = 0.5 * k * pen * pen;
    const V out = controller.Apply(f, V(0, 0, z), spring * scale, spring * (scale - before));
    if (i >= 200) {
      z += 1e-5;  // the tool gives way
      pushed += out.z();
      spring_alone += f.z();
    }
  }
  EXPECT_GT(spring_alone, 0.9 * k * pen0 / 2 * 200);
  EXPECT_NEAR(pushed, spring_alone, 0.05 * spring_alone);  // it pushed as the spring would
}

TEST(PassivityControllerTest, DisabledPassesTheForceAndBadInputGivesZero) {
  PassivityController off(PassivityParams{false, 0});
  EXPECT_EQ(off.Apply(V(0, 0, 3), V(0, 0, NAN), 0), V(0, 0, 3));
  PassivityController on;
  EXPECT_EQ(on.Apply(V(0, 0, 3), V(0, 0, NAN), 0), V::Zero());
  EXPECT_EQ(on.Apply(V(0, 0, NAN), V(0, 0, 0), 0), V::Zero());
  EXPECT_EQ(on.Apply(V(0, 0, 3), V(0, 0, 0), INFINITY), V::Zero());
  const testing::AllocationGuard guard;
  for (int i = 0; i < 1000; ++i) on.Apply(V(0, 0, 1), V(0, 0, 1e-6 * i), 1e-3);
  EXPECT_EQ(guard.allocations(), 0);
}

}  // namespace
}  // namespace keepout
