#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "keepout/selection/lasso.h"

namespace keepout {

/// How an AreaTracker follows the drawn area's texture.
struct TrackerConfig {
  int max_features = 300;          ///< corners (Shi-Tomasi) picked inside the area
  double feature_quality = 0.005;  ///< of the strongest corner's response
  double min_feature_distance_px = 4;
  int window_px = 21;      ///< Lucas-Kanade window (odd)
  int pyramid_levels = 3;  ///< Lucas-Kanade pyramid: follows up to ~2^levels · window/2 px a frame
  /// A feature is kept only if tracking it back lands within this of where it started
  /// (forward-backward check: drops features the tool covers or that slid off an edge).
  double forward_backward_px = 0.5;
  /// An inlier of the area's overall motion is within this of it. The overall motion is only
  /// the first order of the tissue's (a curved organ seen in perspective, a bulge), so this is
  /// loose enough for tissue and tight enough to reject a tool's own motion.
  double ransac_threshold_px = 4.0;
  int min_inliers = 20;              ///< fewer: the area is lost in this frame
  double min_inlier_fraction = 0.5;  ///< of the features followed into the frame
  /// How the lasso's vertices move:
  /// - kLocalAffine: each vertex by an affine fit to the inlier features near it, weighted by
  ///   exp(−r² / 2 σ²) with σ = local_radius_px (moving least squares), so a curved organ in
  ///   perspective and a bulge are followed where the area's overall motion is not affine;
  ///   where too few features are near a vertex, by the overall motion;
  /// - kAffine: all by the overall affine motion (6 parameters);
  /// - kSimilarity: all by an overall rotation, uniform scale and translation.
  enum class Model { kLocalAffine, kAffine, kSimilarity } model = Model::kLocalAffine;
  double local_radius_px = 40;
  /// @throws InputError naming the bad setting.
  void Validate() const;
};

/// The tracker's verdict on one frame.
struct TrackStatus {
  bool tracked = false;
  /// Why the area was not found in this frame, in words (empty when tracked).
  std::string reason;
  int features = 0;        ///< followed into this frame (forward-backward consistent)
  int inliers = 0;         ///< of them, agreeing with the area's motion
  double residual_px = 0;  ///< RMS of the inliers about the motion
  /// The area's overall motion: a pixel of the first frame maps to about from_first · [u, v, 1]ᵀ
  /// in the last tracked frame (with kLocalAffine, each vertex has its own refinement of it).
  Eigen::Matrix<double, 2, 3> from_first = Eigen::Matrix<double, 2, 3>::Identity();
};

/// Follows a drawn area through a grey image stream (issue 20, point 2). Corners of the area's
/// texture are picked once, in the frame it was drawn on, and each new frame is matched against
/// that first frame by pyramidal Lucas-Kanade (OpenCV), starting from where each feature was
/// last seen: the template never changes, so errors do not build up from frame to frame, and a
/// feature hidden for a while is found again where the area's motion puts it. Each match is
/// checked backward (forward-backward), and the area's overall motion is fitted to the matches
/// by RANSAC (OpenCV's estimateAffine2D or estimateAffinePartial2D), so features on a tool
/// crossing the area are outliers. The lasso's vertices then follow the model (by default each
/// its own local affine fit, see TrackerConfig::Model).
///
/// A frame where too few features agree (occlusion, a jump, a blurred image, a frame of another
/// size) is not tracked: the status says why and the lasso stays where it was last found. The
/// caller decides how long a lost area may still be trusted.
class AreaTracker {
 public:
  /// @param grey the frame the area was drawn on (8-bit, one channel);
  /// @param lasso the area, in its pixels.
  /// @throws InputError for an empty or non-grey image, an area outside the image, or an area
  ///         with too little texture to track (fewer than min_inliers corners).
  AreaTracker(const cv::Mat& grey, const Lasso& lasso, const TrackerConfig& config = {});

  /// The next frame. Never throws for a bad frame: it is reported as not tracked.
  const TrackStatus& Update(const cv::Mat& grey);

  const TrackStatus& status() const { return status_; }
  /// The area where it was last found (the drawn one until a frame is tracked).
  const Lasso& lasso() const { return lasso_; }
  /// The features: each one's position in the first frame, and where it was last seen (or, if it
  /// was not matched then, where the area's motion put it).
  const std::vector<cv::Point2f>& first_points() const { return first_pts_; }
  const std::vector<cv::Point2f>& last_points() const { return last_pts_; }
  /// An 8-bit image as the tracker takes it: one channel as it is (shared, not copied), BGR or
  /// BGRA converted to grey. Empty for any other type (such a frame cannot be followed).
  static cv::Mat Grey(const cv::Mat& image);
  /// The drawn lasso's vertices moved by `from_first`.
  static std::vector<Eigen::Vector2d> Apply(const Eigen::Matrix<double, 2, 3>& from_first,
                                            const std::vector<Eigen::Vector2d>& vertices);

 private:
  const TrackStatus& Lost(std::string reason);

  TrackerConfig config_;
  Lasso first_lasso_, lasso_;
  std::vector<cv::Mat> first_pyramid_;  // the frame the area was drawn on, as LK's pyramid
  cv::Size size_;
  std::vector<cv::Point2f> first_pts_;  // each feature in the first frame
  std::vector<cv::Point2f> last_pts_;   // where it was last seen (or the motion put it)
  TrackStatus status_;
};

}  // namespace keepout
