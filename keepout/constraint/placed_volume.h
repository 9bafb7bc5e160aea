#pragma once

#include <memory>

#include <Eigen/Geometry>

#include "keepout/constraint/safety_volume.h"

namespace keepout {

/// A safety volume built in the frame A of one camera pose (the camera when its cloud was
/// captured), seen from a patient-fixed frame W: X_WA places it. When the camera moves, the
/// haptic loop maps the tool into W with the camera's current pose and queries this, so the
/// volume stays on the anatomy with no rebuild (docs/architecture.md, "A moving camera").
///
/// Every answer is the inner volume's at X_AW x, with its closest point and normal carried back
/// into W: a rigid map keeps distances, so d, the feature and NoBoundaryWithin are the inner
/// volume's own. Real-time safe as the inner volume is.
/// A velocity field v(x) = A x + b (m/s for x in metres): how a rigid motion carries each point,
/// to first order (A = (R − I)/Δt, b = p/Δt for the motion x ↦ R x + p over Δt).
struct LinearVelocity {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  Eigen::Vector3d At(const Eigen::Vector3d& x) const { return A * x + b; }
  /// The field of the motion `delta` (x ↦ delta x) over `dt` seconds; zero for dt <= 0.
  static LinearVelocity Of(const Eigen::Isometry3d& delta, double dt);
};

class PlacedVolume final : public SafetyVolume {
 public:
  /// @param velocity how the volume moves in W (the tissue's motion when an area follows it):
  ///        SurfaceVelocity reports it, plus the inner volume's own carried into W.
  /// @throws InputError if `inner` is null, X_WA is not a finite rigid transform or the velocity
  ///         is not finite.
  PlacedVolume(std::shared_ptr<const SafetyVolume> inner, const Eigen::Isometry3d& X_WA,
               const LinearVelocity& velocity = {});

  SurfaceQuery Query(const Eigen::Vector3d& x_W) const noexcept override;
  SurfaceQuery QueryNear(const Eigen::Vector3d& x_W, std::uint32_t hint) const noexcept override;
  double ClearanceNear(const Eigen::Vector3d& x_W, std::uint32_t* hint,
                       double relative_slack) const noexcept override;
  bool NoBoundaryWithin(const Eigen::Vector3d& x_W, double radius,
                        std::uint32_t hint) const noexcept override;

  /// The inner volume's box, carried into W (the box of its eight corners).
  Eigen::AlignedBox3d Bounds() const noexcept override;
  Eigen::Vector3d SurfaceVelocity(const Eigen::Vector3d& c_W,
                                  std::uint32_t feature) const noexcept override;
  const LinearVelocity& velocity() const { return velocity_; }

  const Eigen::Isometry3d& X_WA() const { return X_WA_; }
  const SafetyVolume& inner() const { return *inner_; }

 private:
  SurfaceQuery ToW(SurfaceQuery q) const noexcept;
  std::shared_ptr<const SafetyVolume> inner_;
  Eigen::Isometry3d X_WA_, X_AW_;
  LinearVelocity velocity_;
};

}  // namespace keepout
