#include "keepout/sim/tissue_motion.h"

#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "keepout/common/error.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/sim/site_map.h"
#include "keepout/sim/virtual_endoscope.h"

namespace keepout {
namespace {

TissueMotion Breathing(double amplitude_m, double hz = 0.25) {
  TissueMotion m;
  m.breathing_amplitude_m = amplitude_m;
  m.breathing_hz = hz;
  return m;
}

// Lujan's waveform in closed form: s = sin^(2n)(π f t), at rest at t = 0, peak at half a period,
// sin(π/4)^(2n) = 2^(−n) at a quarter; its rate against a central difference, and a point's
// velocity against the difference of its positions.
TEST(TissueMotionTest, BreathingFollowsLujansWaveform) {
  const NephrectomyScene scene = MakeNephrectomyScene();
  for (const int n : {1, 2, 3}) {
    TissueMotion m = Breathing(0.005, 0.25);
    m.lujan_power = n;
    const MovingAnatomy a(m, scene);
    EXPECT_EQ(a.Phase(0), 0);
    EXPECT_NEAR(a.Phase(2.0), 1, 1e-15);  // half of the 4 s period
    EXPECT_NEAR(a.Phase(1.0), std::pow(2.0, -n), 1e-15);
    EXPECT_NEAR(a.Phase(4.0 + 1.0), a.Phase(1.0), 1e-12);  // periodic
    for (const double t : {0.3, 1.1, 2.7, 3.9}) {
      const double h = 1e-6;
      EXPECT_NEAR(a.PhaseRate(t), (a.Phase(t + h) - a.Phase(t - h)) / (2 * h), 1e-7) << t;
      const Eigen::Vector3d q = scene.site_C + Eigen::Vector3d(0.004, -0.002, 0.001);
      const Eigen::Vector3d v = (a.ToCamera(q, t + h) - a.ToCamera(q, t - h)) / (2 * h);
      EXPECT_NEAR((a.Velocity(q, t) - v).norm(), 0, 1e-9) << t;
    }
  }
}

// Breathing alone is a rigid translation by A s(t) along the site's v axis: every point moves by
// the same vector, so distances on the anatomy are kept exactly; ToRest undoes it.
TEST(TissueMotionTest, BreathingIsRigidAlongTheTaskPlane) {
  const NephrectomyScene scene = MakeNephrectomyScene();
  const MovingAnatomy a(Breathing(0.005), scene);
  EXPECT_EQ(a.Lipschitz(), 0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.03, 0.03), time(0, 8);
  for (int k = 0; k < 1000; ++k) {
    const Eigen::Vector3d p = scene.site_C + Eigen::Vector3d(u(rng), u(rng), u(rng));
    const Eigen::Vector3d q = scene.site_C + Eigen::Vector3d(u(rng), u(rng), u(rng));
    const double t = time(rng);
    const Eigen::Vector3d shift = 0.005 * a.Phase(t) * scene.v_C;
    EXPECT_NEAR((a.ToCamera(p, t) - p - shift).norm(), 0, 1e-15);
    EXPECT_NEAR((a.ToCamera(p, t) - a.ToCamera(q, t)).norm(), (p - q).norm(), 1e-15);
    EXPECT_NEAR((a.ToRest(a.ToCamera(p, t), t) - p).norm(), 0, 1e-15);
  }
}

// The bulge: at the site it rises by D s(t) along the normal (towards the camera), three σ away
// it hardly moves, and ToRest is its exact inverse both ways; distances between tissue points
// stretch by no more than the Lipschitz bound.
TEST(TissueMotionTest, TheBulgeHasAnExactInverseAndBoundedStretch) {
  const NephrectomyScene scene = MakeNephrectomyScene();
  TissueMotion m = Breathing(0.005);
  m.bulge_m = 0.003;
  m.bulge_radius_m = 0.012;
  const MovingAnatomy a(m, scene);
  EXPECT_NEAR(a.Lipschitz(), 0.003 / 0.012 * std::exp(-0.5), 1e-15);
  const double t = 2.0;  // the peak
  EXPECT_NEAR(
      (a.ToCamera(scene.site_C, t) - scene.site_C - (0.005 * scene.v_C + 0.003 * scene.normal_C))
          .norm(),
      0, 1e-15);
  const Eigen::Vector3d far = scene.site_C + 0.036 * scene.u_C;  // 3 σ
  EXPECT_NEAR((a.ToCamera(far, t) - far - 0.005 * scene.v_C).norm(), 0.003 * std::exp(-4.5), 1e-12);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.03, 0.03), time(0, 8);
  double worst_stretch = 0;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d p = scene.site_C + Eigen::Vector3d(u(rng), u(rng), u(rng));
    const double tk = time(rng);
    EXPECT_NEAR((a.ToCamera(a.ToRest(p, tk), tk) - p).norm(), 0, 1e-11);
    EXPECT_NEAR((a.ToRest(a.ToCamera(p, tk), tk) - p).norm(), 0, 1e-11);
    const Eigen::Vector3d q = p + 0.002 * Eigen::Vector3d(u(rng), u(rng), u(rng)) / 0.03;
    const double rest = (p - q).norm(), moved = (a.ToCamera(p, tk) - a.ToCamera(q, tk)).norm();
    if (rest > 1e-6) worst_stretch = std::max(worst_stretch, std::abs(moved / rest - 1));
  }
  EXPECT_LE(worst_stretch, a.Lipschitz() + 1e-9);
  EXPECT_GT(worst_stretch, 0.5 * a.Lipschitz());  // the bound is nearly reached, not loose
}

TEST(TissueMotionTest, BadSettingsAreNamed) {
  const auto error_of = [](const TissueMotion& m) {
    try {
      m.Validate();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  TissueMotion m;
  EXPECT_EQ(error_of(m), "no error");
  EXPECT_FALSE(m.moving());
  m.breathing_amplitude_m = -0.001;
  EXPECT_EQ(error_of(m), "motion.breathing_amplitude_m must be finite and >= 0, got -0.001");
  m = {};
  m.breathing_hz = NAN;
  EXPECT_EQ(error_of(m).rfind("motion.breathing_hz must be", 0), 0u) << error_of(m);
  m = {};
  m.camera_hz = 0;
  EXPECT_EQ(error_of(m).rfind("motion.camera_hz must be", 0), 0u) << error_of(m);
  m = {};
  m.bulge_m = 0.02;  // 20 mm over σ = 15 mm: it would fold
  EXPECT_EQ(error_of(m).rfind("motion.bulge_m: a bulge of 20", 0), 0u) << error_of(m);
  EXPECT_NE(error_of(m).find("make it lower or wider"), std::string::npos);
}

// The endoscope sees the moving scene: every pixel's point, taken back to the rest frame, lies on
// the rest mesh of the object the pixel shows (so the meshes were moved, and moved by this
// motion); and the texture moves with the tissue: a patch of the kidney at rest reappears where
// its tissue went, not where it was.
TEST(TissueMotionTest, TheEndoscopeSeesTheTissueWhereItIs) {
  const NephrectomyScene scene = MakeNephrectomyScene();
  const StereoRig rig = DefaultEndoscopeRig();
  TissueMotion m = Breathing(0.004);
  m.bulge_m = 0.002;
  const MovingAnatomy a(m, scene);
  const double t = 2.0;
  const EndoscopeImage rest = RenderEndoscopePairAt(scene, MovingAnatomy({}, scene), 0, rig).first;
  const EndoscopeImage moved = RenderEndoscopePairAt(scene, a, t, rig).first;
  const MeshVolume kidney(scene.kidney, Eigen::Vector3d::Zero(), MeshVolume::Orientation::kWinding);
  std::size_t checked = 0, differ = 0;
  double worst = 0;
  for (std::size_t i = 0; i < moved.cloud.points.size(); i += 11) {
    const Eigen::Vector3f& p = moved.cloud.points[i];
    if (!p.allFinite()) continue;
    const int row = static_cast<int>(i / moved.cloud.width);
    const int col = static_cast<int>(i % moved.cloud.width);
    if (moved.object.at<std::uint8_t>(row, col) != static_cast<int>(SceneObject::kKidney)) continue;
    worst = std::max(worst, std::abs(kidney.Query(a.ToRest(p.cast<double>(), t)).d_m));
    ++checked;
    if (rest.cloud.points[i].allFinite() && (rest.cloud.points[i] - p).norm() > 1e-3f) ++differ;
  }
  ASSERT_GT(checked, 5000u);
  // The rest kidney's triangles against the moved triangles' planes: the bulge bends each
  // triangle, by far less than a tenth of a millimetre.
  EXPECT_LT(worst, 5e-5);
  EXPECT_GT(differ, checked / 2);  // the view changed

  // A 15x15 patch of kidney at rest, at the pixel of its tissue point and at the same pixel.
  cv::Mat rest_grey, moved_grey;
  cv::cvtColor(rest.colour, rest_grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(moved.colour, moved_grey, cv::COLOR_BGR2GRAY);
  // The first kidney pixel (on a coarse grid) whose patch is all kidney at rest and where its
  // tissue went.
  const auto all_kidney = [](const EndoscopeImage& image, int r, int c) {
    if (r < 7 || c < 7 || r + 7 >= image.object.rows || c + 7 >= image.object.cols) return false;
    for (int dr = -7; dr <= 7; ++dr) {
      for (int dc = -7; dc <= 7; ++dc) {
        if (image.object.at<std::uint8_t>(r + dr, c + dc) != static_cast<int>(SceneObject::kKidney))
          return false;
      }
    }
    return true;
  };
  const auto pixel_of = [&](const Eigen::Vector3d& x, int* r, int* c) {
    *r = static_cast<int>(std::lround(rig.left.fy * x.y() / x.z() + rig.left.cy));
    *c = static_cast<int>(std::lround(rig.left.fx * x.x() / x.z() + rig.left.cx));
  };
  int r0 = -1, c0 = -1, r1 = -1, c1 = -1;
  for (int r = 100; r < 400 && r0 < 0; r += 20) {
    for (int c = 100; c < 540 && r0 < 0; c += 20) {
      if (!all_kidney(rest, r, c)) continue;
      const Eigen::Vector3d q =
          rest.cloud.points[static_cast<std::size_t>(r) * 640 + static_cast<std::size_t>(c)]
              .cast<double>();
      pixel_of(a.ToCamera(q, t), &r1, &c1);
      if (all_kidney(moved, r1, c1)) r0 = r, c0 = c;
    }
  }
  ASSERT_GE(r0, 0) << "no kidney patch is in view at rest and moved";
  ASSERT_GT(std::abs(r1 - r0) + std::abs(c1 - c0), 20);  // it moved well beyond a patch
  const auto mad = [&](int r, int c) {
    double sum = 0;
    for (int dr = -7; dr <= 7; ++dr) {
      for (int dc = -7; dc <= 7; ++dc) {
        sum += std::abs(rest_grey.at<std::uint8_t>(r0 + dr, c0 + dc) -
                        moved_grey.at<std::uint8_t>(r + dr, c + dc));
      }
    }
    return sum / 225;
  };
  EXPECT_LT(mad(r1, c1), 0.6 * mad(r0, c0)) << mad(r1, c1) << " vs " << mad(r0, c0);
}

}  // namespace
}  // namespace keepout
