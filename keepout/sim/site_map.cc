#include "keepout/sim/site_map.h"

#include <cmath>
#include <limits>

#include "keepout/common/error.h"
#include "keepout/render/triangle_raster.h"

namespace keepout {
void DrawOntoPlane(const NephrectomyScene& scene, const TriangleMesh& mesh, SceneObject object,
                   double cell_m, double half_extent_m, TriangleRaster* raster) {
  std::vector<Eigen::Vector2d> pixel(mesh.vertices.size());
  std::vector<double> height(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d p = mesh.vertices[i].cast<double>();
    const Eigen::Vector2d uv = scene.ToPlane(p);
    pixel[i] = {(uv.x() + half_extent_m) / cell_m - 0.5, (uv.y() + half_extent_m) / cell_m - 0.5};
    height[i] = scene.normal_C.dot(p - scene.site_C);
  }
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    raster->Draw(pixel[tri[0]], pixel[tri[1]], pixel[tri[2]], height[tri[0]], height[tri[1]],
                 height[tri[2]], static_cast<std::int32_t>(t), static_cast<std::uint8_t>(object));
  }
}

HeightMap::HeightMap(const NephrectomyScene& scene, const TriangleMesh& mesh, double cell_m,
                     double half_extent_m)
    : cell_m_(cell_m) {
  if (!(cell_m > 0) || !(half_extent_m > 10 * cell_m)) {
    throw InputError("a height map needs cell_m > 0 and half_extent_m > 10 cells");
  }
  size_ = static_cast<int>(std::ceil(2 * half_extent_m / cell_m));
  half_ = 0.5 * size_ * cell_m;
  TriangleRaster raster(size_, size_);
  DrawOntoPlane(scene, mesh, SceneObject::kKidney, cell_m, half_, &raster);
  height_ = raster.key();
}

std::optional<double> HeightMap::At(const Eigen::Vector2d& uv) const {
  // Cell centres sit at integer positions of (uv + half) / cell - 0.5.
  const double x = (uv.x() + half_) / cell_m_ - 0.5, y = (uv.y() + half_) / cell_m_ - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  if (!(fx >= 0 && fy >= 0 && fx + 1 < size_ && fy + 1 < size_)) return std::nullopt;
  const auto ix = static_cast<std::size_t>(fx), iy = static_cast<std::size_t>(fy);
  const auto n = static_cast<std::size_t>(size_);
  const double h00 = height_[iy * n + ix], h10 = height_[iy * n + ix + 1],
               h01 = height_[(iy + 1) * n + ix], h11 = height_[(iy + 1) * n + ix + 1];
  const double wx = x - fx, wy = y - fy;
  if (std::isfinite(h00) && std::isfinite(h10) && std::isfinite(h01) && std::isfinite(h11)) {
    return (1 - wy) * ((1 - wx) * h00 + wx * h10) + wy * ((1 - wx) * h01 + wx * h11);
  }
  // At the organ's outline: the nearest cell, if it has the surface.
  const double nearest = height_[(wy < 0.5 ? iy : iy + 1) * n + (wx < 0.5 ? ix : ix + 1)];
  if (std::isfinite(nearest)) return nearest;
  return std::nullopt;
}

SceneObject SiteMap::At(const Eigen::Vector2d& uv) const {
  const double half = 0.5 * size * cell_m;
  const double x = std::floor((uv.x() + half) / cell_m), y = std::floor((uv.y() + half) / cell_m);
  if (!(x >= 0 && y >= 0 && x < size && y < size)) return SceneObject::kNone;
  return static_cast<SceneObject>(
      object[static_cast<std::size_t>(y) * static_cast<std::size_t>(size) +
             static_cast<std::size_t>(x)]);
}

SiteMap MapSite(const NephrectomyScene& scene, double cell_m, double half_extent_m) {
  if (!(cell_m > 0) || !(half_extent_m > 10 * cell_m)) {
    throw InputError("a site map needs cell_m > 0 and half_extent_m > 10 cells");
  }
  SiteMap map;
  map.cell_m = cell_m;
  map.size = static_cast<int>(std::ceil(2 * half_extent_m / cell_m));
  const double half = 0.5 * map.size * cell_m;
  TriangleRaster raster(map.size, map.size);
  DrawOntoPlane(scene, scene.kidney, SceneObject::kKidney, cell_m, half, &raster);
  DrawOntoPlane(scene, scene.tumour, SceneObject::kTumour, cell_m, half, &raster);
  for (const TriangleMesh& artery : scene.arteries) {
    DrawOntoPlane(scene, artery, SceneObject::kArtery, cell_m, half, &raster);
  }
  map.object = raster.object();
  Eigen::Vector2d sum(0, 0);
  std::size_t count = 0;
  for (int y = 0; y < map.size; ++y) {
    for (int x = 0; x < map.size; ++x) {
      if (map.object[static_cast<std::size_t>(y) * static_cast<std::size_t>(map.size) +
                     static_cast<std::size_t>(x)] !=
          static_cast<std::uint8_t>(SceneObject::kTumour)) {
        continue;
      }
      sum += Eigen::Vector2d((x + 0.5) * cell_m - half, (y + 0.5) * cell_m - half);
      ++count;
    }
  }
  if (count == 0) throw InputError("the tumour is not visible from above its site");
  map.tumour_area_m2 = static_cast<double>(count) * cell_m * cell_m;
  map.tumour_centre = sum / static_cast<double>(count);
  if (map.At(map.tumour_centre) != SceneObject::kTumour) {
    throw InputError("the tumour's footprint does not contain its centroid (not star-shaped)");
  }
  const double step = 0.25 * cell_m;
  for (int k = 0; k < SiteMap::kBins; ++k) {
    const Eigen::Vector2d dir = SiteMap::Direction(k);
    double r = 0;
    while (map.At(map.tumour_centre + (r + step) * dir) == SceneObject::kTumour) r += step;
    map.tumour_radius[static_cast<std::size_t>(k)] = r;
    double gap = std::numeric_limits<double>::infinity();
    for (double s = r + step; s < r + 0.015; s += step) {
      if (map.At(map.tumour_centre + s * dir) == SceneObject::kArtery) {
        gap = s - r;
        break;
      }
    }
    map.passage[static_cast<std::size_t>(k)] = gap;
  }
  return map;
}

}  // namespace keepout
