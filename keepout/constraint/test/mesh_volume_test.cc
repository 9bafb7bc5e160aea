#include "keepout/constraint/mesh_volume.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/common/test_utilities/allocation_guard.h"
#include "keepout/constraint/test/cube_mesh.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;
constexpr double kHalf = testing::kCubeHalf;

using testing::Cube;
using testing::CubeDistance;

// A flat grid patch at z = 80 mm facing the camera: n x n quads of 1 mm, centred on the axis.
TriangleMesh Patch(int n) {
  TriangleMesh mesh;
  for (int r = 0; r <= n; ++r) {
    for (int c = 0; c <= n; ++c)
      mesh.vertices.emplace_back(0.001f * static_cast<float>(2 * c - n) / 2,
                                 0.001f * static_cast<float>(2 * r - n) / 2, 0.08f);
  }
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const std::uint32_t a = static_cast<std::uint32_t>(r * (n + 1) + c);
      mesh.triangles.push_back({a, a + 1, a + static_cast<std::uint32_t>(n) + 2});
      mesh.triangles.push_back(
          {a, a + static_cast<std::uint32_t>(n) + 2, a + static_cast<std::uint32_t>(n) + 1});
    }
  }
  return mesh;
}

TEST(MeshVolumeTest, ClosedCubeMatchesTheClosedFormSignedDistance) {
  const MeshVolume volume(Cube(), V::Zero(), MeshVolume::Orientation::kWinding);
  EXPECT_EQ(volume.boundary_edge_count(), 0u);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-2 * kHalf, 2 * kHalf);
  for (int i = 0; i < 20000; ++i) {
    const V x(u(rng), u(rng), u(rng));
    const SurfaceQuery q = volume.Query(x);
    ASSERT_NEAR(q.d_m, CubeDistance(x), 1e-12) << x.transpose();
    ASSERT_NEAR(q.n_C.norm(), 1.0, 1e-12);
    ASSERT_LT((q.c_C + q.d_m * q.n_C - x).norm(), 1e-12);
  }
  // Off a corner and off an edge, where only the pseudo-normal gives the sign.
  EXPECT_NEAR(volume.Query(V::Constant(2 * kHalf)).d_m, std::sqrt(3.0) * kHalf, 1e-12);
  EXPECT_NEAR(volume.Query(V(2 * kHalf, 2 * kHalf, 0)).d_m, std::sqrt(2.0) * kHalf, 1e-12);
}

// A proxy's queries start from the triangle of its last one: the same answers, and the cheap
// clearance for a display stays within its slack of the closed form.
TEST(MeshVolumeTest, HintedQueriesAndTheSlackClearanceMatchTheClosedForm) {
  const MeshVolume volume(Cube(), V::Zero(), MeshVolume::Orientation::kWinding);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-2 * kHalf, 2 * kHalf), step(-kHalf / 20, kHalf / 20);
  std::uniform_int_distribution<std::uint32_t> any(0, 11);
  V x(0.5 * kHalf, 0.2 * kHalf, -0.3 * kHalf);
  std::uint32_t hint = SurfaceQuery::kNoFeature;
  for (int i = 0; i < 20000; ++i) {
    // A walk (hints from the last step), with a jump now and then (a stale hint).
    x = i % 50 == 0 ? V(u(rng), u(rng), u(rng)) : V(x + V(step(rng), step(rng), step(rng)));
    x = x.cwiseMax(-2 * kHalf).cwiseMin(2 * kHalf);
    const SurfaceQuery q = volume.QueryNear(x, i % 7 == 0 ? any(rng) : hint);
    ASSERT_NEAR(q.d_m, CubeDistance(x), 1e-12) << x.transpose();
    ASSERT_LT((q.c_C + q.d_m * q.n_C - x).norm(), 1e-12);
    ASSERT_LT(q.feature, 12u);
    hint = q.feature;
    if (CubeDistance(x) >= 0) {
      const double d = CubeDistance(x);
      std::uint32_t loose_hint = hint;
      const double clearance = volume.ClearanceNear(x, &loose_hint, 0.05);
      ASSERT_GE(clearance, d - 1e-12);
      ASSERT_LE(clearance, 1.05 * d + 1e-12);
      ASSERT_LT(loose_hint, 12u);  // the triangle it found
      std::uint32_t exact_hint = any(rng);
      ASSERT_NEAR(volume.ClearanceNear(x, &exact_hint, 0), d, 1e-12);
    }
  }
  // A hint that names no triangle is ignored.
  EXPECT_NEAR(volume.QueryNear(V::Constant(2 * kHalf), 1000).d_m, std::sqrt(3.0) * kHalf, 1e-12);
}

// A closed mesh proves a ball clear of its boundary (inside or out) exactly when the closed form
// says so; an open patch never does (it has no inside to keep).
TEST(MeshVolumeTest, OnlyAClosedMeshProvesABallClearOfItsBoundary) {
  const MeshVolume cube(Cube(), V::Zero(), MeshVolume::Orientation::kWinding);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2 * kHalf, 2 * kHalf);
  int clear = 0;
  for (int i = 0; i < 2000; ++i) {
    const V x(u(rng), u(rng), u(rng));
    const double d = std::fabs(CubeDistance(x));
    for (const double share : {0.5, 0.99, 1.01}) {
      const bool expected = share * d < d;
      clear += expected;
      ASSERT_EQ(cube.NoBoundaryWithin(x, share * d, SurfaceQuery::kNoFeature), expected) << i;
    }
  }
  EXPECT_EQ(clear, 4000);
  EXPECT_FALSE(cube.NoBoundaryWithin(V(NAN, 0, 0), 0.001, SurfaceQuery::kNoFeature));
  EXPECT_FALSE(cube.NoBoundaryWithin(V::Zero(), NAN, SurfaceQuery::kNoFeature));
  const MeshVolume patch(Patch(20));
  EXPECT_FALSE(patch.NoBoundaryWithin(V(0, 0, 0.05), 0.001, SurfaceQuery::kNoFeature));
}

TEST(MeshVolumeTest, OpenPatchIsExactInsideAndSilentPastItsEdges) {
  const MeshVolume volume(Patch(20));  // 20 x 20 mm, camera at the origin
  EXPECT_EQ(volume.boundary_edge_count(), 80u);
  const double surface = static_cast<double>(0.08f);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> lateral(-0.0099, 0.0099), depth(-0.01, 0.01);
  for (int i = 0; i < 20000; ++i) {
    // Grid vertices and edges too: every third query snaps onto the grid's lines.
    double x = lateral(rng), y = lateral(rng);
    if (i % 3 == 0) x = std::round(x * 1000) / 1000;
    if (i % 6 == 0) y = std::round(y * 1000) / 1000;
    const double z = surface + depth(rng);
    const SurfaceQuery q = volume.Query(V(x, y, z));
    ASSERT_NEAR(q.d_m, surface - z, 1e-12) << x << " " << y << " " << z;  // +: towards the camera
    ASSERT_NEAR((q.n_C - V(0, 0, -1)).norm(), 0.0, 1e-9);
  }
  // Past the edges: no surface there, whether in front of the patch or behind it.
  for (const V& x :
       {V(0.0105, 0, surface + 0.002), V(0, -0.012, surface - 0.001), V(0.011, 0.011, surface)}) {
    EXPECT_EQ(volume.Query(x).d_m, INFINITY) << x.transpose();
  }
  // Right above the boundary edge the wall still stands.
  EXPECT_NEAR(volume.Query(V(0.010, 0.003, surface + 0.001)).d_m, -0.001, 1e-12);
}

// Large enough for the index and the faces to be built side by side: the volume answers as the
// one-thread build does, query for query.
TEST(MeshVolumeTest, TwoThreadsBuildTheVolumeOneThreadBuilds) {
  TriangleMesh mesh = Patch(70);  // 9,800 triangles
  for (auto& v : mesh.vertices) v.z() += 0.004f * std::sin(300 * v.x()) * std::cos(200 * v.y());
  const MeshVolume one(mesh, V::Zero(), MeshVolume::Orientation::kTowardsCamera, 1);
  const MeshVolume two(mesh, V::Zero(), MeshVolume::Orientation::kTowardsCamera, 2);
  ASSERT_EQ(one.triangle_count(), two.triangle_count());
  ASSERT_EQ(one.boundary_edge_count(), two.boundary_edge_count());
  EXPECT_EQ(one.boundary_edge_count(), 4u * 70);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-0.04, 0.04), dz(-0.01, 0.01);
  int finite = 0;
  for (int q = 0; q < 2000; ++q) {
    const V x(u(rng), u(rng), 0.08 + dz(rng));
    const SurfaceQuery a = one.Query(x), b = two.Query(x);
    ASSERT_EQ(a.d_m, b.d_m) << q;
    ASSERT_EQ(a.feature, b.feature) << q;
    if (!std::isfinite(a.d_m)) continue;
    ++finite;
    ASSERT_EQ(a.n_C, b.n_C) << q;
    ASSERT_EQ(a.c_C, b.c_C) << q;
  }
  EXPECT_GT(finite, 1000);
}

TEST(MeshVolumeTest, BadMeshesAreRejected) {
  TriangleMesh none = Cube();
  none.triangles.clear();
  EXPECT_THROW(MeshVolume{none}, InputError);
  // The normals face the camera origin: a NaN one would turn them at random.
  EXPECT_THROW(MeshVolume(Patch(4), V(NAN, 0, 0)), InputError);
  TriangleMesh flat;
  flat.vertices = {{0, 0, 0.1f}, {0.001f, 0, 0.1f}, {0.002f, 0, 0.1f}};
  flat.triangles = {{0, 1, 2}, {0, 0, 1}};
  EXPECT_THROW(MeshVolume{flat}, InputError);  // only zero-area triangles
  TriangleMesh nan = Cube();
  nan.vertices[3].x() = NAN;
  EXPECT_THROW(MeshVolume{nan}, InputError);
  TriangleMesh out_of_range = Cube();
  out_of_range.triangles[0][1] = 99;
  EXPECT_THROW(MeshVolume{out_of_range}, InputError);
  // A degenerate triangle among good ones is left out.
  TriangleMesh mixed = Patch(4);
  mixed.triangles.push_back({0, 0, 1});
  EXPECT_EQ(MeshVolume(mixed).triangle_count(), 32u);
}

TEST(MeshVolumeTest, QueriesAllocateNothingAndNonFiniteIsOutside) {
  const MeshVolume volume(Patch(10));
  const testing::AllocationGuard guard;
  double sum = 0;
  for (int i = 0; i < 1000; ++i) sum += volume.Query(V(4e-6 * i, 0, 0.081)).d_m;
  EXPECT_EQ(volume.Query(V(NAN, 0, 0.08)).d_m, INFINITY);
  EXPECT_EQ(volume.Query(V(0, INFINITY, 0.08)).d_m, INFINITY);
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace keepout
