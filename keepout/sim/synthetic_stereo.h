#pragma once

#include <cstdint>
#include <optional>
#include <utility>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "keepout/camera/stereo_rig.h"

namespace keepout {

/// Textured tissue for stereo: a height field z = Depth(x, y) in the left camera's frame
/// (undulations at endoscope scale) carrying a fine random texture, so that a stereo matcher has
/// something to match and the truth is known in closed form.
struct StereoScene {
  double base_depth_m = 0.08;
  double wave_amplitude_m = 0.006;
  double wave_length_m = 0.03;
  double texture_cell_m = 0.0003;  ///< the texture's finest detail
  std::uint32_t seed = 1;

  double Depth(double x, double y) const;
  /// Grey level in [0, 255] at surface point (x, y).
  double Texture(double x, double y) const;
  /// Where the ray o + t d (left camera frame, t > 0) meets the surface; nullopt if it misses.
  std::optional<Eigen::Vector3d> Intersect(const Eigen::Vector3d& origin,
                                           const Eigen::Vector3d& direction) const;
};

/// Renders the scene into the rig's left and right 8-bit grey images (ray cast through each
/// camera's distortion, 2x2 samples a pixel).
std::pair<cv::Mat, cv::Mat> RenderStereoPair(const StereoRig& rig, const StereoScene& scene = {});

}  // namespace keepout
