#include "keepout/constraint/placed_volume.h"

#include <cmath>

#include "keepout/common/error.h"

namespace keepout {

LinearVelocity LinearVelocity::Of(const Eigen::Isometry3d& delta, double dt) {
  LinearVelocity v;
  if (!(dt > 0)) return v;
  v.A = (delta.linear() - Eigen::Matrix3d::Identity()) / dt;
  v.b = delta.translation() / dt;
  return v;
}

PlacedVolume::PlacedVolume(std::shared_ptr<const SafetyVolume> inner, const Eigen::Isometry3d& X_WA,
                           const LinearVelocity& velocity)
    : inner_(std::move(inner)), X_WA_(X_WA), velocity_(velocity) {
  if (!inner_) throw InputError("PlacedVolume: no volume to place");
  if (!velocity.A.allFinite() || !velocity.b.allFinite())
    throw InputError("PlacedVolume: the volume's velocity is not finite");
  const Eigen::Matrix3d R = X_WA.linear();
  if (!X_WA.matrix().allFinite() ||
      !(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) ||
      !(std::abs(R.determinant() - 1.0) < 1e-6)) {
    throw InputError("PlacedVolume: the camera's pose X_WA is not a finite rigid transform");
  }
  X_AW_ = X_WA_.inverse();
}

SurfaceQuery PlacedVolume::ToW(SurfaceQuery q) const noexcept {
  q.c_C = X_WA_ * q.c_C;
  q.n_C = X_WA_.linear() * q.n_C;
  return q;
}

SurfaceQuery PlacedVolume::Query(const Eigen::Vector3d& x_W) const noexcept {
  return ToW(inner_->Query(X_AW_ * x_W));
}

SurfaceQuery PlacedVolume::QueryNear(const Eigen::Vector3d& x_W,
                                     std::uint32_t hint) const noexcept {
  return ToW(inner_->QueryNear(X_AW_ * x_W, hint));
}

double PlacedVolume::ClearanceNear(const Eigen::Vector3d& x_W, std::uint32_t* hint,
                                   double relative_slack) const noexcept {
  return inner_->ClearanceNear(X_AW_ * x_W, hint, relative_slack);
}

bool PlacedVolume::NoBoundaryWithin(const Eigen::Vector3d& x_W, double radius,
                                    std::uint32_t hint) const noexcept {
  return inner_->NoBoundaryWithin(X_AW_ * x_W, radius, hint);
}

Eigen::Vector3d PlacedVolume::SurfaceVelocity(const Eigen::Vector3d& c_W,
                                              std::uint32_t feature) const noexcept {
  return velocity_.At(c_W) + X_WA_.linear() * inner_->SurfaceVelocity(X_AW_ * c_W, feature);
}

Eigen::AlignedBox3d PlacedVolume::Bounds() const noexcept {
  const Eigen::AlignedBox3d inner = inner_->Bounds();
  if (inner.isEmpty() || !inner.min().allFinite() || !inner.max().allFinite()) return inner;
  return inner.transformed(X_WA_);
}

}  // namespace keepout
