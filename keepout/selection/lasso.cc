#include "keepout/selection/lasso.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "keepout/common/error.h"

namespace keepout {

std::vector<Eigen::Vector2d> DeduplicateLassoVertices(
    const std::vector<Eigen::Vector2d>& vertices) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(vertices.size());
  for (const Eigen::Vector2d& v : vertices) {
    if (out.empty() || v != out.back()) out.push_back(v);
  }
  while (out.size() > 1 && out.back() == out.front()) out.pop_back();
  return out;
}

double Lasso::FanArea(const std::vector<Eigen::Vector2d>& vertices) {
  double area = 0.0;
  for (std::size_t i = 1; i + 1 < vertices.size(); ++i) {
    const Eigen::Vector2d a = vertices[i] - vertices[0];
    const Eigen::Vector2d b = vertices[i + 1] - vertices[0];
    area += 0.5 * std::abs(a.x() * b.y() - a.y() * b.x());
  }
  return area;
}

std::optional<std::string> Lasso::Problem(const std::vector<Eigen::Vector2d>& vertices,
                                          double min_area_px2) {
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    if (!vertices[i].allFinite()) {
      std::ostringstream s;
      s << "lasso vertex " << i << " is not finite (" << vertices[i].x() << ", " << vertices[i].y()
        << ")";
      return s.str();
    }
    if (vertices[i].cwiseAbs().maxCoeff() > kMaxCoordinatePx) {
      std::ostringstream s;
      s << "lasso vertex " << i << " (" << vertices[i].x() << ", " << vertices[i].y()
        << ") is beyond " << kMaxCoordinatePx << " px: not a pixel of any image";
      return s.str();
    }
  }
  std::vector<Eigen::Vector2d> unique = vertices;
  auto less = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  };
  std::sort(unique.begin(), unique.end(), less);
  const auto distinct = std::unique(unique.begin(), unique.end()) - unique.begin();
  if (distinct < 3) {
    return "lasso has " + std::to_string(distinct) +
           " distinct vertices; a safety area needs at least 3";
  }
  const double area = FanArea(DeduplicateLassoVertices(vertices));
  if (!(area >= min_area_px2)) {
    std::ostringstream s;
    s << "lasso encloses almost no area (" << area << " px² < " << min_area_px2
      << " px²): its vertices are (nearly) collinear";
    return s.str();
  }
  return std::nullopt;
}

Lasso Lasso::FromVertices(const std::vector<Eigen::Vector2d>& vertices, double min_area_px2) {
  if (auto problem = Problem(vertices, min_area_px2)) throw InputError(*problem);
  return Lasso(DeduplicateLassoVertices(vertices));
}

Lasso::Lasso(std::vector<Eigen::Vector2d> vertices) : vertices_(std::move(vertices)) {
  min_ = max_ = vertices_.front();
  for (const Eigen::Vector2d& v : vertices_) {
    min_ = min_.cwiseMin(v);
    max_ = max_.cwiseMax(v);
  }
}

}  // namespace keepout
