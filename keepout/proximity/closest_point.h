#pragma once

#include <cstdint>
#include <limits>

#include <Eigen/Core>

namespace keepout {

/// The answer of a closest-point query.
struct ClosestPoint {
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  double distance = std::numeric_limits<double>::infinity();  ///< |query - point|, metres
  std::uint32_t index = kNone;                                ///< the sample or triangle it lies on
  /// False for an empty geometry or a non-finite query.
  bool found() const { return index != kNone; }
};

/// The point of triangle (a, b, c) closest to p (Ericson, Real-Time Collision Detection §5.1.5:
/// classify p by the triangle's Voronoi regions). Degenerate triangles (segments, points) are
/// handled as the segments they are.
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// The point of segment [a, b] closest to p.
Eigen::Vector3d ClosestPointOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                      const Eigen::Vector3d& b);

}  // namespace keepout
