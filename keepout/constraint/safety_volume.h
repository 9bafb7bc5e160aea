#pragma once

#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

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
  /// The same answer as Query, found sooner when `hint` (a SurfaceQuery::feature from a query at
  /// a nearby point) is near x: a proxy that moves a little each tick passes its last one.
  virtual SurfaceQuery QueryNear(const Eigen::Vector3d& x_C, std::uint32_t hint) const noexcept {
    static_cast<void>(hint);
    return Query(x_C);
  }
  /// For x on or outside the volume, its distance d to the boundary within a relative slack: a
  /// value in [d, (1 + relative_slack) d] (+inf where Query gives +inf). What a proximity display
  /// needs, found sooner far away. `hint` is QueryNear's, and is set to the feature found (one
  /// within the slack of the nearest: a good hint for the next query nearby). The default is
  /// Query's own distance.
  virtual double ClearanceNear(const Eigen::Vector3d& x_C, std::uint32_t* hint,
                               double relative_slack) const noexcept {
    static_cast<void>(relative_slack);
    const SurfaceQuery q = QueryNear(x_C, *hint);
    *hint = q.feature;
    return q.d_m;
  }

  /// True only if the volume is closed and no point of its boundary is within `radius` of x:
  /// then every point of that ball is on the same side as x (a tool point known inside a tick ago
  /// and now in the ball is still inside, and deeper than the radius, without a full query).
  /// False when it cannot tell (the default: an open patch has no inside to keep).
  virtual bool NoBoundaryWithin(const Eigen::Vector3d& x_C, double radius,
                                std::uint32_t hint) const noexcept {
    static_cast<void>(x_C);
    static_cast<void>(radius);
    static_cast<void>(hint);
    return false;
  }

  /// How the boundary moves at its point c (m/s, in the volume's frame): eq. 3.2's ṗ_d when the
  /// desired point is at c. `feature` is that of the query that found c (a union asks the part
  /// it names). Zero for a volume that holds still, the default; a PlacedVolume given the
  /// tissue's motion (LinearVelocity) reports it.
  virtual Eigen::Vector3d SurfaceVelocity(const Eigen::Vector3d& c,
                                          std::uint32_t feature) const noexcept {
    static_cast<void>(c);
    static_cast<void>(feature);
    return Eigen::Vector3d::Zero();
  }

  /// A box outside which the volume has neither boundary nor inside: a point at distance r > 0
  /// from it has d >= r (or +inf), so UnionVolume can skip the part without a query. The
  /// default, the whole space, says nothing (an open patch, whose "behind" is unbounded).
  virtual Eigen::AlignedBox3d Bounds() const noexcept {
    constexpr double inf = std::numeric_limits<double>::infinity();
    return Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-inf), Eigen::Vector3d::Constant(inf));
  }

 protected:
  SafetyVolume() = default;
  SafetyVolume(const SafetyVolume&) = default;
  SafetyVolume& operator=(const SafetyVolume&) = default;
};

/// No boundary and no inside anywhere: d = +inf for every x, so no force. A volume that goes
/// away is replaced by this one to fade its force out: the haptic loop blends from the force
/// being sent to this one's (zero) over its ramp (HapticConfig::ramp_s), where a null volume
/// releases the force at once.
class EmptyVolume final : public SafetyVolume {
 public:
  SurfaceQuery Query(const Eigen::Vector3d& /*x_C*/) const noexcept override {
    SurfaceQuery q;
    q.d_m = std::numeric_limits<double>::infinity();
    return q;
  }
  Eigen::AlignedBox3d Bounds() const noexcept override { return Eigen::AlignedBox3d(); }
};

}  // namespace keepout
