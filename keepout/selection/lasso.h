#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace keepout {

/// A closed polygon in image pixels (u right, v down, centre of the top-left pixel at (0, 0)),
/// as the surgeon drew it. The last vertex connects back to the first. Self-intersecting lassos
/// are valid: inside is decided by the even-odd rule.
class Lasso {
 public:
  /// Smallest area (px²) a lasso may span; less than this is a slip of the hand, not an area.
  static constexpr double kDefaultMinAreaPx2 = 1.0;
  /// Vertices farther than this from the origin are rejected: far beyond any image, and near
  /// enough to the limits of double that the even-odd arithmetic could overflow.
  static constexpr double kMaxCoordinatePx = 1e15;

  /// Cleans the vertices (drops repeated consecutive vertices and a closing vertex equal to the
  /// first) and validates them.
  /// @throws InputError naming the problem: a non-finite vertex, a vertex beyond
  ///         kMaxCoordinatePx, fewer than 3 distinct vertices, or (almost) no area.
  static Lasso FromVertices(const std::vector<Eigen::Vector2d>& vertices,
                            double min_area_px2 = kDefaultMinAreaPx2);

  /// The problem FromVertices would report, or nullopt if the vertices make a valid lasso.
  static std::optional<std::string> Problem(const std::vector<Eigen::Vector2d>& vertices,
                                            double min_area_px2 = kDefaultMinAreaPx2);

  const std::vector<Eigen::Vector2d>& vertices() const { return vertices_; }
  std::size_t size() const { return vertices_.size(); }
  Eigen::Vector2d min_corner() const { return min_; }
  Eigen::Vector2d max_corner() const { return max_; }

  /// An upper bound on the even-odd area: the sum of the absolute areas of the triangle fan from
  /// vertex 0. It is zero exactly when all vertices are collinear.
  static double FanArea(const std::vector<Eigen::Vector2d>& vertices);

 private:
  explicit Lasso(std::vector<Eigen::Vector2d> vertices);
  std::vector<Eigen::Vector2d> vertices_;
  Eigen::Vector2d min_, max_;
};

/// Removes repeated consecutive vertices and a closing vertex equal to the first.
std::vector<Eigen::Vector2d> DeduplicateLassoVertices(const std::vector<Eigen::Vector2d>& vertices);

}  // namespace keepout
