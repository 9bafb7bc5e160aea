#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "keepout/sim/nephrectomy_scene.h"

namespace keepout {

enum class SceneObject : std::uint8_t { kNone = 0, kKidney = 1, kTumour = 2, kArtery = 3 };

/// The task site seen straight down its normal (an orthographic map in the plane of
/// NephrectomyScene::ToPlane): which object is on top in each cell, the tumour's footprint and
/// area (A_t of thesis eq. 4.1), and, around it, the passages left to the arteries.
struct SiteMap {
  static constexpr int kBins = 360;  ///< one-degree directions around the tumour's centre

  double cell_m = 0;
  int size = 0;                      ///< cells a side; the map is centred on the site
  std::vector<std::uint8_t> object;  ///< SceneObject of the top-most surface, row-major
  double tumour_area_m2 = 0;
  Eigen::Vector2d tumour_centre{0, 0};  ///< footprint centroid, plane coordinates
  /// From the centre along direction k degrees (u towards v): how far the footprint reaches, and
  /// the width of free kidney from its edge to the first artery (+inf: none within 15 mm).
  std::array<double, kBins> tumour_radius{};
  std::array<double, kBins> passage{};

  SceneObject At(const Eigen::Vector2d& uv) const;
  static Eigen::Vector2d Direction(double bin) {
    const double a = bin * 3.14159265358979323846 / 180.0;
    return {std::cos(a), std::sin(a)};
  }
};

class TriangleRaster;
/// Draws a mesh's triangles seen straight down the scene's normal into `raster`, which covers the
/// square of half side `half_extent_m` around the site in cells of `cell_m`; the key is the
/// height along the normal, so the top-most surface wins.
void DrawOntoPlane(const NephrectomyScene& scene, const TriangleMesh& mesh, SceneObject object,
                   double cell_m, double half_extent_m, TriangleRaster* raster);

/// The height of a mesh's top surface over the task plane (along its normal), seen from above:
/// exact at cell centres (the raster interpolates each triangle's plane), bilinear between them.
class HeightMap {
 public:
  /// @throws InputError for a bad cell size or extent.
  HeightMap(const NephrectomyScene& scene, const TriangleMesh& mesh, double cell_m = 1e-4,
            double half_extent_m = 0.05);
  /// The height at plane point uv, or nullopt where the mesh is not under it.
  std::optional<double> At(const Eigen::Vector2d& uv) const;

 private:
  double cell_m_, half_;
  int size_;
  std::vector<double> height_;  // -inf where empty
};

/// Rasterizes every triangle of the scene onto the plane, keeping the highest along the normal.
/// @throws InputError if the tumour covers no cell, or its centre does not lie on it.
SiteMap MapSite(const NephrectomyScene& scene, double cell_m = 5e-5, double half_extent_m = 0.03);

}  // namespace keepout
