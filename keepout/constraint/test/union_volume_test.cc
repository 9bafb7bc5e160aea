#include "keepout/constraint/union_volume.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/common/test_utilities/allocation_guard.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/constraint/placed_volume.h"
#include "keepout/constraint/test/cube_mesh.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;
using testing::CubeDistance;
using testing::kCubeHalf;

std::shared_ptr<const SafetyVolume> Cube() {
  return std::make_shared<const MeshVolume>(testing::Cube(), V::Zero(),
                                            MeshVolume::Orientation::kWinding);
}

Eigen::Isometry3d Pose(std::mt19937_64* rng, const V& at) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() =
      Eigen::Quaterniond(n(*rng), n(*rng), n(*rng), n(*rng)).normalized().toRotationMatrix();
  X.translation() = at;
  return X;
}

// A part that hides its box (SafetyVolume's default: the whole space), so that the union must
// query it every time: the reference for the pruning.
class Unboxed final : public SafetyVolume {
 public:
  explicit Unboxed(std::shared_ptr<const SafetyVolume> inner) : inner_(std::move(inner)) {}
  SurfaceQuery Query(const V& x) const noexcept override { return inner_->Query(x); }
  SurfaceQuery QueryNear(const V& x, std::uint32_t hint) const noexcept override {
    return inner_->QueryNear(x, hint);
  }
  double ClearanceNear(const V& x, std::uint32_t* hint, double slack) const noexcept override {
    return inner_->ClearanceNear(x, hint, slack);
  }
  bool NoBoundaryWithin(const V& x, double r, std::uint32_t hint) const noexcept override {
    return inner_->NoBoundaryWithin(x, r, hint);
  }

 private:
  std::shared_ptr<const SafetyVolume> inner_;
};

struct Scene {
  std::vector<Eigen::Isometry3d> poses;  // X_WA of each cube
  std::vector<std::shared_ptr<const SafetyVolume>> parts;
};

// Cubes in random orientations with centres `spacing` apart along x.
Scene Cubes(int n, double spacing, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Scene scene;
  for (int i = 0; i < n; ++i) {
    scene.poses.push_back(Pose(&rng, V(spacing * i, 0.001 * i, 0)));
    scene.parts.push_back(std::make_shared<const PlacedVolume>(Cube(), scene.poses.back()));
  }
  return scene;
}

// Brute force over the closed forms: the smallest signed distance, and which cube has it.
double Brute(const Scene& scene, const V& x, std::size_t* which = nullptr) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < scene.poses.size(); ++i) {
    const double d = CubeDistance(scene.poses[i].inverse() * x);
    if (d < best) {
      best = d;
      if (which) *which = i;
    }
  }
  return best;
}

// Separate cubes (the usual case: two arteries, a nerve): the union's signed distance, closest
// point and normal are exact against the closed form of the nearest cube, from outside and from
// inside, with or without hints, and the clearance is within its slack.
TEST(UnionVolumeTest, SeparateAreasGiveTheNearestAreasExactAnswer) {
  const Scene scene = Cubes(3, 4 * kCubeHalf, 21);
  const UnionVolume both(scene.parts);
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> ux(-3 * kCubeHalf, 11 * kCubeHalf),
      uy(-3 * kCubeHalf, 3 * kCubeHalf);
  std::uniform_int_distribution<std::uint32_t> any_hint;
  int inside = 0, second_or_third = 0;
  for (int i = 0; i < 20000; ++i) {
    const V x(ux(rng), uy(rng), uy(rng));
    std::size_t which = 0;
    const double d = Brute(scene, x, &which);
    const SurfaceQuery q = both.Query(x);
    ASSERT_NEAR(q.d_m, d, 1e-12) << "at " << x.transpose();
    ASSERT_NEAR(q.n_C.norm(), 1.0, 1e-12);
    ASSERT_LT((q.c_C + q.d_m * q.n_C - x).norm(), 1e-12);
    ASSERT_NEAR(CubeDistance(scene.poses[which].inverse() * q.c_C), 0.0, 1e-12);
    inside += d < 0;
    second_or_third += which > 0;
    // A hint, right or wrong, never changes the answer.
    ASSERT_NEAR(both.QueryNear(x, q.feature).d_m, d, 1e-12);
    ASSERT_NEAR(both.QueryNear(x, any_hint(rng)).d_m, d, 1e-12);
    if (d > 0) {
      std::uint32_t hint = any_hint(rng);
      const double clearance = both.ClearanceNear(x, &hint, 0.1);
      ASSERT_GE(clearance, d - 1e-12);
      ASSERT_LE(clearance, 1.1 * d + 1e-12);
      ASSERT_NEAR(both.ClearanceNear(x, &hint, 0.0), d, 1e-12);  // its own hint back
    }
    // A ball clear of every cube's boundary may be reported clear; one that reaches any never.
    EXPECT_FALSE(both.NoBoundaryWithin(x, 2.01 * std::abs(d), q.feature));
    const double r = 0.5 * std::abs(d);
    bool all_clear = true;
    for (const auto& part : scene.parts) all_clear &= part->NoBoundaryWithin(x, r, 0);
    EXPECT_EQ(both.NoBoundaryWithin(x, r, any_hint(rng)), all_clear);
  }
  EXPECT_GT(inside, 500);            // the samples reach into the cubes
  EXPECT_GT(second_or_third, 5000);  // and the nearest is often not the first
}

// Each area moves with its own tissue (issue 20): the union's surface velocity at the closest
// point is that of the part the brute force finds nearest, and a feature that names no part
// gives none.
TEST(UnionVolumeTest, TheSurfaceVelocityIsTheNearestPartsOwn) {
  const Scene cubes = Cubes(3, 4 * kCubeHalf, 21);
  std::vector<std::shared_ptr<const SafetyVolume>> parts;
  std::vector<LinearVelocity> velocity(3);
  for (std::size_t i = 0; i < 3; ++i) {
    velocity[i].b = V(0.01 * static_cast<double>(i + 1), 0, -0.02);
    velocity[i].A(0, 1) = 0.1 * static_cast<double>(i);
    parts.push_back(std::make_shared<const PlacedVolume>(Cube(), cubes.poses[i], velocity[i]));
  }
  const UnionVolume all(parts);
  std::mt19937_64 rng(24);
  std::uniform_real_distribution<double> ux(-3 * kCubeHalf, 11 * kCubeHalf),
      uy(-3 * kCubeHalf, 3 * kCubeHalf);
  for (int i = 0; i < 2000; ++i) {
    const V x(ux(rng), uy(rng), uy(rng));
    std::size_t which = 0;
    Brute(cubes, x, &which);
    const SurfaceQuery q = all.Query(x);
    ASSERT_NEAR((all.SurfaceVelocity(q.c_C, q.feature) - velocity[which].At(q.c_C)).norm(), 0,
                1e-12)
        << x.transpose();
  }
  EXPECT_EQ(all.SurfaceVelocity(V::Zero(), SurfaceQuery::kNoFeature), V::Zero());
  EXPECT_EQ(all.SurfaceVelocity(V::Zero(), UnionVolume::Encode(7, 0)), V::Zero());
}

// Overlapping areas: inside both, the answer is the one the point is deepest in (min d), and the
// pruning by the parts' boxes changes no answer (against the same parts without boxes).
TEST(UnionVolumeTest, OverlappingAreasAnswerForTheDeepestAndBoxesChangeNothing) {
  const Scene scene = Cubes(4, 1.2 * kCubeHalf, 23);
  std::vector<std::shared_ptr<const SafetyVolume>> unboxed;
  for (const auto& part : scene.parts) unboxed.push_back(std::make_shared<Unboxed>(part));
  const UnionVolume boxed_union(scene.parts), plain_union(unboxed);
  std::mt19937_64 rng(24);
  std::uniform_real_distribution<double> ux(-3 * kCubeHalf, 7 * kCubeHalf),
      uy(-2 * kCubeHalf, 2 * kCubeHalf);
  for (int i = 0; i < 20000; ++i) {
    const V x(ux(rng), uy(rng), uy(rng));
    const SurfaceQuery a = boxed_union.Query(x), b = plain_union.Query(x);
    ASSERT_NEAR(a.d_m, Brute(scene, x), 1e-12);
    ASSERT_EQ(a.d_m, b.d_m);
    ASSERT_EQ(a.c_C, b.c_C);
    ASSERT_EQ(a.feature, b.feature);
    if (a.d_m > 0) {
      std::uint32_t ha = a.feature, hb = b.feature;
      const double ca = boxed_union.ClearanceNear(x, &ha, 0.05);
      ASSERT_GE(ca, a.d_m - 1e-12);
      ASSERT_LE(ca, 1.05 * a.d_m + 1e-12);
      ASSERT_NEAR(plain_union.ClearanceNear(x, &hb, 0.05), ca, 0.05 * a.d_m + 1e-12);
    }
  }
}

// An open patch has no box (its "behind" is unbounded): far behind it, outside every box, the
// union still finds it.
TEST(UnionVolumeTest, AnOpenPatchIsNeverSkipped) {
  TriangleMesh patch;  // 20 mm square at z = 0.1 facing the camera at the origin
  for (const auto& [x, y] :
       {std::pair{-0.01f, -0.01f}, {0.01f, -0.01f}, {0.01f, 0.01f}, {-0.01f, 0.01f}})
    patch.vertices.emplace_back(x, y, 0.1f);
  patch.triangles = {{0, 1, 2}, {0, 2, 3}};
  auto open = std::make_shared<const MeshVolume>(patch);
  auto cube = std::make_shared<const PlacedVolume>(
      Cube(), Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, 0.09)));
  const UnionVolume both({cube, open});
  EXPECT_FALSE(both.Bounds().max().allFinite());
  const V behind(0, 0, 0.13);  // 30 mm behind the patch, 32 mm from the cube's box
  const SurfaceQuery q = both.Query(behind);
  EXPECT_NEAR(q.d_m, open->Query(behind).d_m, 1e-12);
  EXPECT_LT(q.d_m, -0.029);
}

TEST(UnionVolumeTest, OneAreaIsThatArea) {
  const Scene scene = Cubes(1, 0, 25);
  const UnionVolume one(scene.parts);
  std::mt19937_64 rng(26);
  std::uniform_real_distribution<double> u(-2 * kCubeHalf, 2 * kCubeHalf);
  for (int i = 0; i < 2000; ++i) {
    const V x(u(rng), u(rng), u(rng));
    const SurfaceQuery a = one.Query(x), b = scene.parts[0]->Query(x);
    ASSERT_EQ(a.d_m, b.d_m);
    ASSERT_EQ(a.c_C, b.c_C);
    ASSERT_EQ(a.n_C, b.n_C);
  }
}

TEST(UnionVolumeTest, QueriesAllocateNothingAndNonFiniteIsOutside) {
  const Scene scene = Cubes(3, 4 * kCubeHalf, 27);
  const UnionVolume both(scene.parts);
  const testing::AllocationGuard guard;
  double sum = 0;
  std::uint32_t hint = SurfaceQuery::kNoFeature;
  for (int i = 0; i < 1000; ++i) {
    const V x(4e-5 * i - 0.01, 0.001, 0.012);
    const SurfaceQuery q = both.QueryNear(x, hint);
    hint = q.feature;
    sum += q.d_m + both.ClearanceNear(x, &hint, 0.1) + both.NoBoundaryWithin(x, 1e-3, hint);
  }
  const SurfaceQuery q = both.Query(V::Constant(NAN));
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_EQ(q.d_m, INFINITY);
  EXPECT_FALSE(both.NoBoundaryWithin(V::Constant(NAN), 1e-3, hint));
}

TEST(UnionVolumeTest, BadPartsAreRefusedByName) {
  EXPECT_THROW(UnionVolume({}), InputError);
  EXPECT_THROW(UnionVolume({Cube(), nullptr}), InputError);
  std::vector<std::shared_ptr<const SafetyVolume>> many(UnionVolume::kMaxParts + 1, Cube());
  try {
    UnionVolume{many};
    ADD_FAILURE() << "17 areas accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "union volume: 17 areas, at most 16");
  }
}

}  // namespace
}  // namespace keepout
