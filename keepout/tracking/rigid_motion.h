#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "keepout/cloud/point_cloud.h"

namespace keepout {

struct RigidFitConfig {
  /// A correspondence is an inlier of a motion within this distance (metres) of it.
  double inlier_m = 0.0005;
  int min_inliers = 12;  ///< fewer: no motion is reported
  int ransac_iterations = 64;
  unsigned seed = 1;  ///< the sampling is repeatable
};

/// The rigid motion of tracked tissue between two organised clouds: X with q ≈ X p.
struct RigidFit {
  bool ok = false;
  std::string reason;  ///< why there is none (empty when ok)
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  int correspondences = 0;  ///< both pixels had depth
  int inliers = 0;
  double rms_m = 0;  ///< of the inliers about X
};

/// The 3D point an organised cloud has at a subpixel image position: bilinear between the four
/// pixel centres around it when all four have depth, else the nearest pixel's point. False
/// outside the image or where there is no valid point.
bool CloudPointAt(const PointCloud& cloud, const cv::Point2f& px, Eigen::Vector3d* p);

/// Fits the rigid motion that takes `from`'s points at `px_from` to `to`'s points at `px_to`
/// (pixel i in one frame matches pixel i in the other: an AreaTracker's first_points and
/// last_points). Each pair is lifted onto its cloud (CloudPointAt); RANSAC on three pairs at a
/// time (Umeyama's closed form, without scale) finds the motion most agree with, and it is then
/// refitted to all its inliers. Features on a tool that crosses the area, or that slid over a
/// depth edge, are outliers.
///
/// Never throws for bad data: unorganised clouds, mismatched lists, or too few inliers give
/// ok = false with the reason.
RigidFit FitRigidMotion(const PointCloud& from, const PointCloud& to,
                        const std::vector<cv::Point2f>& px_from,
                        const std::vector<cv::Point2f>& px_to, const RigidFitConfig& config = {});

}  // namespace keepout
