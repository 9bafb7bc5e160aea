#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace keepout {

/// A point cloud in metres, organised (an H x W image of points, NaN where the pixel has no depth)
/// or unorganised (height 1). Organisation follows PCL's convention: organised iff height > 1.
/// Point (row, col) of an organised cloud is at index row * width + col.
struct PointCloud {
  std::size_t width = 0;
  std::size_t height = 0;
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;             ///< empty, or one per point
  std::vector<std::array<std::uint8_t, 3>> colors;  ///< empty, or one RGB per point

  static PointCloud Unorganized(std::vector<Eigen::Vector3f> points);
  /// @throws InputError if points.size() != width * height.
  static PointCloud Organized(std::size_t width, std::size_t height,
                              std::vector<Eigen::Vector3f> points);

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool organized() const { return height > 1; }
  bool has_normals() const { return !normals.empty(); }
  bool has_colors() const { return !colors.empty(); }

  /// Checks that width x height, normals and colours agree with the number of points.
  /// @throws InputError naming the mismatch.
  void Validate() const;
};

/// True if the point is finite and in front of the camera (z > 0): the points selection considers.
inline bool IsValidCameraPoint(const Eigen::Vector3f& p) {
  // x - x is 0 for finite x and NaN for inf or NaN; z > 0 is false for NaN. Bitwise & keeps the
  // test branch-free in the selection's hot loops.
  return (p.z() > 0.0f) & ((p.x() - p.x()) == 0.0f) & ((p.y() - p.y()) == 0.0f) &
         ((p.z() - p.z()) == 0.0f);
}

/// The points at `indices`, with their normals and colours, as an unorganised cloud.
PointCloud ExtractPoints(const PointCloud& cloud, const std::vector<std::uint32_t>& indices);

}  // namespace keepout
