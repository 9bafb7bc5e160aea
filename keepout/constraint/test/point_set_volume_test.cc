#include "keepout/constraint/point_set_volume.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/common/test_utilities/allocation_guard.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

// Tissue seen by the camera: a patch at depth 80 mm, facing the camera (normal -z), sampled on a
// jittered 0.5 mm grid over x, y in [-10, 10] mm.
std::vector<Eigen::Vector3f> FlatPatch(std::mt19937& rng) {
  std::uniform_real_distribution<float> jitter(-0.0001f, 0.0001f);
  std::vector<Eigen::Vector3f> points;
  for (int r = -20; r <= 20; ++r) {
    for (int c = -20; c <= 20; ++c)
      points.emplace_back(0.0005f * static_cast<float>(c) + jitter(rng),
                          0.0005f * static_cast<float>(r) + jitter(rng), 0.08f);
  }
  return points;
}

TEST(PointSetVolumeTest, FlatPatchIsExactAndNotBumpy) {
  std::mt19937 rng(1);
  const PointSetVolume volume(FlatPatch(rng));
  const ForceLawParams params;
  std::uniform_real_distribution<double> lateral(-0.009, 0.009);
  for (double height : {0.003, 0.0, -0.002, -0.006}) {  // in front of and inside the wall
    double f_min = INFINITY, f_max = 0;
    for (int i = 0; i < 500; ++i) {
      const V x(lateral(rng), lateral(rng), 0.08 - height);  // towards the camera is -z
      const SurfaceQuery q = volume.Query(x);
      ASSERT_NEAR(q.d_m, height, 1e-7) << x.transpose();
      ASSERT_NEAR(q.n_C.z(), -1.0, 1e-6);
      EXPECT_NEAR((q.c_C - V(x.x(), x.y(), 0.08)).norm(), 0.0, 1e-7);
      const V f = WallForce(q, V::Zero(), params);
      if (height < 0) {  // straight out of the tissue
        EXPECT_NEAR(f.normalized().z(), -1.0, 1e-6);
      }
      f_min = std::min(f_min, f.norm());
      f_max = std::max(f_max, f.norm());
    }
    EXPECT_LT(f_max - f_min, 1e-4) << "bumpy at height " << height;  // 0.1 mN over the patch
  }
}

TEST(PointSetVolumeTest, NoForcePastThePatchEdges) {
  std::mt19937 rng(2);
  const PointSetVolume volume(FlatPatch(rng));
  const ForceLawParams params;
  const V inside(0.0095, 0.0, 0.0805);  // 0.5 mm deep, near the edge: still the patch
  const V beside(0.0150, 0.0, 0.0805);  // 5 mm beyond the edge, as deep
  EXPECT_GT(WallForce(volume.Query(inside), V::Zero(), params).norm(), 0.4);
  EXPECT_TRUE(std::isinf(volume.Query(beside).d_m));
  EXPECT_EQ(WallForce(volume.Query(beside), V::Zero(), params), V::Zero());
  EXPECT_TRUE(std::isinf(volume.Query({NAN, 0, 0.08}).d_m));
}

TEST(PointSetVolumeTest, SphereCapFacingTheCamera) {
  // A cap of a sphere (radius 30 mm, centre 110 mm away) facing the camera at the origin.
  const V centre(0, 0, 0.11);
  const double radius = 0.03;
  std::vector<Eigen::Vector3f> points;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(-1, 1);
  while (points.size() < 6000) {
    const V dir = V(unit(rng), unit(rng), unit(rng));
    if (dir.norm() > 1 || dir.norm() < 0.1) continue;
    const V p = centre + radius * dir.normalized();
    if ((p - centre).normalized().z() < -0.8) points.push_back(p.cast<float>());  // the near cap
  }
  const PointSetVolume volume(points);
  for (std::size_t i = 0; i < points.size(); i += 97) {
    const V radial = (points[i].cast<double>() - centre).normalized();
    EXPECT_GT(volume.normal(i).dot(radial), std::cos(3.0 * M_PI / 180))
        << i;  // outward, to the camera
  }
  std::uniform_real_distribution<double> depth(-0.004, 0.004);
  for (int i = 0; i < 300; ++i) {
    const V dir = V(0.3 * unit(rng), 0.3 * unit(rng), -1).normalized();
    const V x = centre + (radius + depth(rng)) * dir;
    const SurfaceQuery q = volume.Query(x);
    ASSERT_FALSE(std::isinf(q.d_m)) << x.transpose();
    EXPECT_NEAR(q.d_m, (x - centre).norm() - radius, 5e-5) << x.transpose();  // 0.05 mm
    EXPECT_GT(q.n_C.dot(dir), std::cos(3.0 * M_PI / 180));
  }
}

// An organised 160 x 120 view (f = 150 px) of the sphere above in front of a wall 150 mm away,
// with every 7th pixel a hole (no depth).
PointCloud SphereView(const V& centre, double radius) {
  const std::size_t w = 160, h = 120;
  std::vector<Eigen::Vector3f> points(w * h);
  for (std::size_t r = 0; r < h; ++r) {
    for (std::size_t c = 0; c < w; ++c) {
      const V ray =
          V((static_cast<double>(c) - 79.5) / 150, (static_cast<double>(r) - 59.5) / 150, 1)
              .normalized();
      const double b = ray.dot(centre), disc = b * b - centre.squaredNorm() + radius * radius;
      const double t = disc >= 0 ? b - std::sqrt(disc) : 0.15 / ray.z();
      points[r * w + c] = (t * ray).cast<float>();
      if ((r * w + c) % 7 == 0) points[r * w + c].setConstant(NAN);
    }
  }
  return PointCloud::Organized(w, h, std::move(points));
}

TEST(PointSetVolumeTest, OrganisedGridPathMatchesTheSphereAndTheSearchPath) {
  const V centre(0, 0, 0.11);
  const double radius = 0.03;
  const PointCloud cloud = SphereView(centre, radius);
  // The lasso: a disc of pixels over the cap, with the wall around it.
  std::vector<std::uint32_t> selected;
  for (std::uint32_t i = 0; i < cloud.size(); ++i) {
    const std::uint32_t row = i / 160, col = i % 160;
    const double dc = static_cast<double>(col) - 79.5, dr = static_cast<double>(row) - 59.5;
    if (dc * dc + dr * dr < 50.0 * 50.0) selected.push_back(i);
  }
  const auto grid = PointSetVolume::FromOrganisedSelection(cloud, selected);
  int on_sphere = 0, on_wall = 0, wall_facing = 0;
  for (std::size_t s = 0; s < selected.size(); ++s) {
    const V p = cloud.points[selected[s]].cast<double>();
    if (!p.allFinite()) {
      EXPECT_FALSE(grid->normal(s).allFinite());
      continue;
    }
    const V radial = (p - centre).normalized();
    if (std::abs((p - centre).norm() - radius) < 1e-6 && -radial.z() > 0.5) {  // not grazing
      ++on_sphere;
      ASSERT_GT(grid->normal(s).dot(radial), std::cos(3.0 * M_PI / 180)) << s;
    } else if (p.z() > 0.1499) {  // the wall: the sphere in front of it must not tilt it
      ++on_wall;
      wall_facing += grid->normal(s).z() < -0.9999 ? 1 : 0;
    }
  }
  EXPECT_GT(on_sphere, 1000);
  EXPECT_GT(on_wall, 500);
  EXPECT_EQ(wall_facing, on_wall);  // the depth jump keeps the two surfaces apart
  const auto mixed = PointSetVolume::FromOrganisedSelection(cloud, selected, V::Zero(),
                                                            PointSetVolume::kDefaultEdgeFactor, 2,
                                                            /*max_jump=*/1e9);
  int mixed_facing = 0;
  for (std::size_t s = 0; s < selected.size(); ++s) {
    const V p = cloud.points[selected[s]].cast<double>();
    if (p.allFinite() && p.z() > 0.1499) mixed_facing += mixed->normal(s).z() < -0.9999 ? 1 : 0;
  }
  EXPECT_LT(mixed_facing, on_wall);  // without it, the rim's normals tilt
  // Against the sphere in closed form and the neighbour-search path on the same points.
  const PointCloud points = ExtractPoints(cloud, selected);
  const PointSetVolume search(points.points);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> unit(-1, 1), depth(-0.003, 0.003);
  for (int i = 0; i < 300; ++i) {
    const V dir = V(0.4 * unit(rng), 0.4 * unit(rng), -1).normalized();
    const V x = centre + (radius + depth(rng)) * dir;
    const SurfaceQuery q = grid->Query(x);
    ASSERT_FALSE(std::isinf(q.d_m)) << x.transpose();
    EXPECT_NEAR(q.d_m, (x - centre).norm() - radius, 5e-5) << x.transpose();
    EXPECT_NEAR(q.d_m, search.Query(x).d_m, 5e-5) << x.transpose();
    EXPECT_GT(q.n_C.dot(dir), std::cos(3.0 * M_PI / 180));
  }
}

TEST(PointSetVolumeTest, OrganisedGridPathRejectsBadInput) {
  const PointCloud cloud = SphereView(V(0, 0, 0.11), 0.03);
  EXPECT_THROW(PointSetVolume::FromOrganisedSelection(cloud, {0, 1, 99999999}), InputError);
  EXPECT_THROW(PointSetVolume::FromOrganisedSelection(cloud, {1, 2, 3}), InputError);  // too few
  EXPECT_THROW(
      PointSetVolume::FromOrganisedSelection(PointCloud::Unorganized(cloud.points), {1, 2, 3}),
      InputError);
  std::vector<std::uint32_t> holes;
  for (std::uint32_t i = 0; i < cloud.size(); i += 7) holes.push_back(i);  // all without depth
  EXPECT_THROW(PointSetVolume::FromOrganisedSelection(cloud, holes), InputError);
  // The normals face the camera origin: a NaN one would turn them at random.
  std::mt19937 rng(2);
  EXPECT_THROW(PointSetVolume(FlatPatch(rng), V(0, NAN, 0)), InputError);
}

TEST(PointSetVolumeTest, NormalsFaceTheGivenCamera) {
  std::mt19937 rng(4);
  const auto points = FlatPatch(rng);
  EXPECT_LT(PointSetVolume(points).normal(0).z(), -0.99);
  EXPECT_GT(PointSetVolume(points, V(0, 0, 0.2)).normal(0).z(), 0.99);  // camera behind the patch
}

TEST(PointSetVolumeTest, TooFewPointsIsAnError) {
  std::vector<Eigen::Vector3f> points(11, Eigen::Vector3f(0, 0, 0.08f));
  for (std::size_t i = 0; i < points.size(); ++i) points[i].x() = 0.001f * static_cast<float>(i);
  EXPECT_THROW(PointSetVolume{points}, InputError);
  EXPECT_THROW(PointSetVolume(std::vector<Eigen::Vector3f>(100, Eigen::Vector3f::Constant(NAN))),
               InputError);
}

TEST(PointSetVolumeTest, QueryAllocatesNothing) {
  std::mt19937 rng(5);
  const PointSetVolume volume(FlatPatch(rng));
  std::uniform_real_distribution<double> coord(-0.012, 0.012);
  double sum = 0;
  const testing::AllocationGuard guard;
  for (int i = 0; i < 10000; ++i) {
    const SurfaceQuery q = volume.Query(V(coord(rng), coord(rng), 0.08 + 0.3 * coord(rng)));
    sum += std::isinf(q.d_m) ? 0 : q.d_m;
  }
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_NE(sum, 0);
}

}  // namespace
}  // namespace keepout
