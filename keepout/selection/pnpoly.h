#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "keepout/camera/camera_model.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/selection/lasso.h"

namespace keepout {

/// PNPOLY (W. R. Franklin), the point-in-polygon test of the thesis (appendix A.4), in double:
/// a horizontal ray to +u, toggling at each edge it crosses (even-odd rule). Edge k joins vertex
/// k and vertex k-1, exactly as the thesis's loop `for (i = 0, j = n-1; i < n; j = i++)`.
inline bool PnpolyContains(const Eigen::Vector2d* vertices, std::size_t count, double test_u,
                           double test_v) {
  bool inside = false;
  for (std::size_t i = 0, j = count - 1; i < count; j = i++) {
    const double ui = vertices[i].x(), vi = vertices[i].y();
    const double uj = vertices[j].x(), vj = vertices[j].y();
    if (((vi > test_v) != (vj > test_v)) && (test_u < (uj - ui) * (test_v - vi) / (vj - vi) + ui)) {
      inside = !inside;
    }
  }
  return inside;
}

/// The thesis's selection, kept as the reference: every valid point (finite, z > 0) is projected
/// and tested with PNPOLY against every edge. With `organised_pixels`, point (row, col) of an
/// organised cloud is taken to be at pixel (col, row) instead of being projected.
/// Returns the selected indices in ascending order.
std::vector<std::uint32_t> SelectPointsPnpoly(const PointCloud& cloud, const CameraModel& camera,
                                              const Lasso& lasso, bool organised_pixels);

}  // namespace keepout
