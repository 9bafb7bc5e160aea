#pragma once

// What the surface benchmark and the PCL reference test share: the spherical cap they
// reconstruct, and PCL's Poisson (the thesis's choice) run on the same oriented points.

#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/surface/poisson.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include <Eigen/Core>

#include "keepout/cloud/triangle_mesh.h"

namespace keepout::bench {

struct Samples {
  std::vector<Eigen::Vector3f> points, normals;
};

/// n samples of a cap seen by the camera (radius 30 mm, centre 110 mm away, half-angle 0.6 rad),
/// spread by a Fibonacci spiral, with exact normals towards the camera.
inline Samples Cap(std::size_t n) {
  const Eigen::Vector3d centre(0, 0, 0.11);
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0)), z_min = std::cos(0.6);
  Samples s;
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1 - (1 - z_min) * (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    const double r = std::sqrt(1 - z * z), phi = golden * static_cast<double>(i);
    const Eigen::Vector3d dir(r * std::cos(phi), r * std::sin(phi), -z);
    s.points.push_back((centre + 0.03 * dir).cast<float>());
    s.normals.push_back(dir.cast<float>());
  }
  return s;
}

/// pcl::Poisson at `depth` (PCL's default is 8), its other settings at their defaults.
inline TriangleMesh PclPoisson(const Samples& s, int depth = 8) {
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
  pcl::Poisson<pcl::PointNormal> poisson;
  poisson.setDepth(depth);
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

}  // namespace keepout::bench
