#include "keepout/tracking/area_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

std::string Format(const char* format, auto... args) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, format, args...);
  return buffer;
}

// The area's pixels: 255 inside the lasso (even-odd, as the selection decides), 0 outside.
cv::Mat AreaMask(const cv::Size& size, const Lasso& lasso) {
  cv::Mat mask(size, CV_8U, cv::Scalar(0));
  constexpr int kShift = 4;  // sub-pixel vertices: fillPoly takes fixed-point coordinates
  std::vector<cv::Point> polygon;
  polygon.reserve(lasso.size());
  for (const Eigen::Vector2d& v : lasso.vertices()) {
    const Eigen::Vector2d c = v.cwiseMax(-1e6).cwiseMin(1e6) * (1 << kShift);
    polygon.emplace_back(static_cast<int>(std::lround(c.x())),
                         static_cast<int>(std::lround(c.y())));
  }
  const std::vector<std::vector<cv::Point>> polygons{polygon};
  cv::fillPoly(mask, polygons, cv::Scalar(255), cv::LINE_8, kShift);
  return mask;
}

// The affine map that best takes `from` to `to` near `centre`: weighted least squares with weights
// exp(−r² / 2 σ²) of the distance from the centre, pulled towards the overall motion `prior` as
// much as two features at the centre would pull (so that where the nearby features do not span
// two dimensions, as along a thin band, the fit falls back on the overall motion rather than
// extrapolating). Nullopt where the nearby features carry too little weight.
std::optional<Eigen::Matrix<double, 2, 3>> LocalAffine(const std::vector<cv::Point2f>& from,
                                                       const std::vector<cv::Point2f>& to,
                                                       const Eigen::Vector2d& centre, double sigma,
                                                       const Eigen::Matrix<double, 2, 3>& prior) {
  constexpr double kPrior = 2.0;
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 3, 2> rhs = Eigen::Matrix<double, 3, 2>::Zero();
  // The prior in the centred coordinates: q = L p_c + (L c + t).
  Eigen::Matrix<double, 2, 3> centred = prior;
  centred.col(2) = prior.leftCols<2>() * centre + prior.col(2);
  const Eigen::Vector3d scale(sigma * sigma, sigma * sigma, 1);
  normal.diagonal() += kPrior * scale;
  rhs += kPrior * scale.asDiagonal() * centred.transpose();
  double total = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    // Centred on the vertex, so the normal equations stay well conditioned.
    const Eigen::Vector3d p(from[i].x - centre.x(), from[i].y - centre.y(), 1);
    const double w = std::exp(-0.5 * p.head<2>().squaredNorm() / (sigma * sigma));
    if (w < 1e-6) continue;
    normal += w * p * p.transpose();
    rhs += w * p * Eigen::RowVector2d(to[i].x, to[i].y);
    total += w;
  }
  if (total < 6) return std::nullopt;  // about six features within σ
  const Eigen::LDLT<Eigen::Matrix3d> solve(normal);
  if (solve.info() != Eigen::Success) return std::nullopt;
  const Eigen::Matrix<double, 3, 2> x = solve.solve(rhs);
  Eigen::Matrix<double, 2, 3> m = x.transpose();
  m.col(2) -= m.leftCols<2>() * centre;  // back from the centred coordinates
  if (!m.allFinite()) return std::nullopt;
  return m;
}

}  // namespace

void TrackerConfig::Validate() const {
  RequireWithin("tracker.max_features", max_features, 8, 100000);
  RequireWithin("tracker.feature_quality", feature_quality, 1e-6, 1.0);
  RequireAtLeast("tracker.min_feature_distance_px", min_feature_distance_px, 0);
  Require(window_px >= 3 && window_px <= 101 && window_px % 2 == 1, "tracker.window_px",
          "odd and in [3, 101]", window_px);
  RequireWithin("tracker.pyramid_levels", pyramid_levels, 0, 8);
  RequireAbove("tracker.forward_backward_px", forward_backward_px, 0);
  RequireAbove("tracker.ransac_threshold_px", ransac_threshold_px, 0);
  RequireWithin("tracker.min_inliers", min_inliers, 3, max_features);
  RequireWithin("tracker.min_inlier_fraction", min_inlier_fraction, 0.0, 1.0);
  RequireAbove("tracker.local_radius_px", local_radius_px, 0);
}

AreaTracker::AreaTracker(const cv::Mat& grey, const Lasso& lasso, const TrackerConfig& config)
    : config_(config), first_lasso_(lasso), lasso_(lasso) {
  config_.Validate();
  if (grey.empty() || grey.type() != CV_8UC1) {
    throw InputError("the tracker needs an 8-bit grey image of the frame the area was drawn on");
  }
  const Eigen::Vector2d lo = lasso.min_corner(), hi = lasso.max_corner();
  if (hi.x() < 0 || hi.y() < 0 || lo.x() > grey.cols - 1 || lo.y() > grey.rows - 1) {
    throw InputError(Format("the area (%.0f..%.0f, %.0f..%.0f px) lies outside the %dx%d image",
                            lo.x(), hi.x(), lo.y(), hi.y(), grey.cols, grey.rows));
  }
  size_ = grey.size();
  cv::goodFeaturesToTrack(grey, first_pts_, config_.max_features, config_.feature_quality,
                          config_.min_feature_distance_px, AreaMask(grey.size(), lasso));
  if (static_cast<int>(first_pts_.size()) < config_.min_inliers) {
    throw InputError(
        Format("the area has too little texture to track: %zu corners in it, %d "
               "needed (draw a larger area, or one with visible texture)",
               first_pts_.size(), config_.min_inliers));
  }
  cv::buildOpticalFlowPyramid(grey, first_pyramid_, cv::Size(config_.window_px, config_.window_px),
                              config_.pyramid_levels);
  last_pts_ = first_pts_;
  status_.tracked = true;
  status_.features = status_.inliers = static_cast<int>(first_pts_.size());
}

const TrackStatus& AreaTracker::Lost(std::string reason) {
  status_.tracked = false;
  status_.reason = std::move(reason);
  return status_;
}

cv::Mat AreaTracker::Grey(const cv::Mat& image) {
  cv::Mat grey;
  if (image.type() == CV_8UC1) {
    grey = image;
  } else if (image.type() == CV_8UC3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else if (image.type() == CV_8UC4) {
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  }
  return grey;
}

std::vector<Eigen::Vector2d> AreaTracker::Apply(const Eigen::Matrix<double, 2, 3>& from_first,
                                                const std::vector<Eigen::Vector2d>& vertices) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(vertices.size());
  for (const Eigen::Vector2d& v : vertices) out.push_back(from_first * v.homogeneous());
  return out;
}

const TrackStatus& AreaTracker::Update(const cv::Mat& grey) {
  status_.features = status_.inliers = 0;
  status_.residual_px = 0;
  if (grey.empty() || grey.type() != CV_8UC1) {
    return Lost("the frame is not an 8-bit grey image");
  }
  if (grey.size() != size_) {
    return Lost(Format("the frame is %dx%d, the area was drawn on %dx%d", grey.cols, grey.rows,
                       size_.width, size_.height));
  }
  // From the first frame to this one, starting where each feature was last seen; then back.
  const cv::Size window(config_.window_px, config_.window_px);
  const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(grey, pyramid, window, config_.pyramid_levels);
  std::vector<cv::Point2f> next = last_pts_, back = first_pts_;
  std::vector<unsigned char> ok, ok_back;
  std::vector<float> forward_error, back_error;
  cv::calcOpticalFlowPyrLK(first_pyramid_, pyramid, first_pts_, next, ok, forward_error, window,
                           config_.pyramid_levels, stop, cv::OPTFLOW_USE_INITIAL_FLOW);
  cv::calcOpticalFlowPyrLK(pyramid, first_pyramid_, next, back, ok_back, back_error, window,
                           config_.pyramid_levels, stop, cv::OPTFLOW_USE_INITIAL_FLOW);
  // A match whose patch differs from the first frame's far more than the typical match does is
  // covered (a tool, smoke) or lost, even if it came back to where it started (LK's error: the
  // mean absolute difference of the two patches).
  std::vector<float> sorted;
  for (std::size_t i = 0; i < first_pts_.size(); ++i) {
    if (ok[i]) sorted.push_back(forward_error[i]);
  }
  float error_limit = std::numeric_limits<float>::infinity();
  if (!sorted.empty()) {
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                     sorted.end());
    error_limit = std::max(3.0f * sorted[sorted.size() / 2], 2.0f);
  }
  std::vector<cv::Point2f> from, to;  // first-frame and this frame's positions of the matches
  const float fb2 = static_cast<float>(config_.forward_backward_px * config_.forward_backward_px);
  for (std::size_t i = 0; i < first_pts_.size(); ++i) {
    if (!ok[i] || !ok_back[i] || forward_error[i] > error_limit) continue;
    const cv::Point2f d = back[i] - first_pts_[i];
    if (d.dot(d) > fb2) continue;
    if (next[i].x < 0 || next[i].y < 0 || next[i].x > static_cast<float>(grey.cols - 1) ||
        next[i].y > static_cast<float>(grey.rows - 1)) {
      continue;
    }
    from.push_back(first_pts_[i]);
    to.push_back(next[i]);
  }
  status_.features = static_cast<int>(from.size());
  if (status_.features < config_.min_inliers) {
    return Lost(
        Format("only %d of %zu features were found in this frame (%d needed): the area "
               "is covered, blurred or moved too far",
               status_.features, first_pts_.size(), config_.min_inliers));
  }
  std::vector<unsigned char> inlier;
  const cv::Mat fitted =
      config_.model != TrackerConfig::Model::kSimilarity
          ? cv::estimateAffine2D(from, to, inlier, cv::RANSAC, config_.ransac_threshold_px, 2000,
                                 0.995, 10)
          : cv::estimateAffinePartial2D(from, to, inlier, cv::RANSAC, config_.ransac_threshold_px,
                                        2000, 0.995, 10);
  if (fitted.empty()) return Lost("no motion of the area fits the features found");
  Eigen::Matrix<double, 2, 3> m;
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = fitted.at<double>(r, c);
  }
  int inliers = 0;
  for (const unsigned char k : inlier) inliers += k ? 1 : 0;
  status_.inliers = inliers;
  if (inliers < config_.min_inliers || inliers < config_.min_inlier_fraction * status_.features) {
    return Lost(
        Format("only %d of the %d features found move together (%d and %.0f %% "
               "needed): the area is partly covered or deforms",
               inliers, status_.features, config_.min_inliers, 100 * config_.min_inlier_fraction));
  }
  const Eigen::Vector2d stretch =
      Eigen::JacobiSVD<Eigen::Matrix2d>(m.leftCols<2>()).singularValues();
  if (!m.allFinite() || stretch.minCoeff() < 0.5 || stretch.maxCoeff() > 2.0) {
    return Lost(
        Format("the fitted motion stretches the area by %.2f to %.2f since it was drawn: "
               "not a motion of tissue",
               stretch.minCoeff(), stretch.maxCoeff()));
  }
  std::vector<cv::Point2f> first_in, now_in;  // the inliers
  for (std::size_t k = 0; k < from.size(); ++k) {
    if (!inlier[k]) continue;
    first_in.push_back(from[k]);
    now_in.push_back(to[k]);
  }
  const bool local = config_.model == TrackerConfig::Model::kLocalAffine;
  const auto move = [&](const Eigen::Vector2d& at) -> Eigen::Vector2d {
    if (local) {
      if (const auto fit = LocalAffine(first_in, now_in, at, config_.local_radius_px, m)) {
        return *fit * at.homogeneous();
      }
    }
    return m * at.homogeneous();
  };
  std::vector<Eigen::Vector2d> moved;
  moved.reserve(first_lasso_.size());
  for (const Eigen::Vector2d& v : first_lasso_.vertices()) moved.push_back(move(v));
  if (Lasso::Problem(moved)) return Lost("the moved area is degenerate");
  double sum2 = 0;
  for (std::size_t k = 0; k < first_in.size(); ++k) {
    const Eigen::Vector2d predicted = m * Eigen::Vector3d(first_in[k].x, first_in[k].y, 1);
    sum2 += (predicted - Eigen::Vector2d(now_in[k].x, now_in[k].y)).squaredNorm();
  }
  status_.residual_px = std::sqrt(sum2 / inliers);
  status_.from_first = m;
  status_.tracked = true;
  status_.reason.clear();
  lasso_ = Lasso::FromVertices(moved);
  // Where to start next time: the match for an inlier, the model's prediction for the rest.
  std::size_t k = 0;
  for (std::size_t i = 0; i < first_pts_.size(); ++i) {
    if (k < from.size() && from[k] == first_pts_[i]) {
      if (inlier[k]) {
        last_pts_[i] = to[k];
        ++k;
        continue;
      }
      ++k;
    }
    const Eigen::Vector2d p = m * Eigen::Vector3d(first_pts_[i].x, first_pts_[i].y, 1);
    last_pts_[i] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return status_;
}

}  // namespace keepout
