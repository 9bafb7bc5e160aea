#pragma once

#include <Eigen/Core>

#include "keepout/constraint/force_law.h"

namespace keepout {

/// A region the tool must not enter, as the haptic loop sees it (DESIGN §2): for any tool tip x,
/// the closest surface point c, the unit normal n there (out of the tissue, towards the camera)
/// and the signed distance d = n·(x − c). Where there is no surface (past the edges of an open
/// patch) d is +inf and no force follows.
///
/// Implementations are immutable after construction and are built off the haptic thread; Query
/// runs on it, so it must allocate nothing, lock nothing and throw nothing. A non-finite x gives
/// d = +inf.
class SafetyVolume {
 public:
  virtual ~SafetyVolume() = default;
  virtual SurfaceQuery Query(const Eigen::Vector3d& x_C) const noexcept = 0;

 protected:
  SafetyVolume() = default;
  SafetyVolume(const SafetyVolume&) = default;
  SafetyVolume& operator=(const SafetyVolume&) = default;
};

}  // namespace keepout
