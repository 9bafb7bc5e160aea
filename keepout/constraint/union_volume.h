#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "keepout/constraint/safety_volume.h"

namespace keepout {

/// Several safety areas as one volume the tool must stay out of: their union.
///
/// Each answer is the part whose signed distance is smallest, the union's signed distance min d_i.
/// Outside every part that is exact: the closest boundary point of the union is the closest over
/// all parts. Inside one part and not another it is that part's own answer. Inside two that
/// overlap it is the part the point is deepest in: the force pushes out of that part, and the
/// depth is a lower bound on the union's (exact where the parts do not overlap, as separate
/// structures do).
///
/// A part whose Bounds() lie farther from x than the best answer so far cannot be nearer, and is
/// skipped without a query, so a tool near one structure pays for one. A feature (the search
/// hint) names the part in its top four bits and that part's own feature below; a hint only
/// speeds a query up, never changes its answer.
///
/// Real-time safe as its parts are: no allocation, no exceptions.
class UnionVolume final : public SafetyVolume {
 public:
  static constexpr std::size_t kMaxParts = 16;

  /// @throws InputError for no part, a null part, or more than kMaxParts.
  explicit UnionVolume(std::vector<std::shared_ptr<const SafetyVolume>> parts);

  SurfaceQuery Query(const Eigen::Vector3d& x) const noexcept override {
    return QueryNear(x, SurfaceQuery::kNoFeature);
  }
  SurfaceQuery QueryNear(const Eigen::Vector3d& x, std::uint32_t hint) const noexcept override;
  /// The smallest of the parts' clearances, each within the slack: so is their minimum.
  double ClearanceNear(const Eigen::Vector3d& x, std::uint32_t* hint,
                       double relative_slack) const noexcept override;
  /// True when no part has a boundary point within the radius.
  bool NoBoundaryWithin(const Eigen::Vector3d& x, double radius,
                        std::uint32_t hint) const noexcept override;
  Eigen::AlignedBox3d Bounds() const noexcept override { return bounds_; }
  /// The velocity of the part `feature` names (zero for a feature that names none).
  Eigen::Vector3d SurfaceVelocity(const Eigen::Vector3d& c,
                                  std::uint32_t feature) const noexcept override;

  std::size_t size() const { return parts_.size(); }
  const SafetyVolume& part(std::size_t i) const { return *parts_[i]; }

  /// The feature that names part `part`'s own `feature` (kNoFeature for none, or for a feature
  /// too large to carry: a hint is then lost, never wrong).
  static std::uint32_t Encode(std::size_t part, std::uint32_t feature) noexcept;

 private:
  static constexpr int kPartShift = 28;
  static constexpr std::uint32_t kInnerMask = (1u << kPartShift) - 1;
  // The part a hint names (kMaxParts for none) and its own feature.
  static std::size_t HintPart(std::uint32_t hint) noexcept;
  static std::uint32_t InnerHint(std::uint32_t hint) noexcept;
  // How far x is from part i's box (0 inside it, or for a part that gives no box).
  double BoxDistance(std::size_t i, const Eigen::Vector3d& x) const noexcept;

  std::vector<std::shared_ptr<const SafetyVolume>> parts_;
  std::vector<Eigen::AlignedBox3d> boxes_;
  Eigen::AlignedBox3d bounds_;
};

}  // namespace keepout
