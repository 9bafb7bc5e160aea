#include "keepout/constraint/point_set_volume.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>

#include "keepout/common/error.h"
#include "keepout/common/parallel.h"

namespace keepout {

PointSetVolume::PointSetVolume(const std::vector<Eigen::Vector3f>& points_C,
                               const Eigen::Vector3d& camera_origin_C, double edge_factor,
                               const std::vector<Eigen::Vector3f>& normals_C)
    : index_(points_C), edge_factor_(edge_factor) {
  if (!camera_origin_C.allFinite()) {
    throw InputError("safety volume: the camera origin the normals face must be finite, got (" +
                     std::to_string(camera_origin_C.x()) + ", " + std::to_string(camera_origin_C.y()) +
                     ", " + std::to_string(camera_origin_C.z()) + ")");
  }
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

PointSetVolume::PointSetVolume(Estimated, const std::vector<Eigen::Vector3f>& points_C,
                               std::vector<Eigen::Vector3d> normals, std::vector<double> spacing,
                               double edge_factor)
    : normals_(std::move(normals)),
      spacing_(std::move(spacing)),
      index_(points_C, 1),  // on this thread: the caller's others estimate the normals meanwhile
      edge_factor_(edge_factor) {
  points_.resize(points_C.size());
  for (std::size_t i = 0; i < points_C.size(); ++i) points_[i] = points_C[i].cast<double>();
}

std::unique_ptr<PointSetVolume> PointSetVolume::FromOrganisedSelection(
    const PointCloud& cloud, const std::vector<std::uint32_t>& indices,
    const Eigen::Vector3d& camera_origin_C, double edge_factor, int threads, double max_jump) {
  if (!cloud.organized()) {
    throw InputError("safety volume: the grid path needs an organised cloud (height > 1)");
  }
  cloud.Validate();
  const std::size_t count = indices.size();
  for (const std::uint32_t i : indices) {
    if (i >= cloud.size()) {
      throw InputError("safety volume: selected index " + std::to_string(i) +
                       " is outside the cloud of " + std::to_string(cloud.size()) + " points");
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Eigen::Vector3f> points(count);
  std::vector<Eigen::Vector3d> normals(count, Eigen::Vector3d::Constant(nan));
  std::vector<double> spacing(count, nan);
  std::vector<char> usable(count, 0);
  const long width = static_cast<long>(cloud.width), height = static_cast<long>(cloud.height);
  auto estimate = [&](std::size_t begin, std::size_t end) {
    for (std::size_t s = begin; s < end; ++s) {
      const std::uint32_t i = indices[s];
      if (!cloud.points[i].allFinite()) continue;
      const Eigen::Vector3d p = cloud.points[i].cast<double>();
      const long row = static_cast<long>(i) / width, col = static_cast<long>(i) % width;
      const double depth = std::abs(p.z());
      // Sums about p (well conditioned): first and second moments of the kept neighbours.
      double sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
      int n = 0, ring = 0;
      double ring_distance = 0;
      const double jump = max_jump * depth;
      const long r0 = std::max(0L, row - 2), r1 = std::min(height - 1, row + 2);
      const long c0 = std::max(0L, col - 2), c1 = std::min(width - 1, col + 2);
      for (long r = r0; r <= r1; ++r) {
        const Eigen::Vector3f* line = cloud.points.data() + r * width;
        for (long c = c0; c <= c1; ++c) {
          const Eigen::Vector3f& qf = line[c];
          const double x = static_cast<double>(qf.x()) - p.x();
          const double y = static_cast<double>(qf.y()) - p.y();
          const double z = static_cast<double>(qf.z()) - p.z();
          const long steps = std::max(std::abs(r - row), std::abs(c - col));
          // NaN fails this test too: holes drop out.
          if (!(std::abs(z) <= jump * static_cast<double>(steps)) || !std::isfinite(x) ||
              !std::isfinite(y)) {
            continue;
          }
          sx += x, sy += y, sz += z;
          sxx += x * x, sxy += x * y, sxz += x * z, syy += y * y, syz += y * z, szz += z * z;
          ++n;
          if (steps == 1) {
            ring_distance += std::sqrt(x * x + y * y + z * z);
            ++ring;
          }
        }
      }
      if (n < 3 || ring == 0) continue;
      const Eigen::Vector3d mean = Eigen::Vector3d(sx, sy, sz) / n;
      Eigen::Matrix3d covariance;
      covariance << sxx, sxy, sxz, sxy, syy, syz, sxz, syz, szz;
      covariance = covariance / n - mean * mean.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
      solver.computeDirect(covariance);
      Eigen::Vector3d normal = solver.eigenvectors().col(0);
      if (!normal.allFinite() || !(normal.norm() > 0)) continue;
      if (normal.dot(camera_origin_C - p) < 0) normal = -normal;
      normals[s] = normal.normalized();
      spacing[s] = ring_distance / ring;
      usable[s] = 1;
    }
  };
  for (std::size_t s = 0; s < count; ++s) points[s] = cloud.points[indices[s]];
  // The tree and the normals at the same time: a second thread builds the tree, then joins
  // in on the normals, which both take in chunks.
  std::atomic<std::size_t> next_chunk{0};
  constexpr std::size_t kChunk = 1024;
  auto normals_until_done = [&] {
    for (std::size_t begin; (begin = next_chunk.fetch_add(kChunk)) < count;) {
      estimate(begin, std::min(count, begin + kChunk));
    }
  };
  std::unique_ptr<PointSetVolume> volume;
  auto build = [&] { volume.reset(new PointSetVolume(Estimated{}, points, {}, {}, edge_factor)); };
  // One thread builds the tree and then joins the others on the normals.
  ForEachPart(std::max(1, threads), static_cast<std::size_t>(std::max(1, threads)),
              [&](int part, std::size_t, std::size_t) {
                if (part == 0) build();
                normals_until_done();
              });
  // A point without a normal (isolated, or on a line of pixels) carries no tangent plane; the
  // query passes over it.
  const auto kept = std::count(usable.begin(), usable.end(), 1);
  if (kept < kNormalNeighbours) {
    throw InputError("safety volume: " + std::to_string(kept) +
                     " selected points have depth and neighbours; it needs at least " +
                     std::to_string(kNormalNeighbours));
  }
  volume->normals_ = std::move(normals);
  volume->spacing_ = std::move(spacing);
  return volume;
}

SurfaceQuery PointSetVolume::Query(const Eigen::Vector3d& x_C) const noexcept {
  SurfaceQuery out;
  out.d_m = std::numeric_limits<double>::infinity();
  std::uint32_t ids[kQueryNeighbours];
  double d2[kQueryNeighbours];
  const std::size_t k = index_.KNearest(x_C, kQueryNeighbours, ids, d2);
  if (k == 0) return out;

  // The nearest sample that carries a tangent plane (the grid path may leave a few without).
  std::size_t first = 0;
  while (first < k && !std::isfinite(spacing_[ids[first]])) ++first;
  if (first == k) return out;

  // Past the edge? The tool's foot on the nearest sample's tangent plane is too far from it.
  const Eigen::Vector3d& p0 = points_[ids[first]];
  const Eigen::Vector3d& n0 = normals_[ids[first]];
  const Eigen::Vector3d offset = x_C - p0;
  const double lateral = (offset - offset.dot(n0) * n0).norm();
  if (lateral > edge_factor_ * spacing_[ids[first]]) return out;

  // Blend the tangent planes with Gaussian weights on the distance, the width set by the local
  // spacing: smooth across samples, and exact on a plane (every plane is the same one there).
  const double sigma = std::max(spacing_[ids[first]], 1e-9);
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  double d = 0, weights = 0;
  for (std::size_t j = first; j < k; ++j) {
    if (!std::isfinite(spacing_[ids[j]])) continue;
    const double w = std::exp(-(d2[j] - d2[first]) / (2 * sigma * sigma));  // no underflow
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
