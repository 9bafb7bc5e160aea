#include "keepout/selection/pnpoly.h"

namespace keepout {

std::vector<std::uint32_t> SelectPointsPnpoly(const PointCloud& cloud, const CameraModel& camera,
                                              const Lasso& lasso, bool organised_pixels) {
  std::vector<std::uint32_t> selected;
  const Eigen::Vector2d* vertices = lasso.vertices().data();
  const std::size_t count = lasso.size();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!IsValidCameraPoint(p)) continue;
    Eigen::Vector2d pixel;
    if (organised_pixels) {
      const std::size_t row = i / cloud.width, col = i % cloud.width;
      pixel = {static_cast<double>(col), static_cast<double>(row)};
    } else {
      pixel = camera.Project(p.cast<double>());
    }
    if (PnpolyContains(vertices, count, pixel.x(), pixel.y())) {
      selected.push_back(static_cast<std::uint32_t>(i));
    }
  }
  return selected;
}

}  // namespace keepout
