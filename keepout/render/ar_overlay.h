#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "keepout/camera/camera_model.h"

namespace keepout {

/// What the surgeon's augmented view shows (thesis §4.1, Figs 4.4-4.6), in the left camera's
/// frame C.
struct ArOverlay {
  /// The safety area's surface points: each is tinted from green (the tool `full_scale_m` or
  /// farther away) to red (touching), by its distance to the tool. Empty: no area, no aids.
  std::vector<Eigen::Vector3d> region_C;
  /// Each area's drawn outline on the tissue (closed), yellow.
  std::vector<std::vector<Eigen::Vector3d>> outlines_C;
  std::vector<Eigen::Vector3d> stroke_C;  ///< a lasso being drawn (open), yellow
  bool has_pointer = false;               ///< the surgeon's pointer, a yellow cross (pointer mode)
  Eigen::Vector3d pointer_C{0, 0, 0};
  std::vector<Eigen::Vector3d> cut_C;   ///< the cut so far, blue
  std::vector<std::size_t> cut_breaks;  ///< indices into cut_C where a new stroke starts
  bool has_tool = false;
  Eigen::Vector3d tool_C{0, 0, 0};
  /// The other master-tool pairs' tool tips (both arms): drawn like the tool, and the area is
  /// tinted by its nearest tool.
  std::vector<Eigen::Vector3d> more_tools_C;
  Eigen::Vector3d shaft_direction_C{0.45, -0.45, -0.77};  ///< from the tip up the instrument
  bool tool_in_contact = false;  ///< the tool is drawn green while it touches the tissue
  /// The tool's distance to the safety volume for the proximity bar (+inf: far or none).
  double proximity_m = 0;
  double full_scale_m = 0.01;
  /// A warning for the surgeon (a followed area lost: "safety area 1 lost: its last volume holds
  /// for at most 0.5 s"), drawn in orange on a dark band along the bottom. Empty: none.
  std::string warning;
};

/// Green (t = 1) through yellow to red (t = 0), BGR.
cv::Vec3b ProximityColour(double t);

/// Draws the overlay onto a copy of one eye's image. The eye's camera sits at
/// p_eye = R p_C + T (identity for the left eye). The proximity bar runs along the top when
/// there is a safety area: its length and colour grow as the tool approaches, and its label gives
/// the distance ("touching the safety area" inside it, "far" with none).
/// @throws InputError for an image that is not 8-bit BGR of the camera's size.
cv::Mat RenderArOverlay(const cv::Mat& eye_bgr, const CameraModel& eye, const ArOverlay& overlay,
                        const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity(),
                        const Eigen::Vector3d& T = Eigen::Vector3d::Zero());

}  // namespace keepout
