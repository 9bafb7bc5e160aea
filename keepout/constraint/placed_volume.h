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
class PlacedVolume final : public SafetyVolume {
 public:
  /// @throws InputError if `inner` is null or X_WA is not a finite rigid transform.
  PlacedVolume(std::shared_ptr<const SafetyVolume> inner, const Eigen::Isometry3d& X_WA);

  SurfaceQuery Query(const Eigen::Vector3d& x_W) const noexcept override;
  SurfaceQuery QueryNear(const Eigen::Vector3d& x_W, std::uint32_t hint) const noexcept override;
  double ClearanceNear(const Eigen::Vector3d& x_W, std::uint32_t* hint,
                       double relative_slack) const noexcept override;
  bool NoBoundaryWithin(const Eigen::Vector3d& x_W, double radius,
                        std::uint32_t hint) const noexcept override;

  /// The inner volume's box, carried into W (the box of its eight corners).
  Eigen::AlignedBox3d Bounds() const noexcept override;

  const Eigen::Isometry3d& X_WA() const { return X_WA_; }
  const SafetyVolume& inner() const { return *inner_; }

 private:
  SurfaceQuery ToW(SurfaceQuery q) const noexcept;
  std::shared_ptr<const SafetyVolume> inner_;
  Eigen::Isometry3d X_WA_, X_AW_;
};

}  // namespace keepout
