#pragma once

// Seeded random lassos for property tests: the shapes a surgeon's hand makes, and worse.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Core>

namespace keepout::testing {

/// A concave star: n vertices at sorted angles, radii in [r_min, r_max].
inline std::vector<Eigen::Vector2d> StarLasso(std::mt19937& rng, int n,
                                              const Eigen::Vector2d& centre, double r_min,
                                              double r_max) {
  std::uniform_real_distribution<double> angle(0, 2 * std::numbers::pi), radius(r_min, r_max);
  std::vector<double> angles(static_cast<std::size_t>(n));
  for (double& a : angles) a = angle(rng);
  std::sort(angles.begin(), angles.end());
  std::vector<Eigen::Vector2d> out;
  for (double a : angles) {
    const double r = radius(rng);
    out.push_back(centre + r * Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
  return out;
}

/// Spikes: alternating tiny and large radii, so that thin slivers reach far out.
inline std::vector<Eigen::Vector2d> SpikyLasso(std::mt19937& rng, int n,
                                               const Eigen::Vector2d& centre, double r_max) {
  std::uniform_real_distribution<double> jitter(0.9, 1.0), tiny(0.02, 0.1);
  std::vector<Eigen::Vector2d> out;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * i / n;
    const double r = r_max * (i % 2 == 0 ? jitter(rng) : tiny(rng));
    out.push_back(centre + r * Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
  return out;
}

/// Random vertices in a box in random order: a self-intersecting scribble.
inline std::vector<Eigen::Vector2d> ScribbleLasso(std::mt19937& rng, int n,
                                                  const Eigen::Vector2d& lo,
                                                  const Eigen::Vector2d& hi) {
  std::uniform_real_distribution<double> u(lo.x(), hi.x()), v(lo.y(), hi.y());
  std::vector<Eigen::Vector2d> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) out.emplace_back(u(rng), v(rng));
  return out;
}

/// Vertices on integer pixel centres: edges run exactly through pixel centres and along rows,
/// PNPOLY's hardest cases for a rasteriser.
inline std::vector<Eigen::Vector2d> IntegerLasso(std::mt19937& rng, int n, int w, int h) {
  std::uniform_int_distribution<int> u(0, w - 1), v(0, h - 1);
  std::vector<Eigen::Vector2d> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) out.emplace_back(u(rng), v(rng));
  return out;
}

}  // namespace keepout::testing
