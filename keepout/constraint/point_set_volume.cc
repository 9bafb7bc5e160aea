#include "keepout/constraint/point_set_volume.h"

#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "keepout/common/error.h"

namespace keepout {

PointSetVolume::PointSetVolume(const std::vector<Eigen::Vector3f>& points_C,
                               const Eigen::Vector3d& camera_origin_C, double edge_factor,
                               const std::vector<Eigen::Vector3f>& normals_C)
    : index_(points_C), edge_factor_(edge_factor) {
  if (!normals_C.empty() && normals_C.size() != points_C.size()) {
    throw InputError("safety volume: " + std::to_string(normals_C.size()) + " normals for " +
                     std::to_string(points_C.size()) + " points");
  }
  if (index_.size() < static_cast<std::size_t>(kNormalNeighbours)) {
    throw InputError("safety volume: " + std::to_string(index_.size()) +
                     " finite points; it needs at least " + std::to_string(kNormalNeighbours));
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  points_.resize(points_C.size());
  normals_.assign(points_C.size(), Eigen::Vector3d::Constant(nan));
  spacing_.assign(points_C.size(), nan);
  for (std::size_t i = 0; i < points_C.size(); ++i) points_[i] = points_C[i].cast<double>();
  std::uint32_t ids[kNormalNeighbours];
  double d2[kNormalNeighbours];
  for (std::size_t i = 0; i < points_C.size(); ++i) {
    if (!points_C[i].allFinite()) continue;
    const std::size_t k = index_.KNearest(points_[i], kNormalNeighbours, ids, d2);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < k; ++j) mean += points_[ids[j]];
    mean /= static_cast<double>(k);
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    double spacing = 0;
    for (std::size_t j = 0; j < k; ++j) {
      const Eigen::Vector3d e = points_[ids[j]] - mean;
      covariance += e * e.transpose();
      if (j > 0) spacing += std::sqrt(d2[j]);
    }
    Eigen::Vector3d n;
    if (!normals_C.empty() && normals_C[i].allFinite() && normals_C[i].norm() > 0) {
      n = normals_C[i].cast<double>();
    } else {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
      n = solver.eigenvectors().col(0);  // the smallest eigenvalue's direction
    }
    if (n.dot(camera_origin_C - points_[i]) < 0) n = -n;
    normals_[i] = n.normalized();
    spacing_[i] = spacing / static_cast<double>(k - 1);
  }
}

SurfaceQuery PointSetVolume::Query(const Eigen::Vector3d& x_C) const noexcept {
  SurfaceQuery out;
  out.d_m = std::numeric_limits<double>::infinity();
  std::uint32_t ids[kQueryNeighbours];
  double d2[kQueryNeighbours];
  const std::size_t k = index_.KNearest(x_C, kQueryNeighbours, ids, d2);
  if (k == 0) return out;

  // Past the edge? The tool's foot on the nearest sample's tangent plane is too far from it.
  const Eigen::Vector3d& p0 = points_[ids[0]];
  const Eigen::Vector3d& n0 = normals_[ids[0]];
  const Eigen::Vector3d offset = x_C - p0;
  const double lateral = (offset - offset.dot(n0) * n0).norm();
  if (lateral > edge_factor_ * spacing_[ids[0]]) return out;

  // Blend the tangent planes with Gaussian weights on the distance, the width set by the local
  // spacing: smooth across samples, and exact on a plane (every plane is the same one there).
  const double sigma = std::max(spacing_[ids[0]], 1e-9);
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  double d = 0, weights = 0;
  for (std::size_t j = 0; j < k; ++j) {
    const double w = std::exp(-(d2[j] - d2[0]) / (2 * sigma * sigma));  // relative: no underflow
    n += w * normals_[ids[j]];
    d += w * normals_[ids[j]].dot(x_C - points_[ids[j]]);
    weights += w;
  }
  const double n_norm = n.norm();
  if (!(n_norm > 0) || !(weights > 0)) return out;
  out.n_C = n / n_norm;
  out.d_m = d / weights;
  out.c_C = x_C - out.d_m * out.n_C;
  return out;
}

}  // namespace keepout
