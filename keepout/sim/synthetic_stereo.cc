#include "keepout/sim/synthetic_stereo.h"

#include <cmath>
#include <numbers>

namespace keepout {
namespace {

// A deterministic hash of an integer lattice point to [0, 1).
double Hash(std::int64_t i, std::int64_t j, std::uint32_t seed) {
  std::uint64_t h = static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ull ^
                    static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4Full ^
                    seed * 0x165667B19E3779F9ull;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

// Bilinear value noise on a lattice of `cell`.
double ValueNoise(double x, double y, double cell, std::uint32_t seed) {
  const double u = x / cell, v = y / cell;
  const double fu = std::floor(u), fv = std::floor(v);
  const auto i = static_cast<std::int64_t>(fu), j = static_cast<std::int64_t>(fv);
  const double a = u - fu, b = v - fv;
  return (1 - a) * (1 - b) * Hash(i, j, seed) + a * (1 - b) * Hash(i + 1, j, seed) +
         (1 - a) * b * Hash(i, j + 1, seed) + a * b * Hash(i + 1, j + 1, seed);
}

}  // namespace

double StereoScene::Depth(double x, double y) const {
  const double k = 2 * std::numbers::pi / wave_length_m;
  return base_depth_m + wave_amplitude_m * std::sin(k * x) * std::cos(0.8 * k * y);
}

double StereoScene::Texture(double x, double y) const {
  const double fine = ValueNoise(x, y, texture_cell_m, seed);
  const double coarse = ValueNoise(x, y, 4 * texture_cell_m, seed + 1);
  return 255.0 * (0.6 * fine + 0.4 * coarse);
}

std::optional<Eigen::Vector3d> StereoScene::Intersect(const Eigen::Vector3d& origin,
                                                      const Eigen::Vector3d& direction) const {
  if (!(direction.z() > 0)) return std::nullopt;
  double t = (base_depth_m - origin.z()) / direction.z();
  for (int iteration = 0; iteration < 30; ++iteration) {
    const Eigen::Vector3d p = origin + t * direction;
    const double g = p.z() - Depth(p.x(), p.y());
    const double h = 1e-7;
    const Eigen::Vector3d q = origin + (t + h) * direction;
    const double slope = ((q.z() - Depth(q.x(), q.y())) - g) / h;
    if (!(std::abs(slope) > 1e-9)) return std::nullopt;
    const double step = g / slope;
    t -= step;
    if (std::abs(step) < 1e-12) return origin + t * direction;
  }
  return std::nullopt;
}

std::pair<cv::Mat, cv::Mat> RenderStereoPair(const StereoRig& rig, const StereoScene& scene) {
  const Eigen::Matrix3d rt = rig.R.transpose();
  const Eigen::Vector3d right_centre = -rt * rig.T;  // in the left camera's frame
  auto render = [&](const CameraModel& camera, const Eigen::Matrix3d& to_left,
                    const Eigen::Vector3d& centre) {
    cv::Mat image(camera.height, camera.width, CV_8UC1);
    for (int row = 0; row < camera.height; ++row) {
      for (int col = 0; col < camera.width; ++col) {
        double sum = 0;
        int hits = 0;
        for (int s = 0; s < 4; ++s) {
          const int sx = s % 2, sy = s / 2;  // the 2 x 2 samples
          const Eigen::Vector2d pixel(col - 0.25 + 0.5 * sx, row - 0.25 + 0.5 * sy);
          const std::optional<Eigen::Vector3d> ray = camera.Unproject(pixel);
          if (!ray) continue;
          const std::optional<Eigen::Vector3d> p = scene.Intersect(centre, to_left * *ray);
          if (!p) continue;
          sum += scene.Texture(p->x(), p->y());
          ++hits;
        }
        image.at<std::uint8_t>(row, col) =
            static_cast<std::uint8_t>(hits ? std::lround(sum / hits) : 0);
      }
    }
    return image;
  };
  return {render(rig.left, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()),
          render(rig.right, rt, right_centre)};
}

}  // namespace keepout
