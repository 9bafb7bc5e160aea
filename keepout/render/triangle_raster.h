#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace keepout {

/// A z-buffer: which triangle is nearest at each pixel centre. Callers project the vertices
/// themselves, so one rasterizer serves a pinhole camera (key = 1/z, which is linear in the image
/// for a planar triangle, so the depth at a pixel is exact) and an orthographic map (key = height).
/// The nearest surface has the largest key.
class TriangleRaster {
 public:
  static constexpr std::int32_t kEmpty = -1;

  TriangleRaster(int width, int height);

  /// Draws triangle `id` of `object` with corners at image positions a, b, c (pixel centres at
  /// integer coordinates) carrying keys ka, kb, kc. Pixels whose centre lies inside (edges
  /// included) and whose interpolated key beats the stored one take it.
  void Draw(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, double ka,
            double kb, double kc, std::int32_t id, std::uint8_t object);

  int width() const { return width_; }
  int height() const { return height_; }
  /// Per pixel, row-major: the winning key (−inf where empty), triangle id (kEmpty) and object
  /// (0 where empty).
  const std::vector<double>& key() const { return key_; }
  const std::vector<std::int32_t>& id() const { return id_; }
  const std::vector<std::uint8_t>& object() const { return object_; }

 private:
  int width_, height_;
  std::vector<double> key_;
  std::vector<std::int32_t> id_;
  std::vector<std::uint8_t> object_;
};

}  // namespace keepout
