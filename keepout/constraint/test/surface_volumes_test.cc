// The surface stage's meshes as safety volumes: a mesh of the organised grid and a Poisson
// reconstruction feel like the point-set volume of the same samples (the thesis's two options of
// §3.4.3), against the sphere's closed-form distance.

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "keepout/constraint/force_law.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/constraint/point_set_volume.h"
#include "keepout/fixtures/surface_samples.h"
#include "keepout/surface/grid_mesh.h"
#include "keepout/surface/poisson.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

const PoissonParams Unhurried = [] {
  PoissonParams params;
  params.time_budget_s = 120;
  return params;
}();

TEST(SurfaceVolumesTest, AGridMeshVolumeFeelsLikeThePointSetVolume) {
  // A sphere cap (radius 30 mm, centre 110 mm away) seen by a 160 x 120 camera: the grid mesh
  // and the point set make the same wall within 0.05 mm.
  const V centre(0, 0, 0.11);
  const double radius = 0.03;
  const PointCloud cloud = testing::OrganisedView(160, 120, 150, [&](std::size_t r, std::size_t c) {
    const V ray =
        V((static_cast<double>(c) - 79.5) / 150, (static_cast<double>(r) - 59.5) / 150, 1);
    const V u = ray.normalized();
    const double b = u.dot(centre), disc = b * b - centre.squaredNorm() + radius * radius;
    return disc >= 0 ? (b - std::sqrt(disc)) * u.z() : NAN;  // depth along z, as View scales rays
  });
  std::vector<std::uint32_t> all;
  for (std::uint32_t i = 0; i < cloud.size(); ++i) {
    if (cloud.points[i].allFinite()) all.push_back(i);
  }
  const MeshVolume mesh(TriangulateGrid(cloud, all));
  const auto points = PointSetVolume::FromOrganisedSelection(cloud, all);
  const ForceLawParams law;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(-1, 1), depth(-0.003, 0.003);
  for (int i = 0; i < 300; ++i) {
    const V dir = V(0.4 * unit(rng), 0.4 * unit(rng), -1).normalized();
    const V x = centre + (radius + depth(rng)) * dir;
    const SurfaceQuery a = mesh.Query(x), b = points->Query(x);
    ASSERT_NEAR(a.d_m, (x - centre).norm() - radius, 5e-5) << x.transpose();
    ASSERT_NEAR(a.d_m, b.d_m, 5e-5) << x.transpose();
    EXPECT_NEAR((WallForce(a, V::Zero(), law) - WallForce(b, V::Zero(), law)).norm(), 0.0, 0.05);
  }
}

TEST(SurfaceVolumesTest, APoissonMeshVolumeFeelsLikeThePointSetVolume) {
  // The same dense cap as a reconstructed mesh and as a point set: the same wall, away from the
  // rim, within 0.1 mm and 0.1 N.
  const V centre(0, 0, 0.11);
  const double radius = 0.03;
  const testing::SurfaceSamples s = testing::SphereSamples(20000, centre, radius, 0.6);
  const MeshVolume mesh(ReconstructPoisson(s.points, s.normals, {}, Unhurried));
  const PointSetVolume points(s.points, V::Zero(), PointSetVolume::kDefaultEdgeFactor, s.normals);
  const ForceLawParams law;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(-1, 1), depth(-0.003, 0.003);
  for (int i = 0; i < 300; ++i) {
    const V dir = V(0.3 * unit(rng), 0.3 * unit(rng), -1).normalized();
    const V x = centre + (radius + depth(rng)) * dir;
    const SurfaceQuery a = mesh.Query(x), b = points.Query(x);
    ASSERT_NEAR(a.d_m, (x - centre).norm() - radius, 0.1e-3) << x.transpose();
    ASSERT_NEAR(a.d_m, b.d_m, 0.1e-3) << x.transpose();
    EXPECT_NEAR((WallForce(a, V::Zero(), law) - WallForce(b, V::Zero(), law)).norm(), 0.0, 0.1);
  }
}

}  // namespace
}  // namespace keepout
