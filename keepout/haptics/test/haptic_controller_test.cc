#include "keepout/haptics/haptic_controller.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "keepout/common/test_utilities/allocation_guard.h"
#include "keepout/constraint/mesh_volume.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

// A flat patch 80 mm from the camera, facing it (normal -z), 20 x 20 mm at 0.5 mm spacing.
PointSetVolume FlatVolume() {
  std::vector<Eigen::Vector3f> points;
  for (int r = -20; r <= 20; ++r) {
    for (int c = -20; c <= 20; ++c)
      points.emplace_back(0.0005f * static_cast<float>(c), 0.0005f * static_cast<float>(r), 0.08f);
  }
  return PointSetVolume(points);
}

// Where the volume's (float) samples put the surface.
const double kSurfaceZ = static_cast<double>(0.08f);

// The tool pose as a 100 Hz stream sees it at loop time t: the latest stamp and its position.
ToolSample Stream(double t, double (*depth_at)(double)) {
  ToolSample s;
  s.stamp_s = std::floor(t * 100 + 1e-9) / 100;
  s.z = kSurfaceZ + depth_at(s.stamp_s);  // +z is into the tissue
  return s;
}

double Approach(double t) { return -0.002 + 0.02 * t; }  // 20 mm/s into the patch, contact at 0.1 s

// The same patch as a mesh: 40 x 40 quads of 0.5 mm.
MeshVolume FlatMesh() {
  TriangleMesh mesh;
  for (int r = -20; r <= 20; ++r) {
    for (int c = -20; c <= 20; ++c)
      mesh.vertices.emplace_back(0.0005f * static_cast<float>(c), 0.0005f * static_cast<float>(r),
                                 0.08f);
  }
  for (std::uint32_t r = 0; r < 40; ++r) {
    for (std::uint32_t c = 0; c < 40; ++c) {
      const std::uint32_t a = r * 41 + c;
      mesh.triangles.push_back({a, a + 1, a + 42});
      mesh.triangles.push_back({a, a + 42, a + 41});
    }
  }
  return MeshVolume(mesh);
}

void ExpectApproachMatchesTheForceLaw(const SafetyVolume& volume) {
  HapticController controller{HapticConfig{}};
  for (int tick = 1; tick <= 400; ++tick) {
    const double t = tick * 1e-3;
    const ToolSample tool = Stream(t, Approach);
    const HapticOutput out = controller.Step(t, tool, &volume);
    const double depth = Approach(tool.stamp_s);
    if (t < 0.0295) {  // not armed yet
      EXPECT_EQ(out.f_C, V::Zero()) << t;
    }
    if (depth < 0) {  // in front of the wall: exactly zero
      EXPECT_EQ(out.f_C, V::Zero()) << t;
    }
    if (t > 0.25) {  // armed at 0.03, ramped in by 0.23, the velocity estimate settled
      EXPECT_FALSE(out.fault);
      EXPECT_NEAR(out.f_C.norm(), std::min(1000 * depth + 10 * 0.02, 4.0), 1e-6) << t;
      EXPECT_NEAR(out.f_C.normalized().z(), -1.0, 1e-9);  // out of the tissue, towards the camera
    }
  }
}

TEST(HapticControllerTest, ApproachMatchesTheForceLaw) {
  ExpectApproachMatchesTheForceLaw(FlatVolume());
}

TEST(HapticControllerTest, AMeshVolumeFeelsTheSame) {
  ExpectApproachMatchesTheForceLaw(FlatMesh());
}

TEST(HapticControllerTest, StaleStreamFadesOutAndReturnsSmoothly) {
  const PointSetVolume volume = FlatVolume();
  HapticController controller{HapticConfig{}};
  auto hold = [](double) { return 0.002; };  // 2 mm deep: 2 N
  double last = 0, fault_at = -1, max_step = 0;
  for (int tick = 1; tick <= 1500; ++tick) {
    const double t = tick * 1e-3;
    // The stream stops between 0.5 s and 0.8 s.
    ToolSample tool = Stream(t < 0.5 ? t : (t < 0.8 ? 0.499 : t), +hold);
    const HapticOutput out = controller.Step(t, tool, &volume);
    if (out.fault && t > 0.4 && fault_at < 0) fault_at = t;
    if (fault_at > 0 && t >= fault_at + 0.010 && t < 0.8) {
      EXPECT_EQ(out.f_C, V::Zero()) << t;
    }
    if (t > 0.3) max_step = std::max(max_step, std::abs(out.f_C.norm() - last));
    last = out.f_C.norm();
  }
  EXPECT_NEAR(fault_at, 0.49 + 0.025 + 0.001, 1.5e-3);  // the last pose (0.49) turned stale
  EXPECT_NEAR(last, 2.0, 1e-6);                         // and it came back
  EXPECT_LE(max_step, 2.0 / 10 + 1e-6);  // fade-out over 10 ticks; ramp-in over 200 ms
}

TEST(HapticControllerTest, NewVolumeWithTheToolInsideRampsIn) {
  const PointSetVolume a = FlatVolume(), b = FlatVolume();
  HapticController controller{HapticConfig{}};
  auto deep = [](double) { return 0.003; };
  double before = 0;
  for (int tick = 1; tick <= 1000; ++tick) {
    const double t = tick * 1e-3;
    const PointSetVolume* volume = t < 0.5 ? &a : &b;  // a new lasso at 0.5 s
    const HapticOutput out = controller.Step(t, Stream(t, +deep), volume);
    if (std::abs(t - 0.5) < 5e-4) {
      EXPECT_NEAR(before, 3.0, 1e-6);
      EXPECT_EQ(out.f_C.norm(), 0.0);  // the new volume starts from zero force
    }
    if (std::abs(t - 0.6) < 5e-4) {  // halfway
      EXPECT_NEAR(out.f_C.norm(), 1.5, 1e-6);
    }
    if (t > 0.71) {
      EXPECT_NEAR(out.f_C.norm(), 3.0, 1e-6);
    }
    before = out.f_C.norm();
  }
  EXPECT_EQ(controller.Step(1.001, Stream(1.001, +deep), nullptr).f_C, V::Zero());  // no volume
}

TEST(HapticControllerTest, NonFinitePoseGivesZeroForceAtOnce) {
  const PointSetVolume volume = FlatVolume();
  HapticController controller{HapticConfig{}};
  auto deep = [](double) { return 0.002; };
  for (int tick = 1; tick <= 400; ++tick)
    controller.Step(tick * 1e-3, Stream(tick * 1e-3, +deep), &volume);
  ToolSample bad = Stream(0.401, +deep);
  bad.x = NAN;
  const HapticOutput out = controller.Step(0.401, bad, &volume);
  EXPECT_EQ(out.f_C, V::Zero());
  EXPECT_TRUE(out.fault);
}

TEST(HapticControllerTest, AnyInputGivesABoundedForceWithoutAllocating) {
  const PointSetVolume volume = FlatVolume();
  HapticController controller{HapticConfig{}};
  std::mt19937_64 rng(9);
  const double specials[] = {NAN, INFINITY, -INFINITY, 1e30, -1e30, 0.0};
  std::uniform_real_distribution<double> near(-0.012, 0.012);
  std::uniform_int_distribution<int> pick(0, 11);
  auto draw = [&](double centre) {
    const int k = pick(rng);
    return k < 6 ? specials[k] : centre + near(rng);
  };
  const testing::AllocationGuard guard;
  double t = 0;
  for (int i = 0; i < 1'000'000; ++i) {
    t += 1e-3;
    ToolSample tool;
    tool.stamp_s = pick(rng) == 0 ? draw(t) : std::floor(t * 100) / 100;
    tool.x = draw(0);
    tool.y = draw(0);
    tool.z = draw(0.08);
    const HapticOutput out = controller.Step(t, tool, i % 1000 < 900 ? &volume : nullptr);
    if (!out.f_C.allFinite() || out.f_C.norm() > 4.0 * (1 + 1e-12))
      FAIL() << "input " << i << ": " << out.f_C.transpose();
  }
  EXPECT_EQ(guard.allocations(), 0);
}

}  // namespace
}  // namespace keepout
