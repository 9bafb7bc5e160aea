#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "keepout/camera/camera_model.h"
#include "keepout/cloud/point_cloud.h"

namespace keepout {

/// An analytic tissue surface seen by a camera: depth z(u, v) = base + undulations + a dome,
/// at endoscope scale (metres). Stands in for a stereo cloud until the stereo stage provides one.
struct TissueSurface {
  double base_depth_m = 0.09;  ///< camera to tissue along the optical axis
  double wave_amplitude_m = 0.004;
  double dome_height_m = 0.012;  ///< a bulge (a kidney pole, a tumour) towards the camera
  double dome_radius_px = 120.0;
  double hole_fraction = 0.03;  ///< pixels without depth (specular highlights): NaN
  std::uint32_t seed = 1;
};

/// Renders the surface into an organised cloud of the camera's size, in the camera frame C:
/// point (row, col) lies on the ray of pixel (col, row).
PointCloud RenderTissueSurface(const CameraModel& camera, const TissueSurface& surface = {});

/// `count` random points in the camera's view between z_min and z_max (an unorganised cloud).
PointCloud RandomViewCloud(const CameraModel& camera, std::size_t count, double z_min_m,
                           double z_max_m, std::uint32_t seed);

/// A hand-drawn-looking closed curve: `vertices` points around `centre`, radius varying smoothly
/// (a few harmonics) between about r_min and r_max, so it is concave but not self-intersecting.
std::vector<Eigen::Vector2d> HandDrawnLoop(int vertices, const Eigen::Vector2d& centre,
                                           double r_min, double r_max, std::uint32_t seed);

}  // namespace keepout
