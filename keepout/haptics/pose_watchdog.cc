#include "keepout/haptics/pose_watchdog.h"

#include <algorithm>
#include <cmath>

namespace keepout {

PoseWatchdog::Output PoseWatchdog::Tick(double now_s, double stamp_s, bool pose_finite) noexcept {
  Output out;
  const bool went_back = stamp_s < last_stamp_s_;
  const bool good = pose_finite && std::isfinite(stamp_s) && stamp_s != 0 && !went_back &&
                    std::isfinite(now_s) && now_s - stamp_s <= params_.max_age_s;
  const bool fresh = good && stamp_s != last_stamp_s_;
  if (std::isfinite(stamp_s))
    last_stamp_s_ = went_back ? stamp_s : std::max(last_stamp_s_, stamp_s);

  if (!good) {
    armed_ = false;
    fresh_ = 0;
  } else if (!armed_ && fresh && ++fresh_ >= params_.rearm_samples) {
    armed_ = true;
    out.rearmed = true;
  }
  out.scale = armed_ ? 1.0 : 0.0;
  if (armed_) {
    out.fault = PoseFault::kOk;
  } else if (good) {
    out.fault = PoseFault::kRearming;
  } else if (stamp_s == 0) {
    out.fault = PoseFault::kNoPose;
  } else if (!pose_finite) {
    out.fault = PoseFault::kNonFinite;
  } else if (went_back || !std::isfinite(stamp_s) || !std::isfinite(now_s)) {
    out.fault = PoseFault::kBadStamp;
  } else {
    out.fault = PoseFault::kStale;
  }
  return out;
}

const char* PoseFaultName(PoseFault fault) noexcept {
  switch (fault) {
    case PoseFault::kOk:
      return "ok";
    case PoseFault::kNoPose:
      return "no pose yet";
    case PoseFault::kNonFinite:
      return "non-finite pose";
    case PoseFault::kBadStamp:
      return "stamp went backwards";
    case PoseFault::kStale:
      return "stale";
    case PoseFault::kRearming:
      return "re-arming";
    case PoseFault::kStopped:
      return "haptic loop stopped";
    case PoseFault::kCameraStale:
      return "camera pose stale";
  }
  return "unknown";
}

}  // namespace keepout
