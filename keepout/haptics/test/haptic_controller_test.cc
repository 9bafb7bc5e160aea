#include "keepout/haptics/haptic_controller.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/test_utilities/allocation_guard.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/constraint/placed_volume.h"
#include "keepout/haptics/test/flat_volume.h"

namespace keepout {
namespace {

using testing::FlatVolume;

using V = Eigen::Vector3d;

// Where the volume's (float) samples put the surface.
const double kSurfaceZ = static_cast<double>(0.08f);

// The tool pose as a 100 Hz stream sees it at loop time t: the latest stamp and its position.
ToolSample Stream(double t, double (*depth_at)(double)) {
  ToolSample s;
  s.stamp_s = std::floor(t * 100 + 1e-9) / 100;
  s.p_CT.z = kSurfaceZ + depth_at(s.stamp_s);  // +z is into the tissue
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
      EXPECT_FALSE(out.faulted());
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

TEST(HapticControllerTest, AStaleStreamIsZeroOnEveryTickUntilTheReArmThenRampsIn) {
  const PointSetVolume volume = FlatVolume();
  HapticController controller{HapticConfig{}};
  auto hold = [](double) { return 0.002; };  // 2 mm deep: 2 N
  double last = 0, fault_at = -1, rearm_at = -1, max_step = 0;
  for (int tick = 1; tick <= 1500; ++tick) {
    const double t = tick * 1e-3;
    // The stream stops between 0.5 s and 0.8 s.
    ToolSample tool = Stream(t < 0.5 ? t : (t < 0.8 ? 0.499 : t), +hold);
    const HapticOutput out = controller.Step(t, tool, &volume);
    if (out.faulted() && t > 0.4 && fault_at < 0) fault_at = t;
    if (fault_at > 0 && !out.faulted() && rearm_at < 0) rearm_at = t;
    if (fault_at > 0 && rearm_at < 0) {
      EXPECT_EQ(out.f_C, V::Zero()) << t;  // every tick of the fault
    }
    if (rearm_at > 0) max_step = std::max(max_step, std::abs(out.f_C.norm() - last));
    last = out.f_C.norm();
  }
  EXPECT_NEAR(fault_at, 0.49 + 0.025 + 0.001, 1.5e-3);  // the last pose (0.49) turned stale
  EXPECT_NEAR(rearm_at, 0.82, 1.5e-3);                  // the third fresh pose after 0.8
  EXPECT_NEAR(last, 2.0, 1e-6);                         // and it came back
  EXPECT_LE(max_step, 2.0 / 200 + 1e-6);                // through the 200 ms ramp
}

TEST(HapticControllerTest, ANewVolumeBlendsFromTheForceBeingSentNeverThroughZero) {
  // The second volume's surface stands 1 mm deeper: 3 N becomes 2 N.
  const PointSetVolume a = FlatVolume();
  std::vector<Eigen::Vector3f> deeper;
  for (int r = -20; r <= 20; ++r) {
    for (int c = -20; c <= 20; ++c)
      deeper.emplace_back(0.0005f * static_cast<float>(c), 0.0005f * static_cast<float>(r), 0.081f);
  }
  const PointSetVolume b(deeper);
  HapticController controller{HapticConfig{}};
  auto deep = [](double) { return 0.003; };
  const double f_b = 1000 * (kSurfaceZ + 0.003 - static_cast<double>(0.081f));
  double before = 0;
  for (int tick = 1; tick <= 1000; ++tick) {
    const double t = tick * 1e-3;
    const PointSetVolume* volume = t < 0.5 ? &a : &b;  // a new lasso at 0.5 s
    const HapticOutput out = controller.Step(t, Stream(t, +deep), volume);
    if (t > 0.25 && t < 0.5) {
      EXPECT_NEAR(out.f_C.norm(), 3.0, 1e-6) << t;
    }
    if (t >= 0.5) {
      // Linear from the force being sent to the new one's over 0.2 s: no step, no gap.
      const double s = std::clamp((t - 0.5) / 0.2, 0.0, 1.0);
      EXPECT_NEAR(out.f_C.norm(), (1 - s) * 3.0 + s * f_b, 1e-6) << t;
      EXPECT_LE(std::abs(out.f_C.norm() - before), (3.0 - f_b) / 200 + 1e-6) << t;
    }
    before = out.f_C.norm();
  }
  EXPECT_EQ(controller.Step(1.001, Stream(1.001, +deep), nullptr).f_C, V::Zero());  // cleared
  // After a clear, a volume ramps in from zero.
  const HapticOutput again = controller.Step(1.002, Stream(1.002, +deep), &a);
  EXPECT_EQ(again.f_C.norm(), 0.0);
}

// A refresh of a followed area changes the force a little: the blend takes the share of the
// ramp that the step is of swap_full_jump_N (1 N). 3 N to 2.9 N (the new surface 0.1 mm deeper)
// is handed over in 20 ms; with swap_full_jump_N = 0, the whole ramp, as for a new area.
TEST(HapticControllerTest, ASmallStepIsHandedOverInItsShareOfTheRamp) {
  const PointSetVolume a = FlatVolume();
  std::vector<Eigen::Vector3f> deeper;
  for (int r = -20; r <= 20; ++r) {
    for (int c = -20; c <= 20; ++c)
      deeper.emplace_back(0.0005f * static_cast<float>(c), 0.0005f * static_cast<float>(r),
                          0.0801f);
  }
  const PointSetVolume b(deeper);
  auto deep = [](double) { return 0.003; };
  const double f_b = 1000 * (kSurfaceZ + 0.003 - static_cast<double>(0.0801f));
  for (const double full_jump : {1.0, 0.0}) {
    HapticConfig config;
    config.swap_full_jump_N = full_jump;
    HapticController controller(config);
    const double blend = full_jump > 0 ? 0.2 * (3.0 - f_b) / full_jump : 0.2;
    for (int tick = 1; tick <= 1000; ++tick) {
      const double t = tick * 1e-3;
      const HapticOutput out = controller.Step(t, Stream(t, +deep), t < 0.5 ? &a : &b);
      if (t >= 0.5) {
        const double s = std::clamp((t - 0.5) / blend, 0.0, 1.0);
        EXPECT_NEAR(out.f_C.norm(), (1 - s) * 3.0 + s * f_b, 1e-6) << t << " " << full_jump;
      }
    }
  }
  EXPECT_NEAR(0.2 * (3.0 - f_b), 0.02, 1e-6);
}

// An area that goes away for good (a followed area lost for longer than its hold) is replaced
// by an EmptyVolume: the force fades linearly to zero over the ramp instead of dropping at once,
// and a null volume afterwards releases it.
TEST(HapticControllerTest, AnEmptyVolumeFadesTheForceOutOverTheRamp) {
  const PointSetVolume a = FlatVolume();
  const EmptyVolume empty;
  HapticController controller{HapticConfig{}};
  auto deep = [](double) { return 0.003; };  // 3 mm deep: 3 N
  double before = 0;
  for (int tick = 1; tick <= 1000; ++tick) {
    const double t = tick * 1e-3;
    const SafetyVolume* volume = t < 0.5 ? static_cast<const SafetyVolume*>(&a) : &empty;
    const HapticOutput out = controller.Step(t, Stream(t, +deep), volume);
    if (t > 0.25 && t < 0.5) {
      EXPECT_NEAR(out.f_C.norm(), 3.0, 1e-6) << t;
    }
    if (t >= 0.5) {
      const double s = std::clamp((t - 0.5) / 0.2, 0.0, 1.0);
      EXPECT_NEAR(out.f_C.norm(), (1 - s) * 3.0, 1e-6) << t;
      EXPECT_LE(std::abs(out.f_C.norm() - before), 3.0 / 200 + 1e-6) << t;
    }
    before = out.f_C.norm();
  }
  EXPECT_EQ(before, 0.0);
  const HapticOutput released = controller.Step(1.001, Stream(1.001, +deep), nullptr);
  EXPECT_EQ(released.f_C, V::Zero());
  EXPECT_FALSE(released.engaged);
}

TEST(HapticControllerTest, ANonFinitePoseGivesZeroOnEveryTickUntilTheReArm) {
  const PointSetVolume volume = FlatVolume();
  HapticController controller{HapticConfig{}};
  auto deep = [](double) { return 0.002; };
  for (int tick = 1; tick <= 400; ++tick)
    controller.Step(tick * 1e-3, Stream(tick * 1e-3, +deep), &volume);
  ToolSample bad = Stream(0.401, +deep);
  bad.p_CT.x = NAN;
  const HapticOutput out = controller.Step(0.401, bad, &volume);
  EXPECT_EQ(out.f_C, V::Zero());
  EXPECT_TRUE(out.faulted());
  // Then good poses again at 100 Hz: zero until the third fresh one (0.43), then the ramp.
  bool rearmed = false;
  for (int tick = 402; tick <= 700; ++tick) {
    const double t = tick * 1e-3;
    const HapticOutput o = controller.Step(t, Stream(t, +deep), &volume);
    if (!o.faulted() && !rearmed) {
      rearmed = true;
      EXPECT_NEAR(t, 0.43, 1.5e-3);
    }
    if (!rearmed) {
      EXPECT_EQ(o.f_C, V::Zero()) << t;
    }
    if (rearmed) {
      EXPECT_LE(o.f_C.norm(), 2.0 * std::min(1.0, (t - 0.43 + 1.5e-3) / 0.2) + 1e-6) << t;
    }
  }
}

// The jaws as a capsule: a closed box solid; the tip stays outside while the jaws cross a wall.
MeshVolume BoxSolid() {
  // 20 x 20 x 20 mm box, z from 0.08 to 0.1, x and y in [-0.01, 0.01], wound outwards.
  TriangleMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back(i & 1 ? 0.01f : -0.01f, i & 2 ? 0.01f : -0.01f, i & 4 ? 0.1f : 0.08f);
  const std::uint32_t faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6},
                                      {0, 1, 4}, {1, 5, 4}, {2, 6, 3}, {3, 6, 7},
                                      {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& f : faces) m.triangles.push_back({f[0], f[1], f[2]});
  EXPECT_GT(m.SignedVolume(), 0);
  return MeshVolume(m, V::Zero(), MeshVolume::Orientation::kWinding);
}

TEST(HapticControllerTest, JawsThatCrossAWallWithTheTipOutsideArePushedBackThroughIt) {
  const MeshVolume box = BoxSolid();
  HapticConfig config;
  config.tool.jaw_length_m = 0.010;
  HapticController controller(config);
  // The tip 2 mm left of the box's left wall (x = -0.01) at mid depth, the jaws pointing right
  // (towards the wrist) and moving in from far left: the last 2 mm... then 3 mm into the box.
  V last_f = V::Zero();
  for (int tick = 1; tick <= 600; ++tick) {
    const double t = tick * 1e-3;
    ToolSample tool;
    tool.stamp_s = t;
    const double tip_x = -0.03 + std::min(t, 0.5) * 0.03;  // ends at -0.015: 5 mm outside
    tool.p_CT.x = tip_x;
    tool.p_CT.z = 0.09;
    tool.has_axis = true;
    tool.axis_C.x = 1;  // wrist to the right: jaws span [tip_x, tip_x + 10 mm]
    const HapticOutput out = controller.Step(t, tool, &box);
    last_f = out.f_C;
    if (tip_x + 0.010 < -0.01) {
      EXPECT_EQ(out.f_C, V::Zero()) << t;
    }
  }
  // The jaws reach x = -0.005: 5 mm past the wall, pushed back out along -x at kp x 5 mm, capped.
  EXPECT_NEAR(last_f.x(), -4.0, 1e-6);
  EXPECT_NEAR(last_f.y(), 0, 1e-9);
  EXPECT_NEAR(last_f.z(), 0, 1e-9);
  // The bare tip point (jaw length 0) feels nothing there.
  HapticConfig point = config;
  point.tool.jaw_length_m = 0;
  HapticController tip_only(point);
  ToolSample tool;
  tool.p_CT.x = -0.015;
  tool.p_CT.z = 0.09;
  for (int tick = 1; tick <= 400; ++tick) {
    tool.stamp_s = tick * 1e-3;
    EXPECT_EQ(tip_only.Step(tool.stamp_s, tool, &box).f_C, V::Zero());
  }
}

// The controller passes each jaw sample a depth it knows from the one before (the depth is
// 1-Lipschitz), so deep jaws skip most of their depth queries. That must change nothing: the same
// jaws followed by independent proxies, each querying for itself, give the same proxies and so
// the same deepest penetration, tick by tick.
// The default jaws (10 mm) with the simulated tool's 0.5 mm radius.
HapticConfig JawsConfig() {
  HapticConfig config;
  config.tool.jaw_length_m = 0.010;
  config.tool.radius_m = 0.0005;
  return config;
}

TEST(HapticControllerTest, TheChainedDepthsChangeNoProxy) {
  const MeshVolume box = BoxSolid();
  const HapticConfig config = JawsConfig();
  HapticController controller(config);
  const int samples = config.tool.samples();
  const double spacing = config.tool.jaw_length_m / (samples - 1);
  SurfaceProxy independent[ToolShape::kMaxSamples];
  int deep = 0;
  for (int tick = 1; tick <= 5000; ++tick) {
    const double t = tick * 1e-3;
    ToolSample tool;
    tool.stamp_s = t;
    // Down through the top and across the left wall, the jaws tilted, up to 8 mm deep.
    tool.p_CT.x = -0.008 + 0.006 * std::sin(2 * M_PI * 0.3 * t);
    tool.p_CT.y = 0.003 * std::sin(2 * M_PI * 0.5 * t);
    tool.p_CT.z = 0.082 + 0.005 * std::sin(2 * M_PI * 0.7 * t);
    tool.has_axis = true;
    const V axis = V(0.4 * std::cos(2 * M_PI * 0.2 * t), 0.3, -1).normalized();
    tool.axis_C.x = axis.x();
    tool.axis_C.y = axis.y();
    tool.axis_C.z = axis.z();
    const HapticOutput out = controller.Step(t, tool, &box);
    if (out.faulted()) {
      for (auto& proxy : independent) proxy.Reset();
      continue;
    }
    double depth = 0;
    for (int i = 0; i < samples; ++i) {
      const V x = tool.p_CT.eigen() + (spacing * i) * axis;
      independent[i].Follow(box, x, config.tool.radius_m);
      depth = std::max(depth, (independent[i].position() - x).norm());
    }
    if (depth > 0.002) ++deep;
    if (depth > 0) {
      ASSERT_NEAR(out.d_m, -depth, 1e-12) << t;
    } else {
      ASSERT_GE(out.d_m, 0) << t;
    }
  }
  EXPECT_GT(deep, 1000);
}

// The jaws' clearance as reported, against the least distance of the capsule's samples (each
// the closest-point distance of the box, less the radius): never more than the truth; a lower
// bound beyond 1 cm; exact when inside. Under 1 cm it is within 10 % of the truth (the refresh's
// 2 % slack, and the motion since the last refresh) less what the jaws moved in the last few
// ticks: the controller refreshes three samples a tick at most, so a sample may wait
// ceil((11 - 1) / 2) ticks for its turn. Held still, the jaws read within 10 %.
TEST(HapticControllerTest, TheClearanceIsNeverMoreThanTheTruthAndWithinItsSlack) {
  const MeshVolume box = BoxSolid();
  const HapticConfig config = JawsConfig();
  HapticController controller(config);
  const int samples = config.tool.samples();
  const int lag = (samples - 1 + 1) / 2 + 1;
  std::vector<double> moved(1, 0.0);  // the most any sample moved in each tick
  std::vector<V> last(samples, V::Zero());
  int near = 0, inside = 0, still = 0;
  double worst = 1;
  for (int tick = 1; tick <= 9000; ++tick) {
    // A loop round and into the box's left half, at up to 60 mm/s; from 8 s on, held still
    // 3 mm outside the top (so that the report can catch up).
    const double t = std::min(tick, 8000) * 1e-3;
    ToolSample tool;
    tool.stamp_s = tick * 1e-3;
    tool.p_CT.x = -0.01 + 0.012 * std::cos(2 * M_PI * 0.5 * t);
    tool.p_CT.y = 0.008 * std::sin(2 * M_PI * 0.35 * t);
    tool.p_CT.z = 0.083 + 0.009 * std::sin(2 * M_PI * 0.8 * t);
    if (tick > 8000) tool.p_CT.z = 0.077;
    const HapticOutput out = controller.Step(tool.stamp_s, tool, &box);
    const V tip = tool.p_CT.eigen(), axis = -tip.normalized();
    double truth = INFINITY, step = 0;
    for (int i = 0; i < samples; ++i) {
      const V x = tip + config.tool.jaw_length_m * i / (samples - 1) * axis;
      truth = std::min(truth, box.Query(x).d_m - config.tool.radius_m);
      step = std::max(step, (x - last[i]).norm());
      last[i] = x;
    }
    moved.push_back(tick == 1 ? 0.0 : step);
    if (out.faulted()) continue;  // the first ticks, before the watchdog has armed
    if (truth < 0) {
      ++inside;
      ASSERT_LT(out.d_m, 0) << t;
      continue;
    }
    ASSERT_LE(out.d_m, truth + 1e-12) << t;
    if (out.d_m < 0.01) {
      ++near;
      double recent = 0;
      for (int k = 0; k < lag; ++k) recent += moved[moved.size() - 1 - k];
      ASSERT_GE(out.d_m, 0.9 * truth - recent - 1e-12) << t;
      worst = std::min(worst, out.d_m / truth);
      if (tick > 8000 + lag) {
        ++still;
        ASSERT_GE(out.d_m, 0.9 * truth - 1e-12) << t;
      }
    }
  }
  EXPECT_GT(near, 2000);
  EXPECT_GT(inside, 500);
  EXPECT_GT(still, 900);
  std::printf("clearance report / truth under 1 cm: worst %.4f over %d ticks\n", worst, near);
}

TEST(HapticControllerTest, TheToolRadiusAndTheMarginGrowTheSolid) {
  const MeshVolume box = BoxSolid();
  HapticConfig config;
  config.tool.jaw_length_m = 0;
  config.tool.radius_m = 0.0005;
  config.law.margin_m = 0.0005;
  HapticController controller(config);
  HapticOutput out;
  for (int tick = 1; tick <= 400; ++tick) {
    ToolSample tool;
    tool.stamp_s = tick * 1e-3;
    tool.p_CT.z = 0.08 - 0.0005;  // 0.5 mm in front of the top face: 0.5 mm inside the grown solid
    out = controller.Step(tool.stamp_s, tool, &box);
  }
  EXPECT_NEAR(out.f_C.z(), -0.5, 1e-5);  // the box's corners are floats
  EXPECT_NEAR(out.d_m, -0.0005, 1e-8);
}

// Steps `controller` at 1 kHz for 0.4 s, a fresh pose each tick with the tip at tip(t); the last
// output.
template <typename Tip>
HapticOutput Run400(HapticController* controller, const SafetyVolume& volume, Tip tip) {
  HapticOutput out;
  for (int tick = 1; tick <= 400; ++tick) {
    const double t = tick * 1e-3;
    ToolSample tool;
    tool.stamp_s = t;
    tool.p_CT = tip(t);
    out = controller->Step(t, tool, &volume);
  }
  return out;
}

TEST(HapticControllerTest, DampingActsAlongThePushOnlyOnASlidingContact) {
  // 2 mm into the top face, sliding sideways at 50 mm/s: eq. 3.2 taken literally (ṗ_d = 0, the
  // whole velocity damped) adds a 0.5 N drag along the slide; keepout's law does not.
  const MeshVolume box = BoxSolid();
  HapticConfig config;
  config.tool.jaw_length_m = 0;
  HapticController controller(config);
  const HapticOutput out = Run400(&controller, box, [](double t) {
    return V(-0.005 + 0.05 * std::max(0.0, t - 0.2), 0, 0.082);  // walls 5+ mm away
  });
  const V v(0.05, 0, 0);
  const V literal = 1000 * (out.proxy_C - out.contact_C) + 10 * (V::Zero() - v);
  EXPECT_NEAR(literal.x(), -0.5, 1e-3);
  EXPECT_NEAR(out.f_C.z(), -2.0, 1e-3);
  EXPECT_NEAR(out.f_C.x(), 0.0, 1e-5);
}

// Eq. 3.2's ṗ_d: the tissue moves. The wall's surface moves out, towards the camera, at
// 50 mm/s (the volume's SurfaceVelocity: a PlacedVolume told the tissue's motion; the volume
// itself is not moved here, so the depth is the tool's alone). A tool held still 2 mm inside is
// pushed by kp e + kd ṗ_d = 2 + 0.5 N; one backing out at 10 mm/s, 1 mm inside at the end, by
// kp e + kd (ṗ_d − v) = 1 + 0.4 N. The ablation, a volume that says nothing of its motion
// (ṗ_d = 0), gives 2 N and 1 - 0.1 N.
TEST(HapticControllerTest, ASurfaceThatMovesIsDampedByTheRelativeVelocity) {
  const auto box = std::make_shared<const MeshVolume>(BoxSolid());
  LinearVelocity out_of_tissue;
  out_of_tissue.b = V(0, 0, -0.05);  // -z: out of the tissue, towards the camera
  const PlacedVolume moving(box, Eigen::Isometry3d::Identity(), out_of_tissue);
  const PlacedVolume still(box, Eigen::Isometry3d::Identity());
  HapticConfig config;
  config.tool.jaw_length_m = 0;
  auto run = [&](const SafetyVolume& volume, double backing_out) {
    HapticController controller(config);
    return Run400(&controller, volume, [&](double t) {
      return V(0, 0, 0.082 - backing_out * std::max(0.0, t - 0.3));  // 2 mm in, backing out
    });
  };
  const HapticOutput held = run(moving, 0);
  EXPECT_NEAR(held.f_C.z(), -2.5, 1e-3);
  EXPECT_NEAR((held.v_surface_C - V(0, 0, -0.05)).norm(), 0, 1e-12);
  EXPECT_NEAR(run(moving, 0.01).f_C.z(), -1.4, 0.01);
  const HapticOutput ablation = run(still, 0);
  EXPECT_NEAR(ablation.f_C.z(), -2.0, 1e-3);
  EXPECT_EQ(ablation.v_surface_C, V::Zero());
  EXPECT_NEAR(run(still, 0.01).f_C.z(), -0.9, 0.01);
}

// A followed area's volume is refreshed at the camera's rate: every 33 ms a new PlacedVolume,
// the box moved to where the tissue is at that frame, with its velocity. The tissue breathes
// towards a tool held still, 0.5 to 3.5 mm deep (1 Hz, 1.5 mm, up to 9.4 mm/s): each refresh
// steps the law's force by up to 0.31 N. Each step is smoothed, and must be done by the next
// refresh: on the last tick before each refresh, the force is the law on the volume held (closed
// form: kp depth plus kd times the surface's speed along the push). Returns that error's p95.
// The ablation, each refresh blended over the whole ramp (swap_full_jump_N 0), lags by much of
// the force's swing; so did a blend as long as the step from the force being sent (1.05 N).
double RefreshedWallLag(double swap_full_jump_N) {
  const auto box = std::make_shared<const MeshVolume>(BoxSolid());
  HapticConfig config;
  config.tool.jaw_length_m = 0;
  config.swap_full_jump_N = swap_full_jump_N;
  HapticController controller(config);
  constexpr double kA = 0.0015, kHz = 1.0, kFrame = 1.0 / 30;
  auto offset = [](double t) { return -kA * (1 - std::cos(2 * M_PI * kHz * t)); };  // front face
  auto rate = [](double t) { return -kA * 2 * M_PI * kHz * std::sin(2 * M_PI * kHz * t); };
  std::vector<std::shared_ptr<const PlacedVolume>> frames;
  for (int k = 0; k * kFrame < 3.1; ++k) {
    LinearVelocity v;
    v.b = V(0, 0, rate(k * kFrame));
    frames.push_back(std::make_shared<const PlacedVolume>(
        box, Eigen::Isometry3d(Eigen::Translation3d(0, 0, offset(k * kFrame))), v));
  }
  std::vector<double> errors;
  for (int tick = 1; tick <= 3000; ++tick) {
    const double t = tick * 1e-3;
    const int k = static_cast<int>(std::floor(t / kFrame + 1e-9));
    ToolSample tool;
    tool.stamp_s = t;
    tool.p_CT.z = 0.0805;  // 0.5 mm into the box at rest
    const HapticOutput out = controller.Step(t, tool, frames[static_cast<std::size_t>(k)].get());
    const double depth = 0.0805 - (0.08 + offset(k * kFrame));
    const double law = std::min(4.0, 1000 * depth + 10 * -rate(k * kFrame));
    const bool frame_ends = static_cast<int>(std::floor((t + 1e-3) / kFrame + 1e-9)) != k;
    if (t > 0.5 && frame_ends) errors.push_back(std::abs(out.f_C.norm() - law));
  }
  std::sort(errors.begin(), errors.end());
  return errors[errors.size() * 95 / 100];
}

TEST(HapticControllerTest, ARefreshedWallIsFollowedNotLagged) {
  const double followed = RefreshedWallLag(1.0), ablation = RefreshedWallLag(0.0);
  std::printf(
      "force off the law on the held volume at each frame's end, p95: %.4f N (each "
      "step done by the next refresh), %.3f N (the whole ramp)\n",
      followed, ablation);
  // The tool is still, so the law holds once a blend is done (to the box's float vertices).
  EXPECT_LT(followed, 1e-4);
  EXPECT_GT(ablation, 0.3);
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
    tool.p_CT.x = draw(0);
    tool.p_CT.y = draw(0);
    tool.p_CT.z = draw(0.08);
    const HapticOutput out = controller.Step(t, tool, i % 1000 < 900 ? &volume : nullptr);
    if (!out.f_C.allFinite() || out.f_C.norm() > 4.0 * (1 + 1e-12))
      FAIL() << "input " << i << ": " << out.f_C.transpose();
  }
  EXPECT_EQ(guard.allocations(), 0);
}

TEST(HapticControllerTest, TheJawsOnTheSolidGiveABoundedForceWithoutAllocating) {
  const MeshVolume box = BoxSolid();
  HapticConfig config;
  config.tool.radius_m = 0.0005;
  HapticController controller(config);
  std::mt19937_64 rng(11);
  const double specials[] = {NAN, INFINITY, -INFINITY, 1e30, -1e30, 0.0};
  std::uniform_real_distribution<double> near(-0.015, 0.015), unit(-1, 1);
  std::uniform_int_distribution<int> pick(0, 40);
  auto draw = [&](double centre) {
    const int k = pick(rng);
    return k < 6 ? specials[k] : centre + near(rng);
  };
  const testing::AllocationGuard guard;
  double t = 0;
  V last = V::Zero();
  for (int i = 0; i < 100'000; ++i) {
    t += 1e-3;
    ToolSample tool;
    tool.stamp_s = t;
    // Mostly a smooth path in and out of the box, now and then a wild pose.
    tool.p_CT.x = i % 97 == 0 ? draw(0) : 0.012 * std::sin(t * 3);
    tool.p_CT.y = 0.004 * std::cos(t * 2);
    tool.p_CT.z = i % 89 == 0 ? draw(0.09) : 0.085 + 0.01 * std::sin(t * 5);
    tool.has_axis = true;
    tool.axis_C.x = i % 83 == 0 ? draw(0) : std::sin(t);
    tool.axis_C.y = unit(rng) * 0.1;
    tool.axis_C.z = i % 79 == 0 ? draw(0) : -std::cos(t);
    const HapticOutput out = controller.Step(t, tool, i % 5000 < 4900 ? &box : nullptr);
    if (!out.f_C.allFinite() || out.f_C.norm() > 4.0 * (1 + 1e-12))
      FAIL() << "input " << i << ": " << out.f_C.transpose();
    last = out.f_C;
  }
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_TRUE(last.allFinite());
}

// --- A moving camera (HapticConfig::track_camera) ---

CameraSample CameraAt(double t, const Eigen::Isometry3d& X_WC) { return CameraSample::At(t, X_WC); }

// A tool held still at p_W as a camera at X_WC reports it at time t.
ToolSample StillTool(double t, const V& p_W, const Eigen::Isometry3d& X_WC) {
  ToolSample tool;
  tool.stamp_s = t;
  tool.p_CT = Eigen::Vector3d(X_WC.inverse() * p_W);
  return tool;
}

// The camera when the area was drawn (A), and where it goes over one second: a 25 degree turn
// about a slanted axis through a point beyond the tissue, and 12 mm sideways (an ECM's pan and
// insertion).
const Eigen::Isometry3d kX_WA = [] {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(0.3, V(0.2, 1, 0.1).normalized()).toRotationMatrix();
  X.translation() = V(0.01, -0.02, 0.005);
  return X;
}();
Eigen::Isometry3d CameraPath(double t) {
  const double s = std::clamp(t - 0.4, 0.0, 1.0);  // still until 0.4 s, then moving for 1 s
  Eigen::Isometry3d move = Eigen::Isometry3d::Identity();
  move.translate(V(0.012 * s, 0, 0.1));
  move.rotate(Eigen::AngleAxisd(0.436 * s, V(0.3, -1, 0.2).normalized()));
  move.translate(V(0, 0, -0.1));
  return kX_WA * move;
}

// The tool held still on the tissue, 2 mm deep in the area's patch, while the camera moves: its
// pose arrives in the moving camera's frame. Followed, the force is the law's 2 N along the
// patch's normal on every tick, turned into the camera's current frame (closed form:
// R_CW R_WA (0, 0, -1)). The ablation: the same stream with the volume left in the camera frame
// (no tracking) feels the wall move away under the still tool.
TEST(HapticControllerTest, AFollowedCameraLeavesTheWallOnTheTissue) {
  const V tool_A(0.001, -0.002, kSurfaceZ + 0.002);
  const V tool_W = kX_WA * tool_A;
  auto patch = testing::SharedFlatVolume();
  const PlacedVolume placed(patch, kX_WA);
  HapticConfig tracking;
  tracking.track_camera = true;
  HapticController followed(tracking), fixed{HapticConfig{}};
  double worst_followed = 0, worst_fixed = 0;
  const testing::AllocationGuard guard;
  for (int tick = 1; tick <= 1600; ++tick) {
    const double t = tick * 1e-3;
    const Eigen::Isometry3d X_WC = CameraPath(t);
    const ToolSample tool = StillTool(t, tool_W, X_WC);
    const CameraSample camera = CameraAt(t, X_WC);
    const HapticOutput out = followed.Step(t, tool, &placed, &camera);
    const HapticOutput ablated = fixed.Step(t, tool, patch.get());
    if (t < 0.3) continue;  // armed at 0.03 s, ramped in by 0.23 s
    const V expected = X_WC.linear().transpose() * (kX_WA.linear() * V(0, 0, -2.0));
    ASSERT_FALSE(out.faulted()) << t;
    worst_followed = std::max(worst_followed, (out.f_C - expected).norm());
    worst_fixed = std::max(worst_fixed, (ablated.f_C - expected).norm());
    ASSERT_NEAR(out.d_m, -0.002, 1e-6) << t;
    // The proxy is reported where the surgeon sees it: in the camera's current frame.
    ASSERT_LT((X_WC * out.proxy_C - kX_WA * V(tool_A.x(), tool_A.y(), kSurfaceZ)).norm(), 1e-6);
  }
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_LT(worst_followed, 1e-6);
  EXPECT_GT(worst_fixed, 1.0) << "without tracking the camera's motion should move the wall";
}

// With tracking on, the camera's pose is part of the tool's: none yet, a stale one, or a
// non-finite one give zero force on every tick (PoseFault::kCameraStale), and a fresh one brings
// the force back through the ramp from zero.
TEST(HapticControllerTest, NoFreshCameraPoseGivesZeroForceUntilItIsBack) {
  const PlacedVolume placed(testing::SharedFlatVolume(), Eigen::Isometry3d::Identity());
  HapticConfig config;
  config.track_camera = true;
  config.max_camera_pose_age_s = 0.1;
  HapticController controller(config);
  auto deep = [](double) { return 0.002; };
  CameraSample camera = CameraAt(0, Eigen::Isometry3d::Identity());
  double fault_at = -1, back_at = -1, before = 0, max_step = 0;
  for (int tick = 1; tick <= 1500; ++tick) {
    const double t = tick * 1e-3;
    const bool streaming = t < 0.5 || t >= 0.9;  // the camera's stream stops for 0.4 s
    if (streaming) camera.stamp_s = t;
    if (t < 0.05) camera.stamp_s = 0;  // none yet
    CameraSample sent = camera;
    if (tick == 1200) sent.qw = NAN;  // one bad pose
    const HapticOutput out = controller.Step(t, Stream(t, +deep), &placed, &sent);
    if (t < 0.05) {  // the tool's own re-arm is named first; then the missing camera
      if (t < 0.03) {
        EXPECT_TRUE(out.fault == PoseFault::kNoPose || out.fault == PoseFault::kRearming) << t;
      } else {
        EXPECT_EQ(out.fault, PoseFault::kCameraStale) << t;
      }
      EXPECT_EQ(out.f_C, V::Zero());
    }
    if (t > 0.3 && t < 0.5) {
      EXPECT_NEAR(out.f_C.norm(), 2.0, 1e-6) << t;
    }
    if (out.fault == PoseFault::kCameraStale && t > 0.3 && fault_at < 0) fault_at = t;
    if (t > 0.6 && t < 0.9) {
      EXPECT_EQ(out.fault, PoseFault::kCameraStale) << t;
      EXPECT_EQ(out.f_C, V::Zero()) << t;
    }
    if (tick == 1200) {
      EXPECT_EQ(out.fault, PoseFault::kCameraStale);
      EXPECT_EQ(out.f_C, V::Zero());
    }
    if (t >= 0.9 && t < 1.15) {
      if (back_at < 0 && out.f_C.norm() > 0) back_at = t;
      max_step = std::max(max_step, out.f_C.norm() - before);
    }
    before = out.f_C.norm();
  }
  EXPECT_NEAR(fault_at, 0.499 + 0.1, 1.5e-3);  // the last pose (0.499) became too old
  EXPECT_NEAR(back_at, 0.9, 1.5e-3);
  EXPECT_LE(max_step, 2.0 / 200 + 1e-6);  // back through the 200 ms ramp
  EXPECT_NEAR(before, 2.0, 1e-6);         // and after the bad pose too
}

// A new area drawn from another camera pose replaces one drawn earlier on the same tissue (the
// same plane in W, each built in its own camera's frame): the force stays the same vector in W
// through the swap, as the blend keeps its start on the tissue while the camera turns.
TEST(HapticControllerTest, ANewAreaFromAnotherCameraPoseBlendsWithoutAJump) {
  const Eigen::Isometry3d X_WB = CameraPath(1.4);
  // B's patch is the same plane as A's, resampled in B's frame: its points are A's carried over.
  std::vector<Eigen::Vector3f> in_B;
  for (const Eigen::Vector3f& p : testing::FlatPatch())
    in_B.push_back((X_WB.inverse() * kX_WA * p.cast<double>()).cast<float>());
  const PlacedVolume a(testing::SharedFlatVolume(), kX_WA);
  const PlacedVolume b(std::make_shared<const PointSetVolume>(in_B), X_WB);
  HapticConfig config;
  config.track_camera = true;
  HapticController controller(config);
  const V tool_W = kX_WA * V(0.001, -0.002, kSurfaceZ + 0.002);
  V before = V::Zero();
  double worst_step = 0;
  for (int tick = 1; tick <= 2000; ++tick) {
    const double t = tick * 1e-3;
    const Eigen::Isometry3d X_WC = CameraPath(t);
    const ToolSample tool = StillTool(t, tool_W, X_WC);
    const CameraSample camera = CameraAt(t, X_WC);
    const HapticOutput out = controller.Step(t, tool, t < 1.0 ? &a : &b, &camera);
    const V f_W = X_WC.linear() * out.f_C;
    if (t > 0.3) {
      ASSERT_NEAR(f_W.norm(), 2.0, 1e-3) << t;
      worst_step = std::max(worst_step, (f_W - before).norm());
    }
    before = f_W;
  }
  EXPECT_LT(worst_step, 1e-3);
}

}  // namespace
}  // namespace keepout
