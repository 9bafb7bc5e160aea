#include "keepout/cloud/point_cloud.h"

#include <string>

#include "keepout/common/error.h"

namespace keepout {

PointCloud PointCloud::Unorganized(std::vector<Eigen::Vector3f> points) {
  PointCloud cloud;
  cloud.width = points.size();
  cloud.height = 1;
  cloud.points = std::move(points);
  return cloud;
}

PointCloud PointCloud::Organized(std::size_t width, std::size_t height,
                                 std::vector<Eigen::Vector3f> points) {
  PointCloud cloud;
  cloud.width = width;
  cloud.height = height;
  cloud.points = std::move(points);
  cloud.Validate();
  return cloud;
}

void PointCloud::Validate() const {
  if (width * height != points.size()) {
    throw InputError("point cloud: width x height = " + std::to_string(width) + " x " +
                     std::to_string(height) + " does not match its " +
                     std::to_string(points.size()) + " points");
  }
  if (!normals.empty() && normals.size() != points.size()) {
    throw InputError("point cloud: " + std::to_string(normals.size()) + " normals for " +
                     std::to_string(points.size()) + " points");
  }
  if (!colors.empty() && colors.size() != points.size()) {
    throw InputError("point cloud: " + std::to_string(colors.size()) + " colours for " +
                     std::to_string(points.size()) + " points");
  }
}

PointCloud ExtractPoints(const PointCloud& cloud, const std::vector<std::uint32_t>& indices) {
  PointCloud out;
  out.points.reserve(indices.size());
  for (std::uint32_t i : indices) out.points.push_back(cloud.points.at(i));
  if (cloud.has_normals()) {
    out.normals.reserve(indices.size());
    for (std::uint32_t i : indices) out.normals.push_back(cloud.normals[i]);
  }
  if (cloud.has_colors()) {
    out.colors.reserve(indices.size());
    for (std::uint32_t i : indices) out.colors.push_back(cloud.colors[i]);
  }
  out.width = out.points.size();
  out.height = 1;
  return out;
}

}  // namespace keepout
