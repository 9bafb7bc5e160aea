#include "keepout/sim/synthetic_scene.h"

#include <cmath>
#include <numbers>
#include <random>

namespace keepout {

PointCloud RenderTissueSurface(const CameraModel& camera, const TissueSurface& surface) {
  std::mt19937 rng(surface.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double cu = camera.width * 0.5, cv = camera.height * 0.5;
  std::vector<Eigen::Vector3f> points;
  points.reserve(static_cast<std::size_t>(camera.width) * camera.height);
  for (int row = 0; row < camera.height; ++row) {
    for (int col = 0; col < camera.width; ++col) {
      const std::optional<Eigen::Vector3d> ray = camera.Unproject({col, row});
      if (!ray || unit(rng) < surface.hole_fraction) {
        points.emplace_back(Eigen::Vector3f::Constant(NAN));
        continue;
      }
      const double r2 = ((col - cu) * (col - cu) + (row - cv) * (row - cv)) /
                        (surface.dome_radius_px * surface.dome_radius_px);
      const double depth =
          surface.base_depth_m +
          surface.wave_amplitude_m * std::sin(col * 0.021) * std::cos(row * 0.017) -
          surface.dome_height_m * std::exp(-r2);
      points.emplace_back((*ray * depth).cast<float>());
    }
  }
  return PointCloud::Organized(static_cast<std::size_t>(camera.width),
                               static_cast<std::size_t>(camera.height), std::move(points));
}

PointCloud RandomViewCloud(const CameraModel& camera, std::size_t count, double z_min_m,
                           double z_max_m, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, camera.width - 0.5), v(-0.5, camera.height - 0.5),
      z(z_min_m, z_max_m);
  std::vector<Eigen::Vector3f> points;
  points.reserve(count);
  while (points.size() < count) {
    const std::optional<Eigen::Vector3d> ray = camera.Unproject({u(rng), v(rng)});
    if (ray) points.emplace_back((*ray * z(rng)).cast<float>());
  }
  return PointCloud::Unorganized(std::move(points));
}

std::vector<Eigen::Vector2d> HandDrawnLoop(int vertices, const Eigen::Vector2d& centre,
                                           double r_min, double r_max, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> phase(0, 2 * std::numbers::pi), weight(0.3, 1.0);
  constexpr int kHarmonics = 5;
  double phases[kHarmonics], weights[kHarmonics], total = 0;
  for (int k = 0; k < kHarmonics; ++k) {
    phases[k] = phase(rng);
    weights[k] = weight(rng) / (k + 1);
    total += weights[k];
  }
  std::vector<Eigen::Vector2d> out;
  out.reserve(static_cast<std::size_t>(vertices));
  for (int i = 0; i < vertices; ++i) {
    const double a = 2 * std::numbers::pi * i / vertices;
    double wobble = 0;  // in [-1, 1]
    for (int k = 0; k < kHarmonics; ++k) wobble += weights[k] * std::sin((k + 2) * a + phases[k]);
    const double r = r_min + (r_max - r_min) * 0.5 * (1 + wobble / total);
    out.push_back(centre + r * Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
  return out;
}

}  // namespace keepout
