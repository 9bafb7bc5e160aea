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
  return out;
}

}  // namespace keepout
