#include "keepout/sim/nephrectomy_trial.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/constraint/point_set_volume.h"
#include "keepout/selection/pnpoly.h"
#include "keepout/sim/trial_metrics.h"

namespace keepout {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Scripted contacts with known answers: three separate touches of 0.2, 0.5 and 0.3 s, and a
// flicker (off for 20 ms, under the 0.1 s debounce) inside the second.
TEST(CollisionCounterTest, CountsEntriesAndTheirDurations) {
  CollisionCounter counter(0.1);
  auto touching = [](double t) {
    if (t >= 1.0 && t < 1.2) return true;
    if (t >= 2.0 && t < 2.5) return !(t >= 2.2 && t < 2.22);
    return t >= 4.0 && t < 4.3;
  };
  for (int i = 0; i <= 5000; ++i) counter.Update(i * 1e-3, touching(i * 1e-3));
  counter.Finish(5.0);
  EXPECT_EQ(counter.collisions(), 3);
  // Each contact lasts from its first touching sample to its last: 1 ms less than its span.
  EXPECT_NEAR(counter.total_time_s(), 0.2 + 0.5 + 0.3, 4e-3);
  // A gap longer than the debounce makes two collisions.
  CollisionCounter strict(0.01);
  for (int i = 0; i <= 5000; ++i) strict.Update(i * 1e-3, touching(i * 1e-3));
  strict.Finish(5.0);
  EXPECT_EQ(strict.collisions(), 4);
  EXPECT_NEAR(strict.total_time_s(), 1.0 - 0.02, 5e-3);
  // A collision still open at the end counts up to the end.
  CollisionCounter open(0.1);
  open.Update(0.0, false);
  open.Update(1.0, true);
  open.Update(1.5, true);
  open.Finish(2.0);
  EXPECT_EQ(open.collisions(), 1);
  EXPECT_NEAR(open.total_time_s(), 1.0, 1e-12);
}

// A cut round a circle of radius rho encloses a regular polygon: A_s = (N/2) rho² sin(2 pi / N).
TEST(CutTrackerTest, AreaAndCoverageOfKnownCuts) {
  const Eigen::Vector2d centre(0.001, -0.002);
  const double tumour_area = kPi * 0.008 * 0.008;
  const double rho = 0.009;
  const int n = 720;
  CutTracker cut(centre, tumour_area);
  for (int i = 0; i <= n; ++i) {
    const double a = 2 * kPi * i / n + 0.3;
    if (i < n - 1) {
      EXPECT_FALSE(cut.encloses()) << i;
    }
    cut.Update(centre + rho * Eigen::Vector2d(std::cos(a), std::sin(a)), true);
  }
  EXPECT_TRUE(cut.encloses());
  EXPECT_NEAR(cut.enclosed_area_m2(), kPi * rho * rho, 1e-4 * kPi * rho * rho);
  EXPECT_NEAR(cut.healthy_removed_pct(), (81.0 - 64.0) / 64.0 * 100, 0.02);
  // Going round a second time, 1 mm further out over half the circle, counts that stretch
  // once, at its median radius, not twice.
  for (int i = 0; i <= n / 2; ++i) {
    const double a = 2 * kPi * i / n + 0.3;
    cut.Update(centre + (rho + 0.001) * Eigen::Vector2d(std::cos(a), std::sin(a)), true);
  }
  EXPECT_NEAR(cut.enclosed_area_m2(), 0.5 * kPi * rho * rho + 0.5 * kPi * std::pow(rho + 0.0005, 2),
              1e-3 * kPi * rho * rho);

  // A gap (the tool lifted over 40°) leaves those directions uncut until the cut comes back.
  CutTracker gappy(centre, tumour_area);
  for (int i = 0; i <= n; ++i) {
    const double deg = 360.0 * i / n;
    gappy.Update(
        centre + rho * Eigen::Vector2d(std::cos(deg * kPi / 180), std::sin(deg * kPi / 180)),
        !(deg > 100 && deg < 140));
  }
  EXPECT_FALSE(gappy.encloses());
  EXPECT_NEAR(gappy.covered_bins(), 360 - 40, 2);
  // Unfinished, it counts the tumour's edge where it has not cut: a tumour of radius 8 mm.
  std::array<double, 360> edge;
  edge.fill(0.008);
  CutTracker partial(centre, tumour_area, &edge);
  for (int i = 0; i <= n / 4; ++i) {
    const double a = 2 * kPi * i / n;
    partial.Update(centre + rho * Eigen::Vector2d(std::cos(a), std::sin(a)), true);
  }
  EXPECT_FALSE(partial.encloses());
  EXPECT_NEAR(partial.healthy_removed_pct(), 0.25 * (81.0 - 64.0) / 64.0 * 100, 0.3);
  // A square cut of side 2 s around the centre: A_s = 4 s².
  CutTracker square(centre, tumour_area);
  const double s = 0.01;
  const Eigen::Vector2d corners[] = {{s, s}, {-s, s}, {-s, -s}, {s, -s}, {s, s}};
  for (int c = 0; c < 4; ++c) {
    for (int i = 0; i < 100; ++i) {
      square.Update(centre + corners[c] + (corners[c + 1] - corners[c]) * i / 100.0, true);
    }
  }
  square.Update(centre + corners[4], true);
  EXPECT_TRUE(square.encloses());
  EXPECT_NEAR(square.enclosed_area_m2(), 4 * s * s, 2e-3 * 4 * s * s);
  // Four long strokes, one per side, leave most directions without a point: the radius comes
  // from where each stroke crosses them.
  CutTracker coarse(centre, tumour_area);
  for (const Eigen::Vector2d& corner : corners) coarse.Update(centre + corner, true);
  EXPECT_TRUE(coarse.encloses());
  EXPECT_NEAR(coarse.enclosed_area_m2(), 4 * s * s, 2e-3 * 4 * s * s);
}

class NephrectomyTrialTest : public ::testing::Test {
 protected:
  static const NephrectomyTask& Task() {
    static const NephrectomyTask task(MakeNephrectomyScene());
    return task;
  }
};

}  // namespace
}  // namespace keepout

namespace keepout {
namespace {

// A flat wall (a point-set volume on the plane z = 80 mm, facing the camera) that the hand means
// to enter by 2 mm: at rest the tool stops at k_hand e / (k_hand + kp scale), the closed form of
// the spring-and-wall balance, with the library's haptic controller in the loop.
TEST(HandOnMasterTest, RestsWhereTheHandAndTheWallBalance) {
  std::vector<Eigen::Vector3f> points;
  for (int i = -40; i <= 40; ++i) {
    for (int j = -40; j <= 40; ++j)
      points.emplace_back(static_cast<float>(i) * 2.5e-4f, static_cast<float>(j) * 2.5e-4f, 0.08f);
  }
  const PointSetVolume wall(points);
  for (const double scale : {0.2, 0.4, 1.0}) {
    SurgeonModel model;
    model.motion_scale = scale;
    const Eigen::Vector3d start(0, 0, 0.075);
    HandOnMaster hand(model, start);
    HapticController controller{HapticConfig{}};
    const double e = 0.002;
    const Eigen::Vector3d aim(0, 0, 0.08 + e);
    double t = 0;
    Eigen::Vector3d force = Eigen::Vector3d::Zero();
    double deepest = 0;
    for (int tick = 0; tick < 4000; ++tick, t += 1e-3) {
      const Eigen::Vector3d tool = hand.tool_C();
      const Eigen::Vector3d port = scale * hand.master();  // in the tool's units
      ToolSample pose;
      pose.stamp_s = 1 + t;
      pose.p_CT = tool;
      pose.has_master = true;
      pose.p_CM = port;
      force = controller.Step(1 + t, pose, &wall).f_C;
      hand.Step(aim, Eigen::Vector3d::Zero(), force, 1e-3);
      deepest = std::max(deepest, hand.tool_C().z() - 0.08);
    }
    const double expected =
        model.hand_stiffness_N_per_m * e / (model.hand_stiffness_N_per_m + 1000.0 * scale);
    const double penetration = hand.tool_C().z() - 0.08;
    std::printf(
        "scale %.1f: rests %.3f mm into the wall (closed form %.3f), deepest %.3f mm, "
        "%.2f N\n",
        scale, penetration * 1e3, expected * 1e3, deepest * 1e3, force.norm());
    EXPECT_NEAR(penetration, expected, 0.02 * expected);
    EXPECT_NEAR(force.norm(), 1000.0 * penetration, 0.02 * 1000.0 * penetration);
    // Without the wall the tool reaches the aim.
    HandOnMaster free_hand(model, start);
    for (int tick = 0; tick < 4000; ++tick)
      free_hand.Step(aim, Eigen::Vector3d::Zero(), {0, 0, 0}, 1e-3);
    EXPECT_NEAR((free_hand.tool_C() - aim).norm(), 0, 1e-6);
  }
}

// A bad setting of the simulation is named with its value.
TEST(TrialConfigTest, BadSettingsAreNamedWithTheirValue) {
  const auto error_of = [](const TrialConfig& c) {
    try {
      c.Validate();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  TrialConfig config;
  EXPECT_EQ(error_of(config), "no error");
  config.time_limit_s = 0;
  EXPECT_EQ(error_of(config), "trial.time_limit_s must be finite and > 0, got 0");
  config = {};
  config.surgeon.speed_variation = 1;
  EXPECT_EQ(error_of(config), "surgeon.speed_variation must be in [0, 1), got 1");
  config = {};
  config.rebuild_every_frames = -1;
  EXPECT_EQ(error_of(config), "trial.rebuild_every_frames must be finite and >= 0, got -1");
  config = {};
  config.pixel_step = 0;
  EXPECT_EQ(error_of(config), "trial.pixel_step must be a whole number in [1, 16], got 0");
  config = {};
  config.haptics.law.kd_Ns_per_m = NAN;
  EXPECT_EQ(error_of(config), "trial.haptics.kd must be finite and >= 0, got nan");
  ProceduralScene scene;
  scene.tumour_protrusion_m = 2 * scene.tumour_radius_m;
  try {
    scene.Validate();
    ADD_FAILURE() << "a tumour protruding by its diameter was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("scene.tumour_protrusion_m must be less than the "
                                          "tumour's diameter (",
                                          0),
              0u)
        << e.what();
  }
}

// The constrained trial draws its area through the console the node runs: pointer mode, the
// stroke, the build, armed, in that order, and the armed area is exactly the recorded lasso's
// selection by the thesis's own algorithm (PNPOLY on every point's pixel).
TEST_F(NephrectomyTrialTest, TheAreaIsDrawnThroughTheConsole) {
  TrialConfig config;
  config.time_limit_s = 1;  // the drawing is what this test looks at
  TrialRecording rec;
  const TrialResult r = Task().Run(Modality::kConstrained, MakeParticipant(2, 1), 1, config, &rec);
  ASSERT_GE(rec.console.size(), 4u);
  const auto starts = [&](std::size_t i, const std::string& text) {
    return rec.console[i].rfind(text, 0) == 0;
  };
  EXPECT_TRUE(starts(0, "drawing: pointer mode: close the gripper")) << rec.console[0];
  EXPECT_TRUE(starts(1, "drawing: drawing the safety area")) << rec.console[1];
  const std::size_t n = rec.console.size();
  EXPECT_TRUE(starts(n - 2, "drawing: building the safety area")) << rec.console[n - 2];
  EXPECT_TRUE(starts(n - 1, "armed: safety area armed")) << rec.console[n - 1];
  ASSERT_TRUE(rec.lasso.has_value());
  const std::vector<std::uint32_t> pnpoly =
      SelectPointsPnpoly(Task().area_cloud(), Task().rig().left, *rec.lasso,
                         /*organised_pixels=*/true);
  EXPECT_GT(pnpoly.size(), 10000u);
  EXPECT_EQ(rec.selected, pnpoly);
  EXPECT_EQ(r.volume_points, pnpoly.size());
  EXPECT_GT(r.drawing_time_s, 0);
  EXPECT_EQ(rec.console[n - 1].find("every"), std::string::npos) << rec.console[n - 1];

  // TrialConfig::pixel_step reaches the console's solid (its summary says so); the selection is
  // the same.
  config.pixel_step = 2;
  TrialRecording stepped;
  Task().Run(Modality::kConstrained, MakeParticipant(2, 1), 1, config, &stepped);
  ASSERT_FALSE(stepped.console.empty());
  EXPECT_NE(stepped.console.back().find("(every 2 pixels)"), std::string::npos)
      << stepped.console.back();
  EXPECT_EQ(stepped.selected, rec.selected);
}

// The whole trial: a surgeon who never reacts and drifts widely, through the same noise, goes
// less deep into the arteries when the constraint pushes back.
TEST_F(NephrectomyTrialTest, TheConstraintReducesPenetration) {
  if (KEEPOUT_SANITIZER_BUILD) {
    GTEST_SKIP() << "six 90 s trials take 9 minutes under a sanitizer; the plain build runs this "
                    "single-threaded test, and TheAreaCanComeFromStereo runs a constrained trial "
                    "here";
  }
  TrialConfig config;
  config.reactions = false;  // never reacts: the force alone differs
  config.surgeon.drift_novice_m = config.surgeon.drift_expert_m = 0.0012;
  config.time_limit_s = 90;
  double free_depth = 0, constrained_depth = 0, free_time = 0, constrained_time = 0;
  for (int id = 1; id <= 3; ++id) {
    const Participant p = MakeParticipant(id, 7);
    const TrialResult a = Task().Run(Modality::kUnconstrained, p, 1, config);
    const TrialResult b = Task().Run(Modality::kConstrained, p, 1, config);
    free_depth += a.max_penetration_m;
    constrained_depth += b.max_penetration_m;
    free_time += a.collision_time_s;
    constrained_time += b.collision_time_s;
    EXPECT_EQ(a.peak_force_N, 0);  // no area, no force
    EXPECT_GT(b.peak_force_N, 0.1);
    EXPECT_LE(b.peak_force_N, 4.0 + 1e-9);
  }
  std::printf(
      "deepest into an artery: %.2f mm free, %.2f mm constrained; in collision %.1f s "
      "against %.1f s\n",
      free_depth / 3 * 1e3, constrained_depth / 3 * 1e3, free_time, constrained_time);
  // At rest the wall would keep a quarter of the depth (the closed form above); along a moving
  // cut, with the wall pushing up on the kidney as well as sideways, less: at least a fifth.
  EXPECT_LT(constrained_depth, 0.8 * free_depth);
  // Collision time is not compared here: with this wide drift the keep-out solid (grown by the
  // tool's radius) pushes the cut towards the tumour and the trial runs longer, so time in
  // contact is not a fair measure of one trial; `keepout study --reactions off` compares it over
  // the protocol.
}

}  // namespace
}  // namespace keepout

namespace keepout {
namespace {

// The safety area from the stereo pipeline's cloud (SGBM on the rendered pair), as on a real
// console: the cloud is close to the exact one, and the constrained trial gets its volume and
// force from it.
TEST(NephrectomyTaskTest, TheAreaCanComeFromStereo) {
  const NephrectomyTask task(MakeNephrectomyScene(), DefaultEndoscopeRig(), DepthSource::kStereo);
  std::vector<double> dz;
  for (std::size_t i = 0; i < task.area_cloud().points.size(); ++i) {
    const Eigen::Vector3f& s = task.area_cloud().points[i];
    const Eigen::Vector3f& e = task.left().cloud.points[i];
    if (s.allFinite() && e.allFinite()) dz.push_back(std::abs(s.z() - e.z()));
  }
  ASSERT_GT(dz.size(), 150000u);
  std::nth_element(dz.begin(), dz.begin() + static_cast<long>(dz.size() / 2), dz.end());
  EXPECT_LT(dz[dz.size() / 2], 4.6e-4);
  EXPECT_GT(dz[dz.size() / 2], 0);  // not the exact cloud
  TrialConfig config;
  config.time_limit_s = 20;
  config.reactions = false;  // so that the tool meets the solid rather than stepping back first
  const TrialResult r = task.Run(Modality::kConstrained, MakeParticipant(1, 1), 1, config);
  EXPECT_GT(r.volume_points, 10000u);
  EXPECT_GT(r.peak_force_N, 0.1);
}

}  // namespace
}  // namespace keepout

namespace keepout {
namespace {

// Collisions are judged on the arteries where they are at the moment: ArteryClearanceAt against
// brute force on the moved meshes (MovingAnatomy::SceneAt, each artery's vertices moved), with
// the jaws sampled in C as the trial samples them. Breathing is rigid, so the two agree exactly;
// with a bulge they agree on the sign and within the bulge's stretch.
TEST(NephrectomyTaskTest, ClearanceIsMeasuredOnTheMovingArteries) {
  const NephrectomyTask task(MakeNephrectomyScene());
  const TrialConfig config;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.003, 0.003), time(0.5, 7.5);
  for (const double bulge : {0.0, 0.002}) {
    TissueMotion motion;
    motion.breathing_amplitude_m = 0.005;
    motion.bulge_m = bulge;
    const MovingAnatomy anatomy(motion, task.scene());
    int inside = 0, compared = 0;
    for (int k = 0; k < 4; ++k) {
      const double t = time(rng);
      const NephrectomyScene moved = anatomy.SceneAt(task.scene(), t);
      std::vector<MeshVolume> arteries;
      for (const TriangleMesh& mesh : moved.arteries) {
        arteries.emplace_back(mesh, Eigen::Vector3d::Zero(), MeshVolume::Orientation::kWinding);
      }
      for (int j = 0; j < 40; ++j) {
        const TriangleMesh& artery = task.scene().arteries[static_cast<std::size_t>(j) % 2];
        const Eigen::Vector3d on = artery.vertices[rng() % artery.vertices.size()].cast<double>();
        const Eigen::Vector3d tip =
            anatomy.ToCamera(on + Eigen::Vector3d(u(rng), u(rng), u(rng)), t);
        const Eigen::Vector3d back = NephrectomyTask::JawAxis(tip);
        const int samples = 1 + static_cast<int>(std::ceil(config.jaw_length_m / 0.0003));
        double brute = INFINITY;
        for (int s = 0; s < samples; ++s) {
          const Eigen::Vector3d x = tip + config.jaw_length_m * s / (samples - 1) * back;
          for (const MeshVolume& v : arteries) brute = std::min(brute, v.Query(x).d_m);
        }
        brute -= config.tool_radius_m;
        const double got = task.ArteryClearanceAt(tip, anatomy, t, config);
        ++compared;
        if (brute < 0) ++inside;
        if (bulge == 0) {
          EXPECT_NEAR(got, brute, 1e-9) << t;
        } else {
          // The moved mesh's flat triangles against the bulging surface: tens of micrometres.
          EXPECT_LE(std::abs(got - brute),
                    anatomy.Lipschitz() * std::abs(brute + config.tool_radius_m) + 5e-5)
              << t << " " << got << " " << brute;
          if (std::abs(brute) > 1e-4) {
            EXPECT_EQ(got < 0, brute < 0) << t << " " << got << " " << brute;
          }
        }
      }
    }
    EXPECT_GT(inside, compared / 10);  // both collisions and clear tips were compared
    EXPECT_LT(inside, compared * 9 / 10);
  }
}

// The purpose: with the tissue breathing 5 mm under a still endoscope, the metrics follow the
// tissue. A surgeon who follows the motion (as people do) cuts much as on still tissue; the
// ablation, a surgeon who ignores it, slides across the anatomy: deeper into the arteries, more
// often, and slower.
TEST_F(NephrectomyTrialTest, TheSurgeonFollowsTheBreathingTissue) {
  if (KEEPOUT_SANITIZER_BUILD) {
    GTEST_SKIP() << "three 60 s trials; the plain build runs this single-threaded test";
  }
  TrialConfig still;
  still.time_limit_s = 60;
  TrialConfig breathing = still;
  breathing.motion.breathing_amplitude_m = 0.005;
  TrialConfig ignoring = breathing;
  ignoring.surgeon.tissue_following = 0;
  const Participant p = MakeParticipant(3, 1);
  TrialRecording rec;
  const TrialResult a = Task().Run(Modality::kUnconstrained, p, 1, still);
  const TrialResult b = Task().Run(Modality::kUnconstrained, p, 1, breathing, &rec);
  const TrialResult c = Task().Run(Modality::kUnconstrained, p, 1, ignoring);
  std::printf(
      "still: healthy %.1f %%, %d collisions, deepest %.2f mm, %.1f s; following: %.1f %%, "
      "%d, %.2f mm, %.1f s; ignoring: %.1f %%, %d, %.2f mm, %.1f s\n",
      a.healthy_removed_pct, a.collisions, a.max_penetration_m * 1e3, a.task_time_s,
      b.healthy_removed_pct, b.collisions, b.max_penetration_m * 1e3, b.task_time_s,
      c.healthy_removed_pct, c.collisions, c.max_penetration_m * 1e3, c.task_time_s);
  EXPECT_TRUE(a.completed);
  EXPECT_TRUE(b.completed);
  EXPECT_NEAR(b.healthy_removed_pct, a.healthy_removed_pct, 10);
  EXPECT_NEAR(b.task_time_s, a.task_time_s, 0.2 * a.task_time_s);
  // The tool moved with the tissue in C (by up to the 5 mm), while the cut recorded on the
  // tissue stayed near the tumour.
  double lo = INFINITY, hi = -INFINITY;
  for (const TrialSample& s : rec.samples) {
    const double v = Task().scene().v_C.dot(s.tool_C - s.tool_rest);
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  EXPECT_GT(hi - lo, 0.004);
  EXPECT_GT(c.max_penetration_m, 1.5 * b.max_penetration_m);
  EXPECT_GT(c.collisions, b.collisions);
  EXPECT_TRUE(!c.completed || c.task_time_s > 1.1 * b.task_time_s);
}

}  // namespace
}  // namespace keepout

namespace keepout {
namespace {

// The volume's error on moving tissue. The area's artery points are vertices of the solid's front
// surface, so on still tissue the error is 0. Under 5 mm of breathing the volume stays where it was
// drawn: a point's distance to the solid is at most how far it moved since (the triangle
// inequality), so the error lies within the excursion, and well above nothing.
TEST_F(NephrectomyTrialTest, AVolumeThatStaysWhereItWasDrawnMissesBreathingTissue) {
  TrialConfig still;
  still.time_limit_s = 15;
  TrialConfig breathing = still;
  breathing.motion.breathing_amplitude_m = 0.005;
  const Participant p = MakeParticipant(2, 1);
  const TrialResult a = Task().Run(Modality::kConstrained, p, 1, still);
  const TrialResult b = Task().Run(Modality::kConstrained, p, 1, breathing);
  std::printf("volume error p95: %.3f mm still, %.3f mm breathing 5 mm\n",
              a.volume_error_p95_m * 1e3, b.volume_error_p95_m * 1e3);
  EXPECT_LT(a.volume_error_p95_m, 1e-6);
  EXPECT_LE(b.volume_error_p95_m, 0.005 + 1e-9);
  EXPECT_GT(b.volume_error_p95_m, 0.0015);
  // Unconstrained trials have no volume.
  EXPECT_EQ(Task().Run(Modality::kUnconstrained, p, 1, breathing).volume_error_p95_m, 0);
}

}  // namespace
}  // namespace keepout

namespace keepout {
namespace {

// The constrained trial's area followed through the live console (TrialConfig::follow): the
// area's texture tracked in each 30 Hz frame of the breathing scene, the volume moved by the fitted
// rigid motion at once and rebuilt every third frame. Measured against the simulation's ground
// truth (the artery points of the area, where their tissue is at each moment), with the area
// that stays where it was drawn as the ablation: the same participant, surgeon and noise.
TEST_F(NephrectomyTrialTest, AFollowedAreaStaysOnTheBreathingTissue) {
  TrialConfig frozen;
  frozen.time_limit_s = KEEPOUT_SANITIZER_BUILD ? 2 : 6;
  frozen.reactions = false;
  frozen.motion.breathing_amplitude_m = 0.005;
  TrialConfig followed = frozen;
  followed.follow = true;
  const Participant p = MakeParticipant(2, 1);
  TrialRecording rec;
  const TrialResult a = Task().Run(Modality::kConstrained, p, 1, frozen);
  const TrialResult b = Task().Run(Modality::kConstrained, p, 1, followed, &rec);
  std::printf(
      "volume error p95: %.3f mm frozen, %.3f mm followed; %d frames followed, %d lost, "
      "live %.1f ms (p95) after each frame\n",
      a.volume_error_p95_m * 1e3, b.volume_error_p95_m * 1e3, b.followed_frames, b.lost_frames,
      b.volume_latency_p95_s * 1e3);
  // The drawing went through the live console as through the session: pointer mode, the stroke,
  // the build, armed; and the area holds as many points.
  ASSERT_GE(rec.console.size(), 4u);
  EXPECT_EQ(rec.console[0].rfind("drawing: pointer mode", 0), 0u) << rec.console[0];
  EXPECT_NE(std::find_if(rec.console.begin(), rec.console.end(),
                         [](const std::string& line) { return line.rfind("armed: ", 0) == 0; }),
            rec.console.end());
  ASSERT_TRUE(rec.lasso.has_value());
  EXPECT_GT(b.volume_points, 10000u);
  // Every frame of the cut moved the area (none lost: the tool does not cover the view here).
  const int frames = static_cast<int>(frozen.time_limit_s * frozen.motion.camera_hz);
  EXPECT_GE(b.followed_frames, frames - 2);
  EXPECT_EQ(b.lost_frames, 0);
  EXPECT_GT(b.volume_latency_p95_s, 0);
  EXPECT_TRUE(std::isnan(a.volume_latency_p95_s));
  // The goal (within 1 mm, p95), and far closer than the frozen area.
  EXPECT_LT(b.volume_error_p95_m, 0.001);
  if (!KEEPOUT_SANITIZER_BUILD) {  // 2 s of trial start at the breath's rest
    EXPECT_GT(a.volume_error_p95_m, 0.0015);
    EXPECT_LT(b.volume_error_p95_m, 0.1 * a.volume_error_p95_m);
  }
}

// Following is a no-op on still tissue: the trial is the one without it.
TEST_F(NephrectomyTrialTest, FollowingStillTissueChangesNothing) {
  TrialConfig plain;
  plain.time_limit_s = 5;
  plain.reactions = false;
  TrialConfig follow = plain;
  follow.follow = true;
  const Participant p = MakeParticipant(3, 1);
  const TrialResult a = Task().Run(Modality::kConstrained, p, 1, plain);
  const TrialResult b = Task().Run(Modality::kConstrained, p, 1, follow);
  EXPECT_EQ(a.volume_points, b.volume_points);
  EXPECT_EQ(a.collisions, b.collisions);
  EXPECT_EQ(a.peak_force_N, b.peak_force_N);
  EXPECT_EQ(a.healthy_removed_pct, b.healthy_removed_pct);
  EXPECT_EQ(b.followed_frames, 0);
  EXPECT_TRUE(std::isnan(b.volume_latency_p95_s));
}

}  // namespace
}  // namespace keepout
