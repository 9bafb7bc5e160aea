#include "keepout/haptics/haptic_controller.h"

#include <cmath>
#include <limits>
#include <string>

#include "keepout/common/error.h"

namespace keepout {

void HapticConfig::Validate() const {
  law.Validate();
  if (!(rate_hz >= 10 && rate_hz <= 20000)) {
    throw InputError("haptics: rate " + std::to_string(rate_hz) + " Hz is outside [10, 20000]");
  }
  if (!(ramp_s >= 0) || !std::isfinite(ramp_s)) throw InputError("haptics: ramp must be >= 0 s");
  if (!(watchdog.max_age_s > 0) || !(watchdog.fade_s >= 0) || watchdog.rearm_samples < 1) {
    throw InputError("haptics: watchdog needs max_age > 0, fade >= 0 and rearm_samples >= 1");
  }
}

HapticController::HapticController(const HapticConfig& config)
    : config_(config),
      watchdog_(config.watchdog),
      velocity_(config.velocity_cutoff_hz, 2 * config.watchdog.max_age_s),
      ramp_(config.ramp_s) {
  config_.Validate();
}

HapticOutput HapticController::Step(double now_s, const ToolSample& tool,
                                    const PointSetVolume* volume) noexcept {
  HapticOutput out;
  const Eigen::Vector3d p = tool.p_C();
  const bool finite = p.allFinite();
  const PoseWatchdog::Output guard = watchdog_.Tick(now_s, tool.stamp_s, finite);
  if (finite) {
    velocity_.Update(p, tool.stamp_s);
  } else {
    velocity_.Reset();
  }
  if (guard.rearmed || volume != last_volume_) ramp_.Start(now_s);
  last_volume_ = volume;
  out.fault = watchdog_.fault();
  out.scale = guard.scale * ramp_.Scale(now_s);
  if (!volume || !finite) {
    out.d_m = std::numeric_limits<double>::infinity();
    return out;
  }
  const SurfaceQuery query = volume->Query(p);
  out.d_m = query.d_m;
  const Eigen::Vector3d f = WallForce(query, velocity_.velocity(), config_.law) * out.scale;
  out.f_C = f.allFinite() ? f : Eigen::Vector3d::Zero();
  return out;
}

}  // namespace keepout
