#include "keepout/constraint/union_volume.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "keepout/common/error.h"

namespace keepout {

UnionVolume::UnionVolume(std::vector<std::shared_ptr<const SafetyVolume>> parts)
    : parts_(std::move(parts)) {
  if (parts_.empty()) throw InputError("union volume: no safety area to join");
  if (parts_.size() > kMaxParts) {
    throw InputError("union volume: " + std::to_string(parts_.size()) + " areas, at most " +
                     std::to_string(kMaxParts));
  }
  for (const auto& part : parts_) {
    if (!part) throw InputError("union volume: a null area");
    boxes_.push_back(part->Bounds());
    bounds_.extend(boxes_.back());
  }
}

std::uint32_t UnionVolume::Encode(std::size_t part, std::uint32_t feature) noexcept {
  const std::uint32_t inner = feature < kInnerMask ? feature : kInnerMask;
  return static_cast<std::uint32_t>(part) << kPartShift | inner;
}

std::size_t UnionVolume::HintPart(std::uint32_t hint) noexcept { return hint >> kPartShift; }

Eigen::Vector3d UnionVolume::SurfaceVelocity(const Eigen::Vector3d& c,
                                             std::uint32_t feature) const noexcept {
  const std::size_t part = HintPart(feature);
  if (feature == SurfaceQuery::kNoFeature || part >= parts_.size()) return Eigen::Vector3d::Zero();
  return parts_[part]->SurfaceVelocity(c, InnerHint(feature));
}

std::uint32_t UnionVolume::InnerHint(std::uint32_t hint) noexcept {
  const std::uint32_t inner = hint & kInnerMask;
  return inner == kInnerMask ? SurfaceQuery::kNoFeature : inner;
}

double UnionVolume::BoxDistance(std::size_t i, const Eigen::Vector3d& x) const noexcept {
  if (boxes_[i].isEmpty()) return 0;
  const double r = boxes_[i].exteriorDistance(x);
  return std::isfinite(r) ? r : 0;  // a non-finite x tells nothing
}

SurfaceQuery UnionVolume::QueryNear(const Eigen::Vector3d& x, std::uint32_t hint) const noexcept {
  const std::size_t hinted = HintPart(hint);
  SurfaceQuery best;
  best.d_m = std::numeric_limits<double>::infinity();
  std::size_t best_part = parts_.size();
  auto consider = [&](std::size_t i, const SurfaceQuery& q) {
    if (best_part == parts_.size() || q.d_m < best.d_m) {
      best = q;
      best_part = i;
    }
  };
  // The hinted part first: its answer bounds the others, which its box often rules out.
  if (hinted < parts_.size()) consider(hinted, parts_[hinted]->QueryNear(x, InnerHint(hint)));
  for (std::size_t i = 0; i < parts_.size(); ++i) {
    if (i == hinted) continue;
    const double r = BoxDistance(i, x);  // outside the box by r: d_i >= r
    if (best_part != parts_.size() && r > 0 && r >= best.d_m) continue;
    consider(i, parts_[i]->Query(x));
  }
  best.feature = Encode(best_part, best.feature);
  return best;
}

double UnionVolume::ClearanceNear(const Eigen::Vector3d& x, std::uint32_t* hint,
                                  double relative_slack) const noexcept {
  const std::size_t hinted = HintPart(*hint);
  double best = std::numeric_limits<double>::infinity();
  std::uint32_t best_feature = SurfaceQuery::kNoFeature;
  bool any = false;
  auto ask = [&](std::size_t i, std::uint32_t inner) {
    const double c = parts_[i]->ClearanceNear(x, &inner, relative_slack);
    if (!any || c < best) {
      best = c;
      best_feature = Encode(i, inner);
      any = true;
    }
  };
  if (hinted < parts_.size()) ask(hinted, InnerHint(*hint));
  for (std::size_t i = 0; i < parts_.size(); ++i) {
    if (i == hinted) continue;
    const double r = BoxDistance(i, x);
    if (any && r > 0 && r >= best) continue;
    ask(i, SurfaceQuery::kNoFeature);
  }
  *hint = best_feature;
  return best;
}

bool UnionVolume::NoBoundaryWithin(const Eigen::Vector3d& x, double radius,
                                   std::uint32_t hint) const noexcept {
  if (!x.allFinite() || !std::isfinite(radius) || !(radius >= 0)) return false;
  const std::size_t hinted = HintPart(hint);
  for (std::size_t i = 0; i < parts_.size(); ++i) {
    if (BoxDistance(i, x) > radius) continue;  // the ball misses the box of its boundary
    if (!parts_[i]->NoBoundaryWithin(x, radius,
                                     i == hinted ? InnerHint(hint) : SurfaceQuery::kNoFeature))
      return false;
  }
  return true;
}

}  // namespace keepout
