#include "keepout/tracking/rigid_motion.h"

#include <cmath>
#include <cstddef>
#include <random>

#include <Eigen/Geometry>

namespace keepout {
namespace {

// Umeyama's least-squares rigid motion (no scale) of the columns of p onto those of q.
Eigen::Isometry3d Umeyama(const Eigen::Matrix3Xd& p, const Eigen::Matrix3Xd& q) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.matrix() = Eigen::umeyama(p, q, /*with_scaling=*/false);
  return X;
}

}  // namespace

bool CloudPointAt(const PointCloud& cloud, const cv::Point2f& px, Eigen::Vector3d* p) {
  if (!cloud.organized() || cloud.points.size() != cloud.width * cloud.height) return false;
  const double u = px.x, v = px.y;
  if (!(u >= 0 && v >= 0 && u <= static_cast<double>(cloud.width) - 1 &&
        v <= static_cast<double>(cloud.height) - 1))
    return false;
  auto at = [&](std::size_t col, std::size_t row) -> const Eigen::Vector3f& {
    return cloud.points[row * cloud.width + col];
  };
  const auto c0 = static_cast<std::size_t>(std::floor(u)),
             r0 = static_cast<std::size_t>(std::floor(v));
  const std::size_t c1 = std::min(c0 + 1, cloud.width - 1), r1 = std::min(r0 + 1, cloud.height - 1);
  const double a = u - static_cast<double>(c0), b = v - static_cast<double>(r0);
  const Eigen::Vector3f& p00 = at(c0, r0);
  const Eigen::Vector3f& p10 = at(c1, r0);
  const Eigen::Vector3f& p01 = at(c0, r1);
  const Eigen::Vector3f& p11 = at(c1, r1);
  if (p00.allFinite() && p10.allFinite() && p01.allFinite() && p11.allFinite()) {
    *p = (1 - a) * (1 - b) * p00.cast<double>() + a * (1 - b) * p10.cast<double>() +
         (1 - a) * b * p01.cast<double>() + a * b * p11.cast<double>();
    return true;
  }
  const Eigen::Vector3f& nearest = at(a < 0.5 ? c0 : c1, b < 0.5 ? r0 : r1);
  if (!nearest.allFinite()) return false;
  *p = nearest.cast<double>();
  return true;
}

RigidFit FitRigidMotion(const PointCloud& from, const PointCloud& to,
                        const std::vector<cv::Point2f>& px_from,
                        const std::vector<cv::Point2f>& px_to, const RigidFitConfig& config) {
  RigidFit fit;
  if (!from.organized() || !to.organized()) {
    fit.reason = "the tissue's motion in depth needs organised clouds";
    return fit;
  }
  if (px_from.size() != px_to.size()) {
    fit.reason = "the feature lists differ in length";
    return fit;
  }
  std::vector<Eigen::Vector3d> p, q;
  p.reserve(px_from.size());
  q.reserve(px_from.size());
  for (std::size_t i = 0; i < px_from.size(); ++i) {
    Eigen::Vector3d a, b;
    if (CloudPointAt(from, px_from[i], &a) && CloudPointAt(to, px_to[i], &b)) {
      p.push_back(a);
      q.push_back(b);
    }
  }
  const int n = static_cast<int>(p.size());
  fit.correspondences = n;
  if (n < std::max(3, config.min_inliers)) {
    fit.reason = std::to_string(n) + " features have depth in both frames (" +
                 std::to_string(std::max(3, config.min_inliers)) + " needed)";
    return fit;
  }
  const double tolerance2 = config.inlier_m * config.inlier_m;
  auto inliers_of = [&](const Eigen::Isometry3d& X, std::vector<int>* which) {
    which->clear();
    for (int i = 0; i < n; ++i)
      if ((X * p[static_cast<std::size_t>(i)] - q[static_cast<std::size_t>(i)]).squaredNorm() <=
          tolerance2)
        which->push_back(i);
  };
  auto refit = [&](const std::vector<int>& which) {
    Eigen::Matrix3Xd a(3, which.size()), b(3, which.size());
    for (std::size_t k = 0; k < which.size(); ++k) {
      a.col(static_cast<Eigen::Index>(k)) = p[static_cast<std::size_t>(which[k])];
      b.col(static_cast<Eigen::Index>(k)) = q[static_cast<std::size_t>(which[k])];
    }
    return Umeyama(a, b);
  };
  std::mt19937 rng(config.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<int> best, now;
  // The sample's triangle must span at least 1 mm² (|cross| = twice its area): three nearly
  // collinear points leave the turn about their line free.
  constexpr double min_span2 = 2e-6 * 2e-6;
  for (int it = 0; it < config.ransac_iterations; ++it) {
    const int i = pick(rng), j = pick(rng), k = pick(rng);
    if (i == j || j == k || i == k) continue;
    const auto si = static_cast<std::size_t>(i), sj = static_cast<std::size_t>(j),
               sk = static_cast<std::size_t>(k);
    if ((p[sj] - p[si]).cross(p[sk] - p[si]).squaredNorm() < min_span2) continue;
    inliers_of(refit({i, j, k}), &now);
    if (now.size() > best.size()) best.swap(now);
  }
  // Refitted to its inliers twice: the second set is that of the better motion.
  for (int round = 0; round < 2 && best.size() >= 3; ++round) inliers_of(refit(best), &best);
  if (static_cast<int>(best.size()) < config.min_inliers) {
    fit.reason = std::to_string(best.size()) + " of " + std::to_string(n) +
                 " features move together in depth (" + std::to_string(config.min_inliers) +
                 " needed)";
    return fit;
  }
  fit.X = refit(best);
  fit.inliers = static_cast<int>(best.size());
  double sum2 = 0;
  for (const int i : best)
    sum2 += (fit.X * p[static_cast<std::size_t>(i)] - q[static_cast<std::size_t>(i)]).squaredNorm();
  fit.rms_m = std::sqrt(sum2 / static_cast<double>(best.size()));
  fit.ok = fit.X.matrix().allFinite();
  if (!fit.ok) fit.reason = "the motion fit is not finite";
  return fit;
}

}  // namespace keepout
