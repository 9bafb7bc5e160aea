// keepout's Poisson against the packaged reference, PCL's pcl::Poisson (the thesis's choice), on
// the same oriented points. Built only where PCL is installed (scripts/install-deps.sh bench):
// PCL stays out of the library and out of the default test build.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>
#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/surface/poisson.h>

#include "keepout/cloud/triangle_mesh.h"
#include "keepout/proximity/mesh_index.h"
#include "keepout/proximity/point_set_index.h"
#include "keepout/surface/poisson.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

struct Samples {
  std::vector<Eigen::Vector3f> points, normals;
};

// A spherical cap seen by the camera (radius 30 mm, 110 mm away), normals towards it.
Samples Cap(std::size_t n) {
  const V centre(0, 0, 0.11);
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0)), z_min = std::cos(0.6);
  Samples s;
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1 - (1 - z_min) * (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    const double r = std::sqrt(1 - z * z), phi = golden * static_cast<double>(i);
    const V dir(r * std::cos(phi), r * std::sin(phi), -z);
    s.points.push_back((centre + 0.03 * dir).cast<float>());
    s.normals.push_back(dir.cast<float>());
  }
  return s;
}

TriangleMesh PclPoisson(const Samples& s) {
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud(new pcl::PointCloud<pcl::PointNormal>);
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    pcl::PointNormal p;
    p.x = s.points[i].x();
    p.y = s.points[i].y();
    p.z = s.points[i].z();
    p.normal_x = s.normals[i].x();
    p.normal_y = s.normals[i].y();
    p.normal_z = s.normals[i].z();
    cloud->push_back(p);
  }
  pcl::Poisson<pcl::PointNormal> poisson;  // the defaults: depth 8
  poisson.setInputCloud(cloud);
  pcl::PolygonMesh polygons;
  poisson.reconstruct(polygons);
  pcl::PointCloud<pcl::PointXYZ> vertices;
  pcl::fromPCLPointCloud2(polygons.cloud, vertices);
  TriangleMesh mesh;
  for (const auto& p : vertices) mesh.vertices.emplace_back(p.x, p.y, p.z);
  for (const auto& polygon : polygons.polygons) {
    const auto& v = polygon.vertices;
    for (std::size_t k = 1; k + 1 < v.size(); ++k) {
      mesh.triangles.push_back({static_cast<std::uint32_t>(v[0]), static_cast<std::uint32_t>(v[k]),
                                static_cast<std::uint32_t>(v[k + 1])});
    }
  }
  return mesh;
}

TEST(PoissonReferenceTest, AgreesWithPclWhereThereAreSamples) {
  const Samples s = Cap(5699);
  PoissonParams params;
  params.time_budget_s = 120;
  const TriangleMesh ours = ReconstructPoisson(s.points, s.normals, {}, params);
  const TriangleMesh reference = PclPoisson(s);
  ASSERT_GT(reference.triangles.size(), 1000u);
  const MeshIndex theirs(reference);
  const PointSetIndex samples(s.points);
  // Among the samples (within 0.5 mm of one), our vertices lie on PCL's surface (within 0.1 mm
  // for 95 %); and ours are no farther from the true sphere than PCL's own within the trim.
  std::vector<double> to_reference;
  double ours_error = 0, reference_error = 0;
  std::size_t reference_count = 0;
  for (const auto& v : ours.vertices) {
    // Beyond the last samples (the trimmed rim) each surface is its own extrapolation.
    if (samples.Nearest(v.cast<double>()).distance <= 0.5e-3) {
      to_reference.push_back(theirs.Nearest(v.cast<double>()).distance);
    }
    ours_error += std::abs((v.cast<double>() - V(0, 0, 0.11)).norm() - 0.03);
  }
  for (const auto& v : reference.vertices) {
    if (samples.Nearest(v.cast<double>()).distance > params.trim_distance_m) continue;
    reference_error += std::abs((v.cast<double>() - V(0, 0, 0.11)).norm() - 0.03);
    ++reference_count;
  }
  std::sort(to_reference.begin(), to_reference.end());
  EXPECT_LT(to_reference[to_reference.size() * 95 / 100], 0.1e-3);
  EXPECT_LE(ours_error / static_cast<double>(ours.vertices.size()),
            reference_error / static_cast<double>(reference_count));
}

}  // namespace
}  // namespace keepout
