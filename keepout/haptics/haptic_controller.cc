#include "keepout/haptics/haptic_controller.h"

#include <algorithm>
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
  if (!(passivity.reserve_J >= 0) || !std::isfinite(passivity.reserve_J)) {
    throw InputError("haptics: the passivity reserve must be finite and >= 0 J");
  }
  if (!(watchdog.max_age_s > 0) || !(watchdog.fade_s >= 0) || watchdog.rearm_samples < 1) {
    throw InputError("haptics: watchdog needs max_age > 0, fade >= 0 and rearm_samples >= 1");
  }
}

HapticController::HapticController(const HapticConfig& config)
    : config_(config),
      watchdog_(config.watchdog),
      velocity_(config.velocity_cutoff_hz, 2 * config.watchdog.max_age_s),
      ramp_(config.ramp_s),
      passivity_(config.passivity) {
  config_.Validate();
}

HapticOutput HapticController::Step(double now_s, const ToolSample& tool,
                                    const SafetyVolume* volume) noexcept {
  HapticOutput out;
  const Eigen::Vector3d p = tool.p_C();
  const bool finite = p.allFinite() && (!tool.has_master || tool.master_C().allFinite());
  const PoseWatchdog::Output guard = watchdog_.Tick(now_s, tool.stamp_s, finite);
  if (finite) {
    velocity_.Update(p, tool.stamp_s);
  } else {
    velocity_.Reset();
  }
  if (guard.rearmed || volume != last_volume_) {
    ramp_.Start(now_s);
    passivity_.Reset();
  }
  last_volume_ = volume;
  out.fault = watchdog_.fault();
  out.scale = guard.scale * ramp_.Scale(now_s);
  const double scale_before = last_scale_;
  last_scale_ = out.scale;
  if (!volume || !finite) {
    passivity_.Reset();
    out.d_m = std::numeric_limits<double>::infinity();
    return out;
  }
  const SurfaceQuery query = volume->Query(p);
  out.d_m = query.d_m;
  const Eigen::Vector3d f = WallForce(query, velocity_.velocity(), config_.law) * out.scale;
  // The spring's stored energy bounds what the passivity observer may give back.
  const double penetration =
      InsideVolume(query, config_.law) ? std::max(0.0, config_.law.margin_m - query.d_m) : 0.0;
  const double spring_J = 0.5 * config_.law.kp_N_per_m * penetration * penetration;
  const Eigen::Vector3d port = tool.has_master ? tool.master_C() : p;
  const Eigen::Vector3d passive = passivity_.Apply(
      f, port, spring_J * out.scale, spring_J * std::max(0.0, out.scale - scale_before));
  const double f_norm = f.norm();
  out.passivity_scale = f_norm > 0 ? passive.norm() / f_norm : 1.0;
  out.f_C = passive.allFinite() ? passive : Eigen::Vector3d::Zero();
  return out;
}

}  // namespace keepout
