#include "keepout/render/triangle_raster.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "keepout/common/error.h"

namespace keepout {

TriangleRaster::TriangleRaster(int width, int height) : width_(width), height_(height) {
  if (width <= 0 || height <= 0) {
    throw InputError("raster size " + std::to_string(width) + "x" + std::to_string(height) +
                     " must be positive");
  }
  const auto n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  key_.assign(n, -std::numeric_limits<double>::infinity());
  id_.assign(n, kEmpty);
  object_.assign(n, 0);
}

void TriangleRaster::Draw(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                          const Eigen::Vector2d& c, double ka, double kb, double kc,
                          std::int32_t id, std::uint8_t object) {
  if (!(a.allFinite() && b.allFinite() && c.allFinite())) return;
  const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  if (area == 0 || !std::isfinite(area)) return;
  const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
  const int x1 =
      std::min(width_ - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
  const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
  const int y1 =
      std::min(height_ - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
  const double inv_area = 1.0 / area;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2d p(x, y);
      // Barycentric weights from the signed areas of the sub-triangles.
      const double wa = ((b - p).x() * (c - p).y() - (b - p).y() * (c - p).x()) * inv_area;
      const double wb = ((c - p).x() * (a - p).y() - (c - p).y() * (a - p).x()) * inv_area;
      const double wc = 1.0 - wa - wb;
      constexpr double kEdge = -1e-12;
      if (wa < kEdge || wb < kEdge || wc < kEdge) continue;
      const double key = wa * ka + wb * kb + wc * kc;
      const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
                            static_cast<std::size_t>(x);
      if (key > key_[i]) {
        key_[i] = key;
        id_[i] = id;
        object_[i] = object;
      }
    }
  }
}

}  // namespace keepout
