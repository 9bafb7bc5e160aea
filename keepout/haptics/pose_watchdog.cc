#include "keepout/haptics/pose_watchdog.h"

#include <algorithm>
#include <cmath>

namespace keepout {

PoseWatchdog::Output PoseWatchdog::Tick(double now_s, double stamp_s, bool pose_finite) noexcept {
  Output out;
  const double dt = std::max(0.0, now_s - last_now_s_);
  last_now_s_ = now_s;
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
  if (armed_) {
    scale_ = 1.0;
  } else {
    // Linear fade: from 1 to 0 in fade_s (immediately when fade_s is 0).
    scale_ = params_.fade_s > 0 ? std::max(0.0, scale_ - dt / params_.fade_s) : 0.0;
  }
  out.scale = scale_;
  return out;
}

}  // namespace keepout
